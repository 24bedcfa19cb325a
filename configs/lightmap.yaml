# yaml-language-server: $schema=texbake.schema.json
# Light maps in a second UV set (light-map preset), sun and sky, two bounces, denoised.
version: 1
meshes:
  - path: model.obj
    albedo: [0.7, 0.7, 0.7]
lights:
  - {type: sun, direction: [-0.4, -1.0, -0.3], irradiance: 3.0, angle: 0.53}
  - {type: sky, color: [0.35, 0.5, 0.9], horizon: [0.8, 0.85, 0.9], strength: 1.0}
uv:
  mode: unwrap
  preset: lightmap
  padding: 4
bake:
  resolution: 1024
  margin: 8
  maps:
    - type: lightmap
      samples: 256
      bounces: 2
      denoise: true
      output: "{mesh}_lightmap.exr"
      preview: "{mesh}_lightmap_preview.png"
  second_uv_set: true
  mesh_formats: [glb]
