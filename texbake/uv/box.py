"""Box projection charts: each face projected along the dominant axis of its normal."""

from __future__ import annotations

import numpy as np

from texbake.io.meshes import Mesh

# For a dominant axis k, the two axes kept (u, v), right-handed seen from +k.
_KEPT_AXES = np.array([[1, 2], [2, 0], [0, 1]])


def box_charts(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Split a mesh into planar-projected charts, one per connected run of faces
    whose normals share a dominant signed axis (six directions).

    Each chart is projected onto the plane of its axis and mirrored for the
    negative directions, so every triangle keeps a front-facing (CCW) UV winding.
    UVs are in mesh units; the packer scales and places them.

    Returns
    -------
    uv : (V', 2) float64
    faces : (F, 3) int64
        Into `uv`, face i is face i of the mesh.
    vertex_map : (V',) int64
        Mesh vertex of each chart vertex.
    charts : int
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    tri = mesh.positions[mesh.faces]  # (F, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.abs(normal).argmax(axis=1)
    sign = np.sign(normal[np.arange(len(normal)), axis])
    sign[sign == 0] = 1
    direction = axis * 2 + (sign < 0)  # 0..5

    # Charts: faces that share an edge and a direction.
    n_faces = len(mesh.faces)
    edges = np.sort(mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edge_face = np.repeat(np.arange(n_faces), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    e, f = edges[order], edge_face[order]
    same = (e[1:] == e[:-1]).all(axis=1)
    a, b = f[:-1][same], f[1:][same]
    keep = direction[a] == direction[b]
    graph = sp.coo_matrix((np.ones(keep.sum()), (a[keep], b[keep])), shape=(n_faces, n_faces))
    n_charts, label = connected_components(graph, directed=False)

    # Project each face's corners; mirror u for negative directions.
    kept = _KEPT_AXES[axis]  # (F, 2)
    uv = np.take_along_axis(tri, kept[:, None, :].repeat(3, axis=1), axis=2)  # (F, 3, 2)
    uv[sign < 0, :, 0] *= -1

    # One chart vertex per (chart, mesh vertex).
    key = label[:, None].astype(np.int64) * len(mesh.positions) + mesh.faces
    unique, inverse = np.unique(key.ravel(), return_inverse=True)
    uv_vertices = np.zeros((len(unique), 2))
    uv_vertices[inverse] = uv.reshape(-1, 2)

    # Lay the charts side by side: xatlas's packer merges charts that overlap in UV.
    chart_of = unique // len(mesh.positions)
    lo = np.full((n_charts, 2), np.inf)
    hi = np.full((n_charts, 2), -np.inf)
    np.minimum.at(lo, chart_of, uv_vertices)
    np.maximum.at(hi, chart_of, uv_vertices)
    size = hi - lo
    gap = 0.1 * size.max() + 1e-9
    start = np.concatenate([[0.0], np.cumsum(size[:-1, 0] + gap)])
    uv_vertices += np.stack([start, np.zeros(n_charts)], axis=1)[chart_of] - lo[chart_of]
    return uv_vertices, inverse.reshape(-1, 3).astype(np.int64), unique % len(mesh.positions), int(n_charts)
