"""The light types, one module each: its config model and how it is sampled.

Every module of this package is imported here, in name order, and registers its type as it is
(texbake.raytrace.lights.light_type): a new light type is a new module in this folder, nothing else.
"""

from importlib import import_module
from pkgutil import iter_modules

for _module in sorted(m.name for m in iter_modules(__path__)):
    import_module(f"{__name__}.{_module}")
