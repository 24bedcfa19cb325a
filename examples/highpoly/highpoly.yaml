# High-poly -> low-poly: the 69k-face Stanford bunny baked onto a 5000-face copy.
#   python examples/highpoly/make_low.py      # once: writes bunny_low.obj
#   texbake bake examples/highpoly/highpoly.yaml
#   texbake preview examples/highpoly/highpoly.yaml -o examples/highpoly/out/preview.png
#                                             # source | plain low | low with its maps, from 4 views
# The high mesh comes from ../shared/meshes beside the project (not part of it).
# `source` on the mesh serves every map that can transfer; a map's own `source` would win.
version: 1
meshes:
  - path: bunny_low.obj
    source: ../../../shared/meshes/stanford-bunny.obj
uv:
  mode: unwrap
  padding: 4
bake:
  resolution: 1024
  margin: 8
  maps:
    - type: normal
      space: tangent
      output: out/{mesh}_normal.png
      ray_miss: out/{mesh}_ray_miss.png
    - type: height
      output: out/{mesh}_height.exr
    - type: ao
      samples: 32
      output: out/{mesh}_ao.png
    - type: curvature
      output: out/{mesh}_curvature.png
    - type: cavity
      output: out/{mesh}_cavity.png
    - type: world_normal
      output: out/{mesh}_world_normal.png
  mesh_formats: [glb, obj]
