"""Surface frames at ray hits and at points given by barycentrics: compiled, one pass over the points.

Conventions: barycentrics are Embree's (u, v), the point (1 - u - v) p0 + u p1 + v p2; every output is
float64. The kernels release the GIL, so path batches on several threads run them side by side.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def hit_frames(positions, faces, normals, face, bary, wo):  # pragma: no cover - compiled
    """Position, shading normal and geometric normal at hits, both normals turned toward -wo.

    Parameters
    ----------
    positions : (V, 3) float32, faces : (F, 3) int32, normals : (V, 3) float
        The scene's vertices, faces and unit vertex normals.
    face : (N,) int, bary : (N, 2) float, wo : (N, 3) float
        The face hit, where on it, and the direction of the ray that hit it.

    Returns
    -------
    position, normal, geometric_normal : (N, 3) float64
    """
    n = face.shape[0]
    p_out = np.empty((n, 3))
    n_out = np.empty((n, 3))
    g_out = np.empty((n, 3))
    for k in range(n):
        f = face[k]
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        u, v = float(bary[k, 0]), float(bary[k, 1])
        w = 1.0 - u - v
        e1 = np.empty(3)
        e2 = np.empty(3)
        for c in range(3):
            p0, p1, p2 = float(positions[i0, c]), float(positions[i1, c]), float(positions[i2, c])
            p_out[k, c] = w * p0 + u * p1 + v * p2
            n_out[k, c] = w * normals[i0, c] + u * normals[i1, c] + v * normals[i2, c]
            e1[c], e2[c] = p1 - p0, p2 - p0
        gx = e1[1] * e2[2] - e1[2] * e2[1]
        gy = e1[2] * e2[0] - e1[0] * e2[2]
        gz = e1[0] * e2[1] - e1[1] * e2[0]
        gl = max(np.sqrt(gx * gx + gy * gy + gz * gz), 1e-30)
        gx, gy, gz = gx / gl, gy / gl, gz / gl
        if gx * wo[k, 0] + gy * wo[k, 1] + gz * wo[k, 2] > 0:
            gx, gy, gz = -gx, -gy, -gz
        nx, ny, nz = n_out[k, 0], n_out[k, 1], n_out[k, 2]
        nl = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-30)
        if nx * gx + ny * gy + nz * gz < 0:
            nl = -nl
        n_out[k, 0], n_out[k, 1], n_out[k, 2] = nx / nl, ny / nl, nz / nl
        g_out[k, 0], g_out[k, 1], g_out[k, 2] = gx, gy, gz
    return p_out, n_out, g_out


@numba.njit(cache=True, nogil=True)
def points_on_faces(corners, corner_normals, rows, bary):  # pragma: no cover - compiled
    """Positions and unit normals at barycentrics `bary` (N, 2) of the triangles `rows` (N,) of
    `corners` / `corner_normals` (T, 3, 3); (N, 3) float64 each."""
    n = rows.shape[0]
    p_out = np.empty((n, 3))
    n_out = np.empty((n, 3))
    for k in range(n):
        r = rows[k]
        u, v = bary[k, 0], bary[k, 1]
        w = 1.0 - u - v
        for c in range(3):
            p_out[k, c] = w * corners[r, 0, c] + u * corners[r, 1, c] + v * corners[r, 2, c]
            n_out[k, c] = w * corner_normals[r, 0, c] + u * corner_normals[r, 1, c] + v * corner_normals[r, 2, c]
        nl = max(np.sqrt(n_out[k, 0] ** 2 + n_out[k, 1] ** 2 + n_out[k, 2] ** 2), 1e-30)
        n_out[k, 0], n_out[k, 1], n_out[k, 2] = n_out[k, 0] / nl, n_out[k, 1] / nl, n_out[k, 2] / nl
    return p_out, n_out
