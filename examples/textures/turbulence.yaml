# Turbulence: the sum of |noise| over octaves.
type: remap
input: {type: turbulence, octaves: 8, transform: {scale: 6}}
from_range: [0, 1.2]
