# One octave of simplex noise, remapped to [0, 1].
type: remap
input: {type: simplex, transform: {scale: 16}}
