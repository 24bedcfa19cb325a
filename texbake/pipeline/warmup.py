"""`texbake warmup`: compile every kernel once, so the first real bake of a fresh install does not.

texbake's compiled kernels (numba, `cache=True`) are compiled on their first call and kept in numba's
cache: the package's `__pycache__`, or `NUMBA_CACHE_DIR` where the package folder is read-only. A
pipeline image runs `texbake warmup` once when it is built; every container started from it then bakes
at its warm speed. The warm-up bakes a tiny job that reaches every kernel: every map type, a light map
with a sun and a sky, a transfer from a high mesh, every procedural texture, an environment map with its
filters, a probe and an impostor.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

_TEXTURES = {
    "checker": {"type": "checker"},
    "checker3d": {"type": "checker3d", "coords": "position"},
    "tiles": {"type": "tiles"},
    "bricks": {"type": "bricks"},
    "circles": {"type": "circular_tiles"},
    "octagons": {"type": "octagonal_tiles"},
    "perlin": {"type": "perlin"},
    "value": {"type": "value_noise"},
    "simplex": {"type": "simplex"},
    "fbm": {"type": "fbm"},
    "turbulence": {"type": "turbulence"},
    "marble": {"type": "marble"},
    "wood": {"type": "wood"},
    "granite": {"type": "granite"},
    "clouds": {"type": "clouds"},
    "bark": {"type": "bark"},
    "image": {"type": "image", "path": "sky.exr"},
    "triplanar": {"type": "perlin", "coords": "triplanar"},
}
"""One node of every procedural type (and an image, and triplanar coordinates)."""


def warmup_maps() -> list[dict[str, Any]]:
    """The warm-up's `bake.maps`: an albedo of every texture node, every map type's own warm-up entries
    (MapKind.warmup: a new type joins by registering), and a GPU texture (BCn encoders, DDS mips)."""
    from texbake.bake.maps import MAP_KINDS

    maps: list[dict[str, Any]] = [
        {"type": "albedo", "texture": name, "output": f"out/{{mesh}}_{name}.png"} for name in _TEXTURES
    ]
    for kind_name, kind in MAP_KINDS.items():
        for i, entry in enumerate(kind.warmup):
            # EXR holds every value domain (signed, HDR, vectors): no entry is refused for its file.
            maps.append({"type": kind_name, **entry, "output": f"out/{{mesh}}_{kind_name}{i}.exr"})
    return [*maps, {"type": "albedo", "texture": "wood", "output": "out/{mesh}_wood.dds"}]


def cache_is_cold() -> bool:
    """True when texbake's kernels have no cache yet (a fresh install): the next bake compiles them."""
    # Numba's cache: NUMBA_CACHE_DIR when set; else beside the sources, or the user's cache folder
    # (~/.cache/numba) where the package folder is read-only.
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots = [Path(os.environ["NUMBA_CACHE_DIR"])]
    else:
        user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
        roots = [Path(__file__).resolve().parents[1], user]
    # Every bake rasterizes: its index file is there once any bake (or the warm-up) ran.
    return not any(next(root.rglob("texel_cover.*.nbi"), None) for root in roots if root.is_dir())


def _sky(path: Path) -> None:
    """A small lat-long sky: blue above, a bright sun, brown below."""
    from texbake.io.images import write_image

    h, w = 16, 32
    theta = (np.arange(h) + 0.5) / h * np.pi
    image = np.zeros((h, w, 3), np.float32)
    image[theta < np.pi / 2] = (0.3, 0.5, 1.0)
    image[theta >= np.pi / 2] = (0.3, 0.2, 0.1)
    image[3, 8] = (500.0, 480.0, 450.0)
    write_image(path, image, pixel_type="half")


def warmup() -> dict[str, float]:
    """Bake the warm-up job in a temporary folder; seconds it took and whether the cache was cold."""
    import trimesh

    from texbake.pipeline.api import bake_job

    cold = cache_is_cold()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="texbake-warmup-") as tmp:
        folder = Path(tmp)
        trimesh.creation.icosphere(subdivisions=3, radius=0.52).export(folder / "high.obj")
        _sky(folder / "sky.exr")
        config = {
            "version": 1,
            "meshes": [
                {"primitive": "box", "source": "high.obj", "albedo": [0.6, 0.6, 0.6]},
                {"primitive": "plane", "shadow_only": True},
            ],
            "uv": {"mode": "unwrap"},
            "textures": _TEXTURES,
            "lights": [
                {"type": "sun", "direction": [0, -1, 0.3], "irradiance": 2},
                {"type": "sky", "image": "sky.exr"},
            ],
            "bake": {
                "resolution": 32,
                "margin": 2,
                "maps": warmup_maps(),
                "pack": [{"preset": "gltf_orm", "output": "out/{mesh}_orm.png"}],
                "envmaps": [
                    {
                        "input": "sky.exr",
                        "projection": "cube",
                        "layout": "hcross",
                        "size": 8,
                        "output": "out/sky_cube.exr",
                        "filters": ["irradiance", "sh9", "ggx"],
                        "ggx_samples": 8,
                    }
                ],
                "probes": [
                    {
                        "at": [0, 2, 0],
                        "projection": "cube",
                        "layout": "hcross",
                        "size": 4,
                        "samples": 2,
                        "bounces": 1,
                        "output": "out/probe.exr",
                        "filters": ["irradiance", "sh9"],
                    }
                ],
                "impostors": [
                    {
                        "layout": "octahedral",
                        "frames": 2,
                        "frame_size": 8,
                        "maps": ["albedo", "normal", "ao"],
                        "ao_samples": 2,
                        "output": "out/{mesh}_imp_{map}.png",
                    }
                ],
            },
        }
        bake_job(config, base_dir=folder)
    return {"seconds": time.perf_counter() - start, "cold": float(cold)}
