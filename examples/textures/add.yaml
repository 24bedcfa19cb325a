# A checker brightened by scaled perlin noise.
type: add
a: {type: checker, scale: [4, 4], colors: [[0.1, 0.1, 0.3], [0.3, 0.3, 0.6]]}
b: {type: multiply, a: {type: fbm, octaves: 5, transform: {scale: 8}}, b: 0.3}
