# Value noise remapped from [-1, 1] to [0, 1] (one channel, written as data).
type: remap
input: {type: value_noise, transform: {scale: 16}}
