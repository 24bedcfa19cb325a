# Slope blend: grass where the normal points up, rock elsewhere. A flat render
# has normals +z everywhere, so this shows the grass; bake it on a mesh to see both.
type: slope
flat: [0.15, 0.4, 0.1]
slope: {type: granite}
direction: [0, 0, 1]
