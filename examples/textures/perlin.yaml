# One octave of Ken Perlin's improved noise, remapped to [0, 1].
type: remap
input: {type: perlin, transform: {scale: 16}}
