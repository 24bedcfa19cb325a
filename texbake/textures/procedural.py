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


# Box filters of edges --------------------------------------------------------------------
#
# A pattern point-sampled at texel centers stair-steps its edges and loses lines thinner than a texel.
# Each pattern below takes `widths`: (N, D) or (1, D), the size of a texel's footprint along each axis
# in the pattern's own units (cells), and returns the box-filtered coverage of that footprint: exact
# for the separable patterns (checker, mortar lines: the integral of a pulse train, as in Apodaca and
# Gritz's "filteredpulsetrain" and pbrt's filtered checkerboard), a linear ramp one footprint wide
# across the edge for the others (distance-field coverage). None: point-sampled.

_TINY = 1e-9  # footprints below this are point samples


def filtered_pulse(x: np.ndarray, width: float, w: np.ndarray | None) -> np.ndarray:
    """Box filter over [x - w/2, x + w/2] of the unit-period pulse train that is 1 on [0, width) of each
    period; (N,) in [0, 1]. `w` (N,) or (1,) is the filter width in periods (None or 0: point sampled)."""
    point = ((x - np.floor(x)) < width).astype(np.float64)
    if w is None:
        return point
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), x.shape)

    def integral(t: np.ndarray) -> np.ndarray:
        whole = np.floor(t)
        return whole * width + np.minimum(t - whole, width)

    safe = np.maximum(w, _TINY)
    filtered = (integral(x + safe / 2) - integral(x - safe / 2)) / safe
    return np.where(w > _TINY, np.clip(filtered, 0.0, 1.0), point)


def filtered_power_saw(x: np.ndarray, power: float, w: np.ndarray | None) -> np.ndarray:
    """Box filter of frac(x)^power (a saw-tooth, sharp where it wraps) over widths `w` (None: point)."""
    point = (x - np.floor(x)) ** power
    if w is None:
        return point
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), x.shape)

    def integral(t: np.ndarray) -> np.ndarray:
        whole = np.floor(t)
        return (whole + (t - whole) ** (power + 1)) / (power + 1)

    safe = np.maximum(w, _TINY)
    filtered = (integral(x + safe / 2) - integral(x - safe / 2)) / safe
    return np.where(w > _TINY, filtered, point)


def edge_coverage(distance: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """Share of a footprint `w` wide on the negative side of an edge at signed `distance`; (N,) in [0, 1]."""
    if w is None:
        return (distance < 0).astype(np.float64)
    w = np.maximum(np.broadcast_to(np.asarray(w, dtype=np.float64), distance.shape), _TINY)
    return np.clip(0.5 - distance / w, 0.0, 1.0)


def _axis(widths: np.ndarray | None, axis: int) -> np.ndarray | None:
    return None if widths is None else widths[:, axis]


def _longest(widths: np.ndarray | None) -> np.ndarray | None:
    return None if widths is None else widths.max(axis=1)


# Patterns ----------------------------------------------------------------------------------


def checker(points: np.ndarray, scale, widths: np.ndarray | None = None) -> np.ndarray:
    """(N,) weight of the second color: the cell's parity (0 at the origin cell), box-filtered over `widths`
    (in cells per axis). Works in 2D and 3D."""
    q = _cells(points, scale)
    if widths is None:
        return (np.floor(q).astype(np.int64).sum(axis=1) & 1).astype(np.float64)
    # Parity is the product of per-axis square waves (+1 on even cells): separable, so filtered exactly.
    sign = np.ones(len(q))
    for a in range(q.shape[1]):
        sign = sign * (2.0 * filtered_pulse(q[:, a] / 2, 0.5, widths[:, a] / 2) - 1.0)
    return 0.5 - 0.5 * sign


def _mortar_lines(fx: np.ndarray, fy: np.ndarray, hx: float, hy: float, widths: np.ndarray | None) -> np.ndarray:
    """Coverage of mortar lines 2 hx and 2 hy wide centered on the integers of x and y (both axes)."""
    mx = filtered_pulse(fx + hx, 2 * hx, _axis(widths, 0))
    my = filtered_pulse(fy + hy, 2 * hy, _axis(widths, 1))
    return 1.0 - (1.0 - mx) * (1.0 - my)  # the footprint's share off both lines: a product (separable)


def tile_cells(points: np.ndarray, scale) -> tuple[np.ndarray, np.ndarray]:
    """(N,) column and row of the tile each point is in."""
    q = np.floor(_cells(points[:, :2], scale)).astype(np.int64)
    return q[:, 0], q[:, 1]


def tiles(points: np.ndarray, scale, mortar: float, widths: np.ndarray | None = None) -> np.ndarray:
    """(N,) mortar coverage in [0, 1]: lines `mortar` wide (a fraction of a tile), filtered over `widths`."""
    q = _cells(points[:, :2], scale)
    return _mortar_lines(q[:, 0], q[:, 1], mortar / 2, mortar / 2, widths)


def brick_cells(points: np.ndarray, scale, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """(N,) brick column (in its row's shifted frame) and row of each point."""
    q = _cells(points[:, :2], scale)
    row = np.floor(q[:, 1])
    x = q[:, 0] + shift * (row.astype(np.int64) & 1)
    return np.floor(x).astype(np.int64), row.astype(np.int64)


def bricks(points: np.ndarray, scale, mortar: float, shift: float, widths: np.ndarray | None = None) -> np.ndarray:
    """(N,) mortar coverage in [0, 1]. Odd rows are shifted by `shift` bricks; mortar is a fraction of the
    brick height, the same thickness on both axes; filtered over `widths` (in bricks per axis)."""
    scale = np.asarray(scale, dtype=np.float64)
    q = _cells(points[:, :2], scale)
    row = np.floor(q[:, 1])
    x = q[:, 0] + shift * (row.astype(np.int64) & 1)
    hy = mortar / 2
    hx = hy * scale[0] / scale[1]
    return _mortar_lines(x, q[:, 1], hx, hy, widths)


def circular_tiles(points: np.ndarray, scale, radius: float, widths: np.ndarray | None = None) -> np.ndarray:
    """(N,) tile coverage in [0, 1]: a disc of `radius` cells around each cell center."""
    q = _cells(points[:, :2], scale)
    f = q - np.floor(q) - 0.5
    return edge_coverage(np.hypot(f[:, 0], f[:, 1]) - radius, _longest(widths))


def octagonal_tiles(
    points: np.ndarray, scale, corner: float, mortar: float, widths: np.ndarray | None = None
) -> np.ndarray:
    """(N, 3) coverage of the octagon, the small square (where four octagons meet) and the mortar."""
    q = _cells(points[:, :2], scale)
    f = np.abs(q - np.floor(q) - 0.5)
    # Signed distance (in cells) to the octagon: the cell square with its corners cut.
    d = np.maximum(f.max(axis=1) - 0.5, (f.sum(axis=1) - (1 - corner)) / np.sqrt(2))
    half = mortar / 2
    w = _longest(widths)
    octagon = edge_coverage(d + half, w)
    square = 1.0 - edge_coverage(d - half, w)
    return np.stack([octagon, square, np.clip(1.0 - octagon - square, 0.0, 1.0)], axis=1)


def element_hash(column: np.ndarray, row: np.ndarray, seed: int) -> np.ndarray:
    """(N,) uniform values in [0, 1) from an element's integer (column, row) and a seed (SplitMix64's
    finalizer of a combined key): the same element always draws the same value."""
    with np.errstate(over="ignore"):
        key = (
            (column.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15))
            ^ (row.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F))
            ^ np.uint64(seed & 0xFFFFFFFF) * np.uint64(0x165667B19E3779F9)
        )
        key ^= key >> np.uint64(30)
        key *= np.uint64(0xBF58476D1CE4E5B9)
        key ^= key >> np.uint64(27)
        key *= np.uint64(0x94D049BB133111EB)
        key ^= key >> np.uint64(31)
    return (key >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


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
