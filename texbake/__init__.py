"""texbake: texture baking for game-asset and VFX build pipelines.

The package imports nothing heavy at import time, so the CLI starts fast;
native engines (OpenImageIO, OpenColorIO, xatlas, Embree) load on first use.
"""

import os as _os
from pathlib import Path as _Path

from texbake._version import __version__
from texbake.errors import ConfigError, JobError, TexbakeError

# numba caches compiled kernels beside their modules: in a checkout (an editable install) that is the
# source tree. There, unless NUMBA_CACHE_DIR says otherwise, they go to the user cache folder instead.
if "NUMBA_CACHE_DIR" not in _os.environ and (_Path(__file__).resolve().parent.parent / ".git").exists():
    import platformdirs as _platformdirs

    _os.environ["NUMBA_CACHE_DIR"] = str(_Path(_platformdirs.user_cache_dir("texbake")) / "numba")

# The one-off commands' work, as functions (texbake.pipeline.tools).
_TOOLS = ("unwrap_mesh", "displace_mesh", "preview_jobs", "convert_envmap", "prefilter_envmap")

__all__ = [
    "__version__",
    "TexbakeError",
    "ConfigError",
    "JobError",
    "evaluate_texture",
    "bake_job",
    "load_job",
    "load_envmap",
    *_TOOLS,
]


def __getattr__(name: str) -> object:
    # Heavy parts load on first use, so `import texbake` (and the CLI) stay fast.
    if name == "evaluate_texture":
        from texbake.textures import evaluate_texture

        return evaluate_texture
    if name in ("bake_job", "load_job"):
        from texbake.pipeline import api

        return getattr(api, name)
    if name in _TOOLS:
        from texbake.pipeline import tools

        return getattr(tools, name)
    if name == "load_envmap":
        from texbake.envmap.tasks import load

        return load
    raise AttributeError(f"module 'texbake' has no attribute {name!r}")
