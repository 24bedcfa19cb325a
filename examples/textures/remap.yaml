# Remap with clamping: fBm cut into a hard-edged mask.
type: remap
input: {type: fbm, octaves: 6, transform: {scale: 5}}
from_range: [-0.05, 0.05]
