"""Render a texture graph straight over the unit UV square: no mesh, the "surface" is a grid."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from texbake.textures.graph import Samples, evaluate
from texbake.textures.nodes import record

# Rows evaluated at once: bounds memory for 8K renders.
ROWS_PER_CHUNK = 256


def grid_samples(
    width: int,
    height: int,
    row0: int,
    row1: int,
    needs: set[str],
    *,
    sub: tuple[float, float] = (0.5, 0.5),
    supersample: int = 1,
    **kw: Any,
) -> Samples:
    """Samples at one point of each texel of rows row0..row1-1 of a width x height image: at `sub`
    (the texel's (x, y) fraction, 0.5 its center), with the footprint of 1/`supersample` of a texel.

    UV (0, 0) is the bottom-left; row 0 is the top (v near 1). Position is (u, v, 0)
    and the normal +z, so solid textures render their z = 0 slice. Only the
    coordinates in `needs` ('uv', 'position', 'normal') are built.
    """
    u = (np.arange(width) + sub[0]) / width
    v = 1.0 - (np.arange(row0, row1) + sub[1]) / height
    k = float(supersample)
    uv = np.empty(((row1 - row0) * width, 2))
    uv[:, 0] = np.tile(u, row1 - row0)
    uv[:, 1] = np.repeat(v, width)
    n = len(uv)
    return Samples(
        uv=uv,
        position=np.column_stack([uv, np.zeros(n)]) if "position" in needs else None,
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)) if "normal" in needs else None,
        duv=np.array([[1.0 / (k * width), 0.0, 0.0, -1.0 / (k * height)]]),
        dposition=np.array([[1.0 / (k * width), 0.0, 0.0, 0.0, -1.0 / (k * height), 0.0]]),
        **kw,
    )


def coordinates_read(node: Any, named: dict[str, Any]) -> set[str]:
    """Which of 'uv', 'position', 'normal' a node graph reads (following named references)."""
    from texbake.config.textures import NodeBase, Slope, walk

    needs: set[str] = set()
    seen: set[str] = set()
    stack = [node]
    while stack:
        for _, item in walk(stack.pop()):
            if isinstance(item, str):
                if item in named and item not in seen:
                    seen.add(item)
                    stack.append(named[item])
            elif isinstance(item, NodeBase):
                needs |= {"position", "normal"} if item.coords == "triplanar" else {item.coords}
                if isinstance(item, Slope):
                    needs.add("normal")
    return needs


def render(
    node: Any,
    width: int,
    height: int,
    *,
    named: dict[str, Any] | None = None,
    base_dir: Path = Path("."),
    time: float = 0.0,
    supersample: int = 1,
) -> np.ndarray:
    """(H, W, C) float32 image of a texture node (a config node, `named` likewise) over the unit square,
    row 0 at the top.

    `supersample` k: each texel is the mean of k x k samples on a regular grid inside it, each with the
    footprint of its sub-texel (patterns filter over that, so edges and lines are box-filtered twice over).
    """
    named = dict(named or {})
    needs = coordinates_read(node, named)
    node, named = record(node), record(named)
    k = max(1, int(supersample))
    rows = []
    for row0 in range(0, height, ROWS_PER_CHUNK):
        row1 = min(row0 + ROWS_PER_CHUNK, height)
        total = None
        for a in range(k):
            for b in range(k):
                samples = grid_samples(
                    width,
                    height,
                    row0,
                    row1,
                    needs,
                    sub=((b + 0.5) / k, (a + 0.5) / k),
                    supersample=k,
                    base_dir=base_dir,
                    named=named,
                    time=time,
                )
                part = evaluate(node, samples)
                total = part if total is None else total + part
        assert total is not None
        rows.append((total / (k * k)).astype(np.float32).reshape(row1 - row0, width, -1))
    return np.concatenate(rows, axis=0)


def contact_sheet(
    tiles: list[tuple[str, np.ndarray]], columns: int = 6, label_height: int = 24, label_lines: int = 1
) -> np.ndarray:
    """Tiles in a grid, each with its label underneath: up to `label_lines` lines (split at newlines), each
    shortened to the tile's width so labels never run into their neighbours.

    Parameters
    ----------
    tiles : list of (label, (S, S, 3) display-ready image)
    columns : int

    Returns
    -------
    (H, W, 3) float32, row 0 at the top.
    """
    from texbake.io.images import draw_text, fit_text

    size = tiles[0][1].shape[0]
    gap = 8
    rows = -(-len(tiles) // columns)
    line_height = label_height - 4
    label_height = label_height + line_height * (label_lines - 1)
    cell_w, cell_h = size + gap, size + label_height + gap
    sheet = np.full((rows * cell_h + gap, min(columns, len(tiles)) * cell_w + gap, 3), 0.12, np.float32)
    labels = []
    for k, (label, image) in enumerate(tiles):
        r, c = divmod(k, columns)
        y, x = gap + r * cell_h, gap + c * cell_w
        sheet[y : y + size, x : x + size] = image[..., :3]
        lines = label.split("\n")[:label_lines] if label else []
        for n, line in enumerate(lines):
            baseline = y + size + label_height - 7 - line_height * (len(lines) - 1 - n)
            labels.append((x + 2, baseline, fit_text(line, size - 4)))
    return draw_text(sheet, labels, 16)
