"""Render a texture graph straight over the unit UV square: no mesh, the "surface" is a grid."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from texbake.textures.graph import Samples, evaluate

# Rows evaluated at once: bounds memory for 8K renders.
ROWS_PER_CHUNK = 256


def grid_samples(width: int, height: int, row0: int, row1: int, **kw: Any) -> Samples:
    """Samples at the texel centers of rows row0..row1-1 of a width x height image.

    UV (0, 0) is the bottom-left; row 0 is the top (v near 1). Position is (u, v, 0)
    and the normal +z, so solid textures render their z = 0 slice.
    """
    u = (np.arange(width) + 0.5) / width
    v = 1.0 - (np.arange(row0, row1) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    uv = np.column_stack([uu.ravel(), vv.ravel()])
    n = len(uv)
    step = np.array([[1.0 / width, 0.0, 0.0, -1.0 / height]])
    return Samples(
        uv=uv,
        position=np.column_stack([uv, np.zeros(n)]),
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
        duv=np.repeat(step, n, axis=0),
        dposition=np.repeat(np.array([[1.0 / width, 0, 0, 0, -1.0 / height, 0]]), n, axis=0),
        **kw,
    )


def render(node: Any, width: int, height: int, *, named: dict[str, Any] | None = None,
           base_dir: Path = Path("."), time: float = 0.0) -> np.ndarray:  # fmt: skip
    """(H, W, C) float32 image of a texture node over the unit square, row 0 at the top."""
    rows = []
    for row0 in range(0, height, ROWS_PER_CHUNK):
        row1 = min(row0 + ROWS_PER_CHUNK, height)
        samples = grid_samples(width, height, row0, row1, base_dir=base_dir, named=dict(named or {}), time=time)
        rows.append(evaluate(node, samples).astype(np.float32).reshape(row1 - row0, width, -1))
    return np.concatenate(rows, axis=0)


def contact_sheet(tiles: list[tuple[str, np.ndarray]], columns: int = 6, label_height: int = 24) -> np.ndarray:
    """Tiles in a grid, each with its label underneath.

    Parameters
    ----------
    tiles : list of (label, (S, S, 3) display-ready image)
    columns : int

    Returns
    -------
    (H, W, 3) float32, row 0 at the top.
    """
    from texbake.io.images import draw_text

    size = tiles[0][1].shape[0]
    gap = 8
    rows = -(-len(tiles) // columns)
    cell_w, cell_h = size + gap, size + label_height + gap
    sheet = np.full((rows * cell_h + gap, min(columns, len(tiles)) * cell_w + gap, 3), 0.12, np.float32)
    for k, (label, image) in enumerate(tiles):
        r, c = divmod(k, columns)
        y, x = gap + r * cell_h, gap + c * cell_w
        sheet[y : y + size, x : x + size] = image[..., :3]
    for k, (label, _) in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet = draw_text(sheet, gap + c * cell_w + 2, gap + r * cell_h + size + label_height - 7, label, 16)
    return sheet
