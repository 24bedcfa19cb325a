# A config with a misspelled key (used by the CLI tests).
version: 1
meshes:
  - primitive: box
bake:
  resolution: 64
  # "margin" misspelled:
  margn: 4
  maps:
    - type: normal
      output: out/{mesh}_normal.png
