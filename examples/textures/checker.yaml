# Two-color checkerboard in UV.
type: checker
scale: [8, 8]
colors: [[0.05, 0.05, 0.05], [0.8, 0.8, 0.8]]
