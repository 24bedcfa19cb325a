# Square tiles with mortar lines.
type: tiles
scale: [6, 6]
mortar: 0.06
tile_color: [0.7, 0.72, 0.75]
mortar_color: [0.15, 0.15, 0.15]
