# A two-part asset baked part by part: texels of `body_low` only see `body_high`, `lid_low` only `lid_high`.
#   python examples/multipart/make_parts.py   # once: writes chest_low.obj and chest_high.obj
#   texbake bake examples/multipart/chest.yaml
version: 1
meshes:
  - path: chest_low.obj
    source: chest_high.obj
    front: 0.02
uv:
  mode: unwrap
  padding: 4
bake:
  resolution: 1024
  maps:
    - {type: normal, space: tangent, output: "out/{mesh}_normal.png", ray_miss: "out/{mesh}_ray_miss.png"}
    - {type: ao, samples: 64, output: "out/{mesh}_ao.png"}
    - {type: id, by: part, output: "out/{mesh}_parts.png"}
  mesh_formats: [glb, obj]
