# Marble veins: a ramp of sin(frequency x + turbulence).
type: marble
frequency: 3
