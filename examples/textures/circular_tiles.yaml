# Round tiles on dark grout.
type: circular_tiles
scale: [7, 7]
radius: 0.44
tile_color: [0.2, 0.45, 0.6]
mortar_color: [0.05, 0.05, 0.06]
