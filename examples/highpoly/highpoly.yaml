# High-poly -> low-poly: the 69k-face Stanford bunny baked onto a 5000-face copy.
#   python examples/highpoly/make_low.py      # once: writes bunny_low.obj
#   texbake bake examples/highpoly/highpoly.yaml
# The high mesh comes from ../shared/meshes beside the project (not part of it).
version: 1
meshes:
  - path: bunny_low.obj
uv:
  mode: unwrap
  padding: 4
bake:
  resolution: 1024
  margin: 8
  maps:
    - type: normal
      space: tangent
      source: ../../../shared/meshes/stanford-bunny.obj
      output: out/{mesh}_normal.png
      ray_miss: out/{mesh}_ray_miss.png
    - type: height
      source: ../../../shared/meshes/stanford-bunny.obj
      output: out/{mesh}_height.exr
    - type: ao
      samples: 32
      source: ../../../shared/meshes/stanford-bunny.obj
      output: out/{mesh}_ao.png
  mesh_formats: [glb]
