"""Tangent frames: hand-computed values, MikkTSpace's properties, mirrored charts."""

from __future__ import annotations

import numpy as np
import trimesh

from texbake.bake.tangents import face_frames, vertex_tangents
from texbake.io.meshes import Mesh, primitive_mesh
from texbake.uv import projections as P
from texbake.uv.layout import UVLayout


def plane_with(uv) -> tuple[Mesh, UVLayout]:
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    mesh = Mesh("p", p, faces, np.tile([0, 0, 1.0], (4, 1)), np.asarray(uv, float))
    return mesh, UVLayout(mesh.uv, faces, np.arange(4), "existing")


def test_hand_computed_frames():
    # uv = (2x, y): dP/du = (0.5, 0, 0), dP/dv = (0, 1, 0); the winding agrees: sign +1.
    mesh, layout = plane_with([[0, 0], [2, 0], [2, 1], [0, 1]])
    dpdu, dpdv, sign = face_frames(mesh.positions[mesh.faces], mesh.uv[mesh.faces])
    np.testing.assert_allclose(dpdu, [[0.5, 0, 0]] * 2)
    np.testing.assert_allclose(dpdv, [[0, 1, 0]] * 2)
    assert sign.tolist() == [1, 1]
    np.testing.assert_allclose(vertex_tangents(mesh, layout), [[1, 0, 0, 1]] * 4)
    # Mirrored in u: the tangent points along -x and the bitangent sign flips.
    mesh, layout = plane_with([[0, 0], [-1, 0], [-1, 1], [0, 1]])
    np.testing.assert_allclose(vertex_tangents(mesh, layout), [[-1, 0, 0, -1]] * 4)


def test_frames_are_orthonormal_to_the_normals():
    mesh = primitive_mesh("torus")
    layout = P.cylindrical(mesh, axis=(0, 0, 1), height=0.3)
    t = vertex_tangents(mesh, layout)
    n = mesh.normals[layout.vertex_map]
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1, atol=1e-9)
    assert np.abs((t[:, :3] * n).sum(axis=1)).max() < 1e-9
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


def test_consistent_across_split_vertices():
    # A cylinder mapped cylindrically: vertices on the seam (u = 0 and u = 1) are split, and
    # the UV gradient is continuous across it, so both copies get the same frame.
    tm = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=32)
    side = np.abs(tm.face_normals[:, 2]) < 0.5
    mesh = Mesh("c", np.asarray(tm.vertices, float), np.asarray(tm.faces[side], np.int64), np.asarray(tm.vertex_normals, float))
    # Side vertices get radial normals (the caps are dropped).
    normals = mesh.positions * [1, 1, 0]
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    mesh = Mesh("c", mesh.positions, mesh.faces, np.where(length > 0, normals / np.maximum(length, 1e-30), [0, 0, 1.0]))
    layout = P.cylindrical(mesh, axis=(0, 0, 1), origin=(0, 0, -1), height=2.0)
    t = vertex_tangents(mesh, layout)
    copies = {}
    for lv, mv in enumerate(layout.vertex_map):
        copies.setdefault(int(mv), []).append(lv)
    split = [c for c in copies.values() if len(c) > 1]
    assert split
    for c in split:
        np.testing.assert_allclose(t[c], np.tile(t[c[0]], (len(c), 1)), atol=1e-9)
