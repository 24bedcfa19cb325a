"""Procedural patterns, evaluated on arrays of texture coordinates."""

from __future__ import annotations

import numpy as np


def checker(uv: np.ndarray, scale: tuple[float, float], colors: np.ndarray) -> np.ndarray:
    """Two-color checkerboard.

    Parameters
    ----------
    uv : (N, 2) float
    scale : cells along u and v across the unit square.
    colors : (2, C) float; colors[0] fills the cell at UV (0, 0).

    Returns
    -------
    (N, C) float32
    """
    cell = np.floor(uv[:, 0] * scale[0]).astype(np.int64) + np.floor(uv[:, 1] * scale[1]).astype(np.int64)
    return np.asarray(colors, dtype=np.float32)[cell & 1]
