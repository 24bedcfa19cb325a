"""texbake: texture baking for game-asset and VFX build pipelines.

The package imports nothing heavy at import time, so the CLI starts fast;
native engines (OpenImageIO, OpenColorIO, xatlas, Embree) load on first use.
"""

from texbake._version import __version__
from texbake.errors import ConfigError, JobError, TexbakeError

__all__ = ["__version__", "TexbakeError", "ConfigError", "JobError", "evaluate_texture"]


def __getattr__(name: str) -> object:
    # Heavy parts load on first use, so `import texbake` (and the CLI) stay fast.
    if name == "evaluate_texture":
        from texbake.textures import evaluate_texture

        return evaluate_texture
    raise AttributeError(f"module 'texbake' has no attribute {name!r}")
