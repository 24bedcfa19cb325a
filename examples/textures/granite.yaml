# Speckled granite.
type: granite
