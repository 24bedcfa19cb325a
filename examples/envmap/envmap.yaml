# Environment maps in one job (make the sky first: python make_sky.py):
#   texbake bake examples/envmap/envmap.yaml
# - the HDR sky becomes a cube map (a horizontal cross) with its image-based-lighting filters:
#   an irradiance cube, SH9 coefficients (JSON) and a GGX-prefiltered MIP chain (split-sum IBL);
# - a probe ray-traced from a point beside a sphere on a ground plane, lit by the same sky:
#   what an engine's reflection probe holds, with its own irradiance and SH9.
version: 1
meshes:
  - {primitive: plane, name: ground, albedo: [0.5, 0.5, 0.5],
     transform: {rotate: [-90, 0, 0], scale: [8, 8, 8]}}
  - {primitive: sphere, name: ball, albedo: [0.8, 0.2, 0.1], transform: {translate: [0, 0.5, 0]}}
lights:
  - {type: sky, image: sky.exr}
bake:
  envmaps:
    - input: sky.exr
      projection: cube
      layout: hcross
      size: 256
      output: out/sky_cube.exr
      filters: [irradiance, sh9, ggx]
      ggx_samples: 512
  probes:
    - at: [1.2, 0.5, 0.0]
      projection: cube
      layout: hcross
      size: 64
      samples: 64
      bounces: 2
      output: out/probe.exr
      filters: [irradiance, sh9]
