# Octagons with small square inserts.
type: octagonal_tiles
scale: [5, 5]
corner: 0.3
mortar: 0.04
