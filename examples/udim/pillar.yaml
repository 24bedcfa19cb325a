# UDIM tiles + USD: a hero asset laid out over four tiles, baked tile by tile as Mari and Houdini read it.
#   texbake bake examples/udim/pillar.yaml
# (USD needs the usd extra: pip install ".[usd]")
# - every map is one image per tile its UVs hold (1001, 1002: the shaft; 1011, 1012: the caps), named
#   with <UDIM>: pillar_albedo.1001.png ... pillar_albedo.1012.png;
# - the USD stage's UsdPreviewSurface reads each set through its <UDIM> path (as Storm, Karma, Arnold and
#   RenderMan resolve it); the OBJ's MTL names it the same way;
# - a multi-layer EXR per tile for comp (albedo.RGB, N.XYZ, P.XYZ, ao.Y).
version: 1
meshes:
  - {path: pillar.obj, name: pillar}
uv: {mode: existing}          # the tiles are the mesh's own UVs
textures:
  stone: {type: marble, coords: position, transform: {scale: 3}}
  chips: {type: fbm, octaves: 5, coords: position, transform: {scale: 30}}
bake:
  resolution: 1024            # per tile
  maps:
    - {type: albedo, texture: stone, output: "out/{mesh}_albedo.<UDIM>.png"}
    - {type: normal, space: tangent, bump: chips, strength: 0.01, output: "out/{mesh}_normal.<UDIM>.png"}
    - {type: ao, samples: 32, output: "out/{mesh}_ao.<UDIM>.png"}
    - {type: position, output: "out/{mesh}_position.<UDIM>.exr", pixel_type: float}
  layers:
    - output: "out/{mesh}_layers.<UDIM>.exr"
      maps: [albedo, ao, {map: position, pixel_type: float}]
  mesh_formats: [usd, obj]
