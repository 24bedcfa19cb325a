"""The map types, one module each: its config model, its baker and its declared facts.

Every module of this package is imported here, in name order, and registers its type as it is
(texbake.bake.maps.map_type): a new map type is a new module in this folder, nothing else.
"""

from texbake.registry import import_modules

import_modules(__name__, __path__)
