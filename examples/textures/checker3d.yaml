# Solid checker of cubes; rendered here on the z = 0.1 slice, rotated so the cubes show.
type: checker3d
coords: position
scale: 6
transform: {rotate: [0, 0, 30], offset: [0, 0, 0.1]}
colors: [[0.6, 0.1, 0.05], [0.9, 0.85, 0.7]]
