"""A mesh's Surface: its layout's coverage (texbake.texel_cover) with positions and normals at the texels."""

from __future__ import annotations

import numpy as np

from texbake.bake.surface import FaceData, Surface
from texbake.io.meshes import Mesh
from texbake.texel_cover import RasterStats, cover, face_derivatives, interpolate, normalize_rows
from texbake.uv.layout import UVLayout

# Barycentrics (b1, b2) of a face's three corners.
_CORNER_BARY = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def rasterize(mesh: Mesh, layout: UVLayout, width: int, height: int) -> tuple[Surface, RasterStats]:
    """Build the Surface of `mesh` in `layout` at `width` x `height` texels."""
    pixel, face, bary, stats = cover(layout.uv, layout.faces, width, height, layout.face_rank)
    # Attributes at texel centers.
    corners = np.ascontiguousarray(layout.vertex_map[layout.faces], dtype=np.int64)
    position = interpolate(np.ascontiguousarray(mesh.positions, dtype=np.float64), corners, face, bary)
    normal = interpolate(np.ascontiguousarray(mesh.normals, dtype=np.float64), corners, face, bary)
    normalize_rows(normal)
    # What texels read through their face: footprints, and the mesh's own UVs (texture transfer).
    input_uv = None if mesh.uv is None else mesh.uv[layout.vertex_map[layout.faces]]
    faces = FaceData(
        dposition=face_position_derivatives(mesh, layout, width, height),
        input_uv=input_uv,
        input_duv=None if input_uv is None else layout_derivatives(input_uv, layout, width, height),
        corners=corners,
        dbary=layout_derivatives(np.broadcast_to(_CORNER_BARY, (len(corners), 3, 2)), layout, width, height),
    )
    surface = Surface(width, height, pixel, face, bary, position, normal, faces)
    return surface, stats


def layout_derivatives(corner_values: np.ndarray, layout: UVLayout, width: int, height: int) -> np.ndarray:
    """Per face of `layout`, how a (F, 3, k) corner attribute changes per texel step: (F, 2k)."""
    return face_derivatives(corner_values, layout.uv, layout.faces, width, height)


def face_position_derivatives(mesh: Mesh, layout: UVLayout, width: int, height: int) -> np.ndarray:
    """Per face, how position changes per texel step: (F, 6) = (dP/dx, dP/dy)."""
    return layout_derivatives(mesh.positions[layout.vertex_map[layout.faces]], layout, width, height)
