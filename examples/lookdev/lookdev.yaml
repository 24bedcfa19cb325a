# VFX / DCC interchange: one bake writes what a lookdev or comp package reads as it is.
#   texbake bake examples/lookdev/lookdev.yaml
# (USD needs the usd extra: pip install ".[usd]")
# - USD: a .usda stage (and a .usdz package) whose UsdPreviewSurface reads the base color (sRGB), the
#   tangent-space normals (raw, scale 2 / bias -1), the AO and the ORM pack's roughness and metallic;
#   it passes usdchecker and opens in usdview, Houdini Solaris, Maya, Omniverse and AR Quick Look;
# - MaterialX: the same material as a gltf_pbr document (pip install ".[mtlx]");
# - a multi-layer EXR for Nuke and Houdini: albedo.RGB (scene-linear), N.XYZ (raw object-space normals),
#   P.XYZ (positions, float), ao.Y.
version: 1
meshes:
  - {primitive: torus, name: ring}
uv: {mode: unwrap, padding: 4}
textures:
  wood: {type: wood, coords: position}
  grain: {type: fbm, octaves: 5, coords: position, transform: {scale: 12}}
  rough: {type: remap, input: grain, from_range: [0, 1], to_range: [0.35, 0.8]}
bake:
  resolution: 1024
  maps:
    - {type: albedo, texture: wood, output: "out/{mesh}_albedo.png"}
    - {type: normal, space: tangent, bump: grain, strength: 0.5, output: "out/{mesh}_normal.png", pixel_type: uint16}
    - {type: ao, samples: 64, output: "out/{mesh}_ao.png"}
    - {type: normal, space: object, output: "out/{mesh}_normal_object.exr"}
    - {type: position, output: "out/{mesh}_position.exr", pixel_type: float}
  pack:
    - {preset: gltf_orm, roughness: {texture: rough}, metallic: 0.0, output: "out/{mesh}_orm.png"}
  layers:
    - output: "out/{mesh}_layers.exr"
      maps: [albedo, {map: 3, name: N}, ao, {map: position, pixel_type: float}]
  mesh_formats: [usd, usdz, mtlx]
