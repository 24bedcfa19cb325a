"""The light types, one module each: its config model and how it is sampled.

Every module of this package is imported here, in name order, and registers its type as it is
(texbake.raytrace.lights.light_type): a new light type is a new module in this folder, nothing else.
"""

from texbake.registry import import_modules

import_modules(__name__, __path__)
