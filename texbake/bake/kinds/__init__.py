"""The map types, one module each: its config model, its baker and its declared facts.

Every module of this package is imported here, in name order, and registers its type as it is
(texbake.bake.maps.map_type): a new map type is a new module in this folder, nothing else.
"""

from importlib import import_module
from pkgutil import iter_modules

for _module in sorted(m.name for m in iter_modules(__path__)):
    import_module(f"{__name__}.{_module}")
