# The Cornell box, its light maps baked in one command:
#   texbake bake examples/cornell/cornell.yaml
# Reflectances and the light's radiance as in the common Mitsuba / pbrt renditions
# of the Cornell data. Light maps are written as EXR (irradiance, linear HDR), with
# PNG previews of the radiosity (albedo x irradiance) to look at.
version: 1
meshes:
  - {path: floor.obj, albedo: [0.725, 0.71, 0.68]}
  - {path: ceiling.obj, albedo: [0.725, 0.71, 0.68]}
  - {path: back.obj, albedo: [0.725, 0.71, 0.68]}
  - {path: red.obj, albedo: [0.63, 0.065, 0.05]}
  - {path: green.obj, albedo: [0.14, 0.45, 0.091]}
  - {path: short_block.obj, albedo: [0.725, 0.71, 0.68]}
  - {path: tall_block.obj, albedo: [0.725, 0.71, 0.68]}
lights:
  # The ceiling light: 130 x 105 mm, just below the ceiling, facing down.
  - type: rect
    center: [278, 548.7, 279.5]
    edge_u: [130, 0, 0]
    edge_v: [0, 0, 105]  # edge_u x edge_v points down: the light faces the floor
    radiance: 1.0
    color: [17, 12, 4]
uv:
  mode: unwrap
  padding: 2
bake:
  resolution: 128
  margin: 4
  maps:
    - type: lightmap
      samples: 64
      bounces: 4
      # Intel Open Image Denoise (pip install "texbake[denoise]"): 64 denoised paths per texel are 0.013
      # from a 4096-path reference (relative RMS), 128 raw ones 0.051, Blender Cycles' 128 samples 0.055
      # (bench/bench_lightmap.py).
      denoise: true
      output: out/{mesh}_irradiance.exr
      preview: out/{mesh}_preview.png
