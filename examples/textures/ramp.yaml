# A color ramp driven by fBm: a heat-map of noise.
type: ramp
input: {type: remap, input: {type: fbm, octaves: 5, transform: {scale: 4}}, from_range: [-0.7, 0.7]}
stops:
  - [0.0, [0.0, 0.0, 0.2]]
  - [0.4, [0.6, 0.05, 0.05]]
  - [0.7, [1.0, 0.6, 0.0]]
  - [1.0, [1.0, 1.0, 0.8]]
