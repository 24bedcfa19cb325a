# Bark: a turbulated saw-tooth, furrows along v.
type: bark
