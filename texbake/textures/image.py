"""Image textures: files loaded once into linear float (and their mip chains), by options."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from texbake.errors import InputError
from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import read_image
from texbake.textures.sampling import MipChain, build_mip_chain


def default_colorspace(is_float: bool) -> str:
    """sRGB for integer files, linear for float files (DESIGN.md)."""
    return LINEAR if is_float else SRGB


def select_channels(names: tuple[str, ...], wanted: tuple[str, ...] | None, path: str) -> list[int]:
    """Indices of the channels a texture uses: `wanted` by name, else all of 1-4 channels, else
    R, G, B (and A) by name when the file has them, else its first four.

    1 channel is gray, 2 gray + alpha, 3 RGB, 4 RGBA.
    """
    if wanted:
        missing = [w for w in wanted if w not in names]
        if missing:
            raise InputError(f"{path}: no channel named '{missing[0]}' (the file has: {', '.join(names)})")
        return [names.index(w) for w in wanted]
    if len(names) <= 4:
        return list(range(len(names)))
    for rgb in (("R", "G", "B", "A"), ("R", "G", "B")):
        if all(c in names for c in rgb):
            return [names.index(c) for c in rgb]
    return [0, 1, 2, 3]


@functools.lru_cache(maxsize=16)
def _load(
    path: str, mtime_ns: int, colorspace: str | None, working: str, ocio: str | None, channels: tuple[str, ...] | None
) -> np.ndarray:
    pixels, info = read_image(path)
    pixels = np.ascontiguousarray(pixels[..., select_channels(info.channel_names, channels, path)])
    src = colorspace or default_colorspace(info.is_float)
    return convert(pixels, src, working, ocio)


@functools.lru_cache(maxsize=16)
def _chain(
    path: str,
    mtime_ns: int,
    colorspace: str | None,
    working: str,
    ocio: str | None,
    mips: bool,
    channels: tuple[str, ...] | None,
) -> MipChain:
    pixels = _load(path, mtime_ns, colorspace, working, ocio, channels)
    return build_mip_chain(pixels) if mips else MipChain.single(pixels)


def _key(path: str | Path) -> tuple[str, int]:
    p = str(Path(path).resolve())
    return p, os.stat(p).st_mtime_ns


def load_texture_image(
    path: str | Path, colorspace: str | None = None, working: str = LINEAR, ocio_config: str | None = None
) -> np.ndarray:
    """(H, W, C) float32 pixels in the working space, C in 1..4; each file read once per options."""
    return _load(*_key(path), colorspace, working, ocio_config, None)


def texture_chain(
    path: str | Path,
    colorspace: str | None,
    working: str,
    ocio_config: str | None,
    mips: bool,
    channels: tuple[str, ...] | None = None,
) -> MipChain:
    """The image's channels (with mip levels when `mips`) ready for the sampling kernels; cached."""
    return _chain(*_key(path), colorspace, working, ocio_config, mips, channels)
