"""Image textures: files loaded once into linear float (and their mip chains), by options."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import read_image
from texbake.textures.sampling import MipChain, build_mip_chain


def default_colorspace(is_float: bool) -> str:
    """sRGB for integer files, linear for float files (DESIGN.md)."""
    return LINEAR if is_float else SRGB


@functools.lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int, colorspace: str | None, working: str, ocio: str | None) -> np.ndarray:
    pixels, info = read_image(path)
    src = colorspace or default_colorspace(info.is_float)
    if info.channels <= 4:
        return convert(pixels, src, working, ocio)
    # More than four channels: convert the first three as color, keep the rest.
    out = pixels.copy()
    out[..., :3] = convert(pixels[..., :3], src, working, ocio)
    return out


@functools.lru_cache(maxsize=16)
def _chain(path: str, mtime_ns: int, colorspace: str | None, working: str, ocio: str | None, mips: bool) -> MipChain:
    pixels = _load(path, mtime_ns, colorspace, working, ocio)
    return build_mip_chain(pixels) if mips else MipChain.single(pixels)


def _key(path: str | Path) -> tuple[str, int]:
    p = str(Path(path).resolve())
    return p, os.stat(p).st_mtime_ns


def load_texture_image(
    path: str | Path, colorspace: str | None = None, working: str = LINEAR, ocio_config: str | None = None
) -> np.ndarray:
    """(H, W, C) float32 pixels in the working space; each file read once per options."""
    return _load(*_key(path), colorspace, working, ocio_config)


def texture_chain(
    path: str | Path, colorspace: str | None, working: str, ocio_config: str | None, mips: bool
) -> MipChain:
    """The image (with mip levels when `mips`) ready for the sampling kernels; cached."""
    return _chain(*_key(path), colorspace, working, ocio_config, mips)
