"""A mesh's Surface: its layout's coverage (texbake.raster) with positions and normals at the texels."""

from __future__ import annotations

import numpy as np

from texbake.bake.surface import Surface
from texbake.io.meshes import Mesh
from texbake.raster import RasterStats, cover, face_derivatives, interpolate, normalize_rows
from texbake.uv.layout import UVLayout


def rasterize(mesh: Mesh, layout: UVLayout, width: int, height: int) -> tuple[Surface, RasterStats]:
    """Build the Surface of `mesh` in `layout` at `width` x `height` texels."""
    pixel, face, bary, stats = cover(layout.uv, layout.faces, width, height, layout.face_rank)
    # Attributes at texel centers.
    corners = np.ascontiguousarray(layout.vertex_map[layout.faces], dtype=np.int64)
    position = interpolate(np.ascontiguousarray(mesh.positions, dtype=np.float64), corners, face, bary)
    normal = interpolate(np.ascontiguousarray(mesh.normals, dtype=np.float64), corners, face, bary)
    normalize_rows(normal)
    surface = Surface(width=width, height=height, pixel=pixel, face=face, bary=bary, position=position, normal=normal)
    return surface, stats


def layout_derivatives(corner_values: np.ndarray, layout: UVLayout, width: int, height: int) -> np.ndarray:
    """Per face of `layout`, how a (F, 3, k) corner attribute changes per texel step: (F, 2k)."""
    return face_derivatives(corner_values, layout.uv, layout.faces, width, height)


def face_position_derivatives(mesh: Mesh, layout: UVLayout, width: int, height: int) -> np.ndarray:
    """Per face, how position changes per texel step: (F, 6) = (dP/dx, dP/dy)."""
    return layout_derivatives(mesh.positions[layout.vertex_map[layout.faces]], layout, width, height)
