# Running-bond bricks, each brick tinted by value noise.
type: bricks
scale: [4, 10]
mortar: 0.12
brick_color:
  type: mix
  a: [0.45, 0.14, 0.08]
  b: [0.6, 0.25, 0.12]
  factor: {type: remap, input: {type: fbm, octaves: 4, transform: {scale: 12}}, from_range: [-0.5, 0.5]}
mortar_color: [0.65, 0.63, 0.58]
