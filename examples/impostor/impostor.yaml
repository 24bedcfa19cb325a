# Impostors and a billboard of the Stanford bunny (from ../shared/meshes beside the project):
#   texbake bake examples/impostor/impostor.yaml
# - a 12 x 12 octahedral impostor (as UE's ImpostorBaker and Amplify Impostors read them): albedo with
#   coverage in alpha, world normals with depth in alpha, and the JSON a shader needs (frame
#   directions and bases, bounds, depth scale);
# - a hemi-octahedral one for objects seen only from above, with AO;
# - a billboard: 8 side views and a top view in a 3 x 3 atlas, and a GLB of alpha-masked quads.
version: 1
meshes:
  - path: ../../../shared/meshes/stanford-bunny.obj
    name: bunny
    albedo: {type: marble, coords: position, frequency: 30}
bake:
  impostors:
    - layout: octahedral
      frames: 12
      frame_size: 256
      maps: [albedo, normal, depth]
      output: out/{mesh}_octahedral_{map}.png
    - layout: hemi_octahedral
      frames: 8
      frame_size: 128
      maps: [albedo, normal, ao]
      ao_samples: 32
      output: out/{mesh}_hemi_{map}.png
    - layout: billboard
      frame_size: 256
      maps: [albedo, normal]
      output: out/{mesh}_billboard_{map}.png
      mesh_output: out/{mesh}_billboard.glb
