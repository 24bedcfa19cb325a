# Mix of tiles and marble by a clouds mask.
textures:
  mask: {type: clouds, sky: [0, 0, 0], cloud: [1, 1, 1]}
  floor:
    type: mix
    a: {type: tiles, scale: [4, 4]}
    b: {type: marble}
    factor: mask
render: floor
