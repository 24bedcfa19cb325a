# The quickstart's wood photo, tiled 2 x 2 and rotated, bicubic.
type: image
path: ../quickstart/wood.png
filter: bicubic
transform: {scale: 2, rotate: 15}
