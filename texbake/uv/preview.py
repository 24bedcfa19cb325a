"""A picture of a UV layout: charts over a checker, outlined, overlaps in red."""

from __future__ import annotations

import numpy as np

from texbake.io.color import distinct_colors
from texbake.io.meshes import Mesh
from texbake.uv.layout import UVLayout
from texbake.uv.metrics import chart_labels


def layout_preview(mesh: Mesh, layout: UVLayout, size: int = 1024) -> np.ndarray:
    """(size, size, 3) float32 display image (sRGB values), row 0 at the top (v = 1).

    Covered texels show a checker (16 cells across the square) tinted per chart;
    chart outlines are dark; texels covered more than once are red; the rest is
    the dark background.
    """
    from texbake.texel_cover import cover

    pixel, face, _, stats = cover(layout.uv, layout.faces, size, size, layout.face_rank)
    _, label = chart_labels(layout)
    chart = np.full(size * size, -1, np.int64)
    chart[pixel[:, 1].astype(np.int64) * size + pixel[:, 0]] = label[face]
    grid = chart.reshape(size, size)

    image = np.empty((size, size, 3), np.float32)
    image[:] = 0.08
    j, i = np.nonzero(grid >= 0)
    cell = ((i * 16 // size) + (j * 16 // size)) % 2
    hue = distinct_colors(int(label.max()) + 1, soft=0.45)[grid[j, i]]
    image[j, i] = (0.55 + 0.3 * cell)[:, None] * hue
    # Outlines: covered texels with a 4-neighbour of another chart or none.
    padded = np.pad(grid, 1, constant_values=-1)
    center = padded[1:-1, 1:-1]
    edge = np.zeros_like(center, dtype=bool)
    for dj, di in ((0, 1), (2, 1), (1, 0), (1, 2)):
        edge |= padded[dj : dj + size, di : di + size] != center
    image[edge & (center >= 0)] = 0.02
    if stats.overlap_texels:
        p = stats.overlap_pixels
        image[p[:, 1], p[:, 0]] = (1.0, 0.05, 0.05)
    return image
