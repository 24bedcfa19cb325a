# yaml-language-server: $schema=texbake.schema.json
# Ambient occlusion of a mesh with its own UVs, 2K, 128 rays per texel.
version: 1
meshes:
  - path: model.obj
uv:
  mode: existing
bake:
  resolution: 2048
  margin: 16
  maps:
    - type: ao
      samples: 128
      output: "{mesh}_ao.png"
      bent_normal: "{mesh}_bent_normal.exr"
  mesh_output: null
