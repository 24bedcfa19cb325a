"""Texture evaluation: a config texture node evaluated on per-texel coordinates."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from texbake.config.schema import CheckerTexture, ImageTexture, TextureSpec
from texbake.textures.image import load_texture_image, sample
from texbake.textures.procedural import checker
from texbake.textures.wrap import Wrap


def _fit_channels(rgb: np.ndarray, channels: int) -> np.ndarray:
    """An RGB color for an image of 1-4 channels (gray is the mean; alpha 0)."""
    gray = np.array([rgb.mean()], np.float32)
    base = rgb if channels >= 3 else gray
    return np.concatenate([base, np.zeros(channels - len(base), np.float32)])[:channels]


def evaluate(
    spec: TextureSpec,
    uv: np.ndarray,
    base_dir: Path,
    working_space: str = "lin_rec709",
    ocio_config: str | None = None,
) -> np.ndarray:
    """Evaluate a texture node at UVs.

    Parameters
    ----------
    spec : a texture node of the config
    uv : (N, 2) float
    base_dir : Path
        Folder that relative image paths are resolved against.

    Returns
    -------
    (N, C) float32, scene-linear.
    """
    if isinstance(spec, CheckerTexture):
        return checker(uv, spec.scale, np.asarray(spec.colors))
    if isinstance(spec, ImageTexture):
        image = load_texture_image(base_dir / spec.path, spec.colorspace, working_space, ocio_config)
        border = _fit_channels(np.asarray(spec.border_color, np.float32), image.pixels.shape[2])
        return sample(image.pixels, uv, spec.filter, Wrap(spec.wrap), border)
    raise TypeError(f"no evaluator for {type(spec).__name__}")
