"""Output mesh formats, one module each: each registers its writer (texbake.outputs.meshes.mesh_format)."""

from texbake.registry import import_modules

import_modules(__name__, __path__)
