"""Image textures: files loaded once into linear float, sampled by UV.

Sampling is cell-centered: texel (i, j) has its center at UV
((i + 0.5) / W, 1 - (j + 0.5) / H); row 0 of the image is v = 1 (the top).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import read_image
from texbake.textures.wrap import Wrap, wrap_index


@dataclass(frozen=True)
class LoadedImage:
    """Pixels of an image texture in the working (linear) space.

    Attributes
    ----------
    pixels : (H, W, C) float32, row 0 at the top.
    colorspace : str
        The file's color space it was converted from.
    """

    pixels: np.ndarray
    colorspace: str


def default_colorspace(is_float: bool) -> str:
    """sRGB for integer files, linear for float files (DESIGN.md)."""
    return LINEAR if is_float else SRGB


@functools.lru_cache(maxsize=32)
def _load_cached(path: str, mtime_ns: int, colorspace: str | None, working: str, ocio: str | None) -> LoadedImage:
    pixels, info = read_image(path)
    src = colorspace or default_colorspace(info.is_float)
    return LoadedImage(pixels=convert(pixels, src, working, ocio), colorspace=src)


def load_texture_image(
    path: str | Path, colorspace: str | None = None, working: str = LINEAR, ocio_config: str | None = None
) -> LoadedImage:
    """Load an image texture into the working space; each file once per options."""
    p = str(Path(path).resolve())
    return _load_cached(p, os.stat(p).st_mtime_ns, colorspace, working, ocio_config)


def sample(
    pixels: np.ndarray,
    uv: np.ndarray,
    filter: str = "bilinear",
    wrap: Wrap = Wrap.REPEAT,
    border_color: np.ndarray | None = None,
) -> np.ndarray:
    """Sample an image at UVs.

    Parameters
    ----------
    pixels : (H, W, C) float32, row 0 at the top.
    uv : (N, 2) float
    filter : {'nearest', 'bilinear'}
    wrap : Wrap
    border_color : (C,) float, for Wrap.BORDER (default black).

    Returns
    -------
    (N, C) float32
    """
    height, width, channels = pixels.shape
    # Continuous texel coordinates, texel centers at integers.
    x = np.asarray(uv[:, 0], dtype=np.float64) * width - 0.5
    y = (1.0 - np.asarray(uv[:, 1], dtype=np.float64)) * height - 0.5
    border = np.zeros(channels, np.float32) if border_color is None else np.asarray(border_color, np.float32)
    flat = pixels.reshape(-1, channels)

    def tap(ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        cx, out_x = wrap_index(ix, width, wrap)
        cy, out_y = wrap_index(iy, height, wrap)
        values = flat[cy * width + cx]
        if out_x is not None:
            values = np.where((out_x | out_y)[:, None], border, values)
        return values

    if filter == "nearest":
        return tap(np.floor(x + 0.5).astype(np.int64), np.floor(y + 0.5).astype(np.int64))
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0).astype(np.float32)[:, None], (y - y0).astype(np.float32)[:, None]
    ix, iy = x0.astype(np.int64), y0.astype(np.int64)
    top = tap(ix, iy) * (1 - fx) + tap(ix + 1, iy) * fx
    bottom = tap(ix, iy + 1) * (1 - fx) + tap(ix + 1, iy + 1) * fx
    return top * (1 - fy) + bottom * fy
