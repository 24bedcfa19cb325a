# Texture sets + UDIM tiles: a column of two materials, each baked into its own set of maps, as Substance
# Painter's texture sets, and the stone set over two UDIM tiles.
#   python examples/sets/make_plinth.py   # (the mesh is committed; this is how it was made)
#   texbake bake examples/sets/plinth.yaml
# (USD needs the usd extra, MaterialX the mtlx extra: pip install ".[usd,mtlx]")
# - the mesh's materials (`usemtl stone`, `usemtl bronze`) lie over one another in UV, so each bakes its
#   own set (bake.texture_sets: auto): {material} names it, <UDIM> the tile: plinth_stone_albedo.1001.png,
#   plinth_stone_albedo.1002.png, plinth_bronze_albedo.1001.png;
# - a `by_material` texture gives each set its own look; AO sees the whole column (the caps shade the shaft);
# - the OBJ has a `usemtl` per set and its MTL a material per set; the USD stage binds a UsdPreviewSurface
#   to a GeomSubset of each set's faces; the MaterialX document holds a material per set.
version: 1
meshes:
  - {path: plinth.obj, name: plinth}
uv: {mode: existing}          # the sets and tiles are the mesh's own UVs
textures:
  marble: {type: marble, coords: position, transform: {scale: 3}}
  patina:
    type: mix
    a: [0.55, 0.36, 0.18]     # bronze
    b: [0.25, 0.45, 0.38]     # verdigris
    factor: {type: fbm, octaves: 4, coords: position, transform: {scale: 8}}
  look: {type: by_material, materials: {stone: marble, bronze: patina}}
  chips: {type: fbm, octaves: 5, coords: position, transform: {scale: 30}}
bake:
  resolution: 1024            # per set and tile
  maps:
    - {type: albedo, texture: look, output: "out/{mesh}_{material}_albedo.<UDIM>.png"}
    - {type: normal, space: tangent, bump: chips, strength: 0.01, output: "out/{mesh}_{material}_normal.<UDIM>.png"}
    - {type: ao, samples: 32, output: "out/{mesh}_{material}_ao.<UDIM>.png"}
  mesh_formats: [usd, obj, mtlx]
