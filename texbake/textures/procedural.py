"""Procedural patterns as functions of texture-space points.

Each function takes (N, D) points already mapped by the node's transform and
returns a per-point selector or a scalar in [0, 1] (N,); the graph turns
them into colors. Cells are laid out from the origin, so cell (0, 0) spans
[0, 1/scale)^2 in UV.
"""

from __future__ import annotations

import numpy as np


def _cells(points: np.ndarray, scale: np.ndarray) -> np.ndarray:
    return points * np.asarray(scale, dtype=np.float64)


def checker(points: np.ndarray, scale) -> np.ndarray:
    """(N,) int 0/1: parity of the cell; 0 at the origin cell. Works in 2D and 3D."""
    cells = np.floor(_cells(points, scale)).astype(np.int64)
    return cells.sum(axis=1) & 1


def tiles(points: np.ndarray, scale, mortar: float) -> np.ndarray:
    """(N,) bool: True on mortar lines of width `mortar` (fraction of a tile)."""
    q = _cells(points[:, :2], scale)
    f = q - np.floor(q)
    half = mortar / 2
    return ((f < half) | (f > 1 - half)).any(axis=1)


def bricks(points: np.ndarray, scale, mortar: float, shift: float) -> np.ndarray:
    """(N,) bool: True on mortar. Odd rows are shifted by `shift` bricks; mortar is a
    fraction of the brick height, the same thickness on both axes."""
    scale = np.asarray(scale, dtype=np.float64)
    q = _cells(points[:, :2], scale)
    row = np.floor(q[:, 1])
    x = q[:, 0] + shift * (row.astype(np.int64) & 1)
    fx, fy = x - np.floor(x), q[:, 1] - row
    hy = mortar / 2
    hx = hy * scale[0] / scale[1]
    return (fy < hy) | (fy > 1 - hy) | (fx < hx) | (fx > 1 - hx)


def circular_tiles(points: np.ndarray, scale, radius: float) -> np.ndarray:
    """(N,) bool: True inside a tile (a disc of `radius` cells around each cell center)."""
    q = _cells(points[:, :2], scale)
    f = q - np.floor(q) - 0.5
    return np.hypot(f[:, 0], f[:, 1]) < radius


def octagonal_tiles(points: np.ndarray, scale, corner: float, mortar: float) -> np.ndarray:
    """(N,) int: 0 octagon, 1 small square (where four octagons meet), 2 mortar."""
    q = _cells(points[:, :2], scale)
    f = np.abs(q - np.floor(q) - 0.5)
    # Signed distance (in cells) to the octagon: the cell square with its corners cut.
    d = np.maximum(f.max(axis=1) - 0.5, (f.sum(axis=1) - (1 - corner)) / np.sqrt(2))
    half = mortar / 2
    return np.where(np.abs(d) <= half, 2, np.where(d > half, 1, 0))


def smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    """Hermite step from 0 at edge0 to 1 at edge1."""
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def ramp(x: np.ndarray, positions: np.ndarray, colors: np.ndarray, interpolation: str = "linear") -> np.ndarray:
    """Piecewise color ramp.

    Parameters
    ----------
    x : (N,) float
    positions : (S,) increasing float
    colors : (S, C) float
    interpolation : {'linear', 'smooth', 'constant'}

    Returns
    -------
    (N, C) float64; below the first stop its color, above the last the last.
    """
    positions = np.asarray(positions, dtype=np.float64)
    colors = np.asarray(colors, dtype=np.float64)
    if len(positions) == 1:
        return np.broadcast_to(colors[0], (len(x), colors.shape[1])).copy()
    k = np.clip(np.searchsorted(positions, x, side="right") - 1, 0, len(positions) - 2)
    lo, hi = positions[k], positions[k + 1]
    span = np.where(hi > lo, hi - lo, 1.0)
    t = np.clip((x - lo) / span, 0.0, 1.0)
    if interpolation == "constant":
        t = (x >= hi).astype(np.float64)
    elif interpolation == "smooth":
        t = t * t * (3 - 2 * t)
    return colors[k] * (1 - t)[:, None] + colors[k + 1] * t[:, None]
