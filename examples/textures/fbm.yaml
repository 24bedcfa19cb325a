# Eight octaves of Perlin fBm, band-limited to the render's texel size.
type: remap
input: {type: fbm, octaves: 8, transform: {scale: 6}}
from_range: [-0.8, 0.8]
