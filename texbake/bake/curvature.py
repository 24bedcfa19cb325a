"""Curvature and cavity estimated on a mesh's vertices (interpolated per texel by the bakers)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from texbake.errors import InputError
from texbake.io.meshes import Mesh, same_position

# Neighbour pairs a cavity estimate may gather (about 8 bytes x 3 each) before it refuses.
MAX_CAVITY_PAIRS = 60_000_000


def welded(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices merged by position (UV and normal seams joined): positions (W, 3), unit normals (W, 3), and
    the welded index (V,) of every mesh vertex."""
    first, inverse = same_position(mesh.positions)
    n = np.zeros((len(first), 3))
    np.add.at(n, inverse, mesh.normals)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    return mesh.positions[first], n, inverse


def vertex_curvature(mesh: Mesh) -> np.ndarray:
    """(V,) mean curvature per vertex, from the normals' change along edges.

    For an edge (i, j): (n_i - n_j) . (p_i - p_j) / |p_i - p_j|^2 is the normal curvature along it
    (exactly 1/r on a sphere of radius r); each vertex averages its edges. Vertices at the same
    position are merged first, so UV and normal seams do not break the estimate.
    """
    p, n, inverse = welded(mesh)
    f = inverse[mesh.faces]
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    edges = edges[edges[:, 0] != edges[:, 1]]
    dp = p[edges[:, 0]] - p[edges[:, 1]]
    k = ((n[edges[:, 0]] - n[edges[:, 1]]) * dp).sum(axis=1) / np.maximum((dp * dp).sum(axis=1), 1e-30)
    total = np.bincount(edges.ravel(), weights=np.repeat(k, 2), minlength=len(p))
    count = np.bincount(edges.ravel(), minlength=len(p))
    return (total / np.maximum(count, 1))[inverse]


def vertex_cavity(mesh: Mesh, radius: float, contrast: float) -> np.ndarray:
    """(V,) cavity in [0, 1]: 1 - clamp(contrast * d / radius), d the depth of the vertex below the
    area-weighted mean of the vertices within `radius` of it, along its normal (+ in pits).

    On the inside of a sphere of radius R the mean of a cap of chord radius r lies r^2 / (4 R) above
    the vertex; convex and flat surface give d <= 0, so 1.
    """
    p, n, inverse = welded(mesh)
    f = inverse[mesh.faces]
    face_area = 0.5 * np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1)
    area = np.bincount(f.ravel(), weights=np.repeat(face_area / 3, 3), minlength=len(p))
    tree = cKDTree(p)
    sample = np.linspace(0, len(p) - 1, min(len(p), 256)).astype(np.int64)
    estimate = tree.query_ball_point(p[sample], radius, return_length=True).mean() * len(p) / 2
    if estimate > MAX_CAVITY_PAIRS:
        raise InputError(
            f"{mesh.source or mesh.name}: cavity radius {radius:g} spans about {estimate:.3g} vertex pairs;"
            f" give a smaller radius"
        )
    pairs = tree.query_pairs(radius, output_type="ndarray")
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    weight = area + np.bincount(i, weights=area[j], minlength=len(p))
    mean = area[:, None] * p
    for axis in range(3):
        mean[:, axis] += np.bincount(i, weights=area[j] * p[j, axis], minlength=len(p))
    mean /= np.maximum(weight, 1e-300)[:, None]
    depth = ((mean - p) * n).sum(axis=1)
    return (1.0 - np.clip(contrast * depth / radius, 0.0, 1.0))[inverse]
