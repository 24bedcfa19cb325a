"""Per-vertex tangent frames in the manner of MikkTSpace (Mikkelsen 2008).

What this shares with MikkTSpace, the convention Blender, Unity, Unreal,
Substance and glTF expect:
- per-face tangent and bitangent from positions and UVs, and the face's
  orientation sign (whether its UV winding is mirrored);
- corners are grouped per vertex *and* orientation: frames are per layout
  vertex, and UV seams split the vertices of mirrored charts;
- each corner's face tangent is projected onto the plane of the vertex
  normal (Gram-Schmidt) and the group averages them weighted by the corner
  angle, then normalizes;
- the bitangent is sign * (normal x tangent), recomputed per pixel from the
  interpolated normal and tangent ("bitangent sign" in the vertex's w).
What it does not replicate: MikkTSpace's welding of vertices by value and
its special handling of degenerate triangles (degenerate UV triangles here
take the frame of their neighbours through the vertex average, or an
arbitrary frame around the normal when they have none).
"""

from __future__ import annotations

import numpy as np

from texbake.io.meshes import Mesh
from texbake.uv.layout import UVLayout


def face_frames(positions: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-face dP/du, dP/dv and orientation sign.

    Parameters
    ----------
    positions : (F, 3, 3) corner positions
    uv : (F, 3, 2) corner UVs

    Returns
    -------
    dpdu, dpdv : (F, 3)
    sign : (F,) +1, or -1 where the UV winding is mirrored relative to the 3D winding; 0 for degenerate UVs.
    """
    e1, e2 = positions[:, 1] - positions[:, 0], positions[:, 2] - positions[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    ok = np.abs(det) > 1e-20
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * inv
    dpdv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * inv
    return dpdu, dpdv, np.sign(det) * ok


def vertex_tangents(mesh: Mesh, layout: UVLayout) -> np.ndarray:
    """(V', 4) tangent (xyz, unit, orthogonal to the vertex normal) and bitangent sign (w) per layout vertex.

    A layout vertex shared by faces of both orientations takes the sign of
    the larger angle total (UV seams split mirrored charts' vertices anyway).
    """
    corners = layout.vertex_map[layout.faces]  # (F, 3) mesh vertices
    p = mesh.positions[corners]
    dpdu, _, sign = face_frames(p, layout.uv[layout.faces])
    normals = mesh.normals[layout.vertex_map]  # (V', 3)

    # Corner angles (weights).
    angle = np.empty(corners.shape)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = (a * b).sum(axis=1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-30)
        angle[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))

    # Per corner: the face tangent projected onto the vertex normal's plane, normalized.
    vid = layout.faces.reshape(-1)
    n = normals[vid]
    t = np.repeat(dpdu, 3, axis=0)
    t = t - (t * n).sum(axis=1, keepdims=True) * n
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-30)
    w = (angle.reshape(-1) * (np.repeat(sign, 3) != 0))[:, None]

    tangent = np.zeros((len(layout.uv), 3))
    np.add.at(tangent, vid, t * w)
    sign_weight = np.zeros(len(layout.uv))
    np.add.at(sign_weight, vid, np.repeat(sign, 3) * w[:, 0])

    # Re-project (the sum drifts off the plane slightly) and normalize; frames for vertices with no usable face.
    tangent -= (tangent * normals).sum(axis=1, keepdims=True) * normals
    length = np.linalg.norm(tangent, axis=1, keepdims=True)
    fallback = np.cross(normals, np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    tangent = np.where(length > 1e-12, tangent / np.maximum(length, 1e-30), fallback / np.linalg.norm(fallback, axis=1, keepdims=True))
    return np.column_stack([tangent, np.where(sign_weight < 0, -1.0, 1.0)])
