# Bricks darkened by turbulence (grime).
type: multiply
a: {type: bricks}
b: {type: remap, input: {type: turbulence, octaves: 6, transform: {scale: 5}}, from_range: [0, 1.2], to_range: [1.0, 0.4]}
