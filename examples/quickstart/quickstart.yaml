# texbake quickstart: a crate unwrapped with xatlas, baked to PNG and EXR.
#   texbake bake examples/quickstart/quickstart.yaml
version: 1
meshes:
  - name: crate
    path: crate.obj          # relative to this file
uv:
  mode: unwrap               # existing | unwrap
  padding: 4                 # texels between charts
textures:
  grid:
    type: checker
    scale: [8, 8]
    colors: [[0.1, 0.1, 0.1], [0.9, 0.9, 0.9]]
  photo:
    type: image
    path: wood.png           # 8-bit PNG: read as sRGB, converted to linear
bake:
  resolution: 1024           # or [width, height]
  margin: 8                  # edge padding, texels
  maps:
    - type: albedo
      texture: grid
      output: out/{mesh}_albedo.png
    - type: albedo
      texture: photo
      output: out/{mesh}_wood.png
    - type: normal
      space: object
      output: out/{mesh}_normal.exr
    - type: position
      output: out/{mesh}_position.exr
      pixel_type: float
