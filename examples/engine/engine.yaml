# Engine-ready textures: one bake writes what engines and renderers load as they are.
#   texbake bake examples/engine/engine.yaml
# (its Basis KTX2 files need the basisu extra: pip install ".[basisu]")
# - glTF / web engines: KTX2 (Basis UASTC + Zstandard, MIP-mapped) and a GLB whose material has base
#   color, normal, occlusion and metallic-roughness (one ORM image: R occlusion, G roughness, B metallic);
# - Unreal / Unity: DDS with BC7 color (sRGB), BC5 normals and an ORM / a Unity mask map;
# - offline renderers: a tiled, MIP-mapped .tx (OIIO's maketx).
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
    - {type: albedo, texture: wood, output: "out/{mesh}_albedo.ktx2"}
    - {type: albedo, texture: wood, output: "out/{mesh}_albedo.dds"}
    - {type: albedo, texture: wood, output: "out/{mesh}_albedo.tx"}
    - {type: normal, space: tangent, bump: grain, strength: 0.5, output: "out/{mesh}_normal.ktx2"}
    - {type: normal, space: tangent, bump: grain, strength: 0.5, output: "out/{mesh}_normal.dds"}
    - {type: ao, samples: 64, output: "out/{mesh}_ao.png"}
  pack:
    - {preset: gltf_orm, roughness: {texture: rough}, metallic: 0.0, output: "out/{mesh}_orm.ktx2"}
    - {preset: unreal_orm, roughness: {texture: rough}, metallic: 0.0, output: "out/{mesh}_orm.dds"}
    - {preset: unity_mask, roughness: {texture: rough}, metallic: 0.0, output: "out/{mesh}_mask.dds"}
  mesh_formats: [glb]
