"""Mesh loading through trimesh, facts, and export."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from texbake.errors import InputError
from texbake.io.meshes import load_mesh, mesh_facts, write_obj


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "off", "glb"])
def test_formats_load(tmp_path, ext):
    path = tmp_path / f"torus.{ext}"
    trimesh.creation.torus(major_radius=1, minor_radius=0.3).export(path)
    mesh = load_mesh(path)
    assert mesh.faces.shape[1] == 3 and len(mesh.faces) > 100
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-6)
    assert mesh.name == "torus"


def test_quads_are_triangulated_in_order(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n")
    mesh = load_mesh(path)
    assert len(mesh.faces) == 4
    # Faces keep the file's order: the first two triangles come from the first quad.
    centers = mesh.positions[mesh.faces].mean(axis=1)
    assert (centers[:2, 0] < 1).all() and (centers[2:, 0] > 1).all()


def test_obj_uvs_keep_their_seams():
    from conftest import shared_mesh

    mesh = load_mesh(shared_mesh("spot.obj"))
    assert mesh.uv is not None and len(mesh.uv) == 3225  # one vertex per (v, vt) pair


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "no triangle"),
        ("v 0 0 0\nv 1 0 0\n", "no triangle"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\n", "no triangle"),
    ],
)
def test_bad_meshes_get_clear_errors(tmp_path, content, message):
    path = tmp_path / "bad.obj"
    path.write_text(content)
    with pytest.raises(InputError, match=message) as info:
        load_mesh(path)
    assert "bad.obj" in str(info.value)


def test_unreadable_binary_mesh(tmp_path):
    path = tmp_path / "bad.glb"
    path.write_bytes(b"\x00garbage" * 10)
    with pytest.raises(InputError, match="bad.glb"):
        load_mesh(path)


def test_facts_of_a_box(tmp_path):
    path = tmp_path / "box.obj"
    trimesh.creation.box(extents=(2, 2, 2)).export(path)
    facts = mesh_facts(path)
    assert facts["faces"] == 12 and facts["watertight"] is True and facts["degenerate_faces"] == 0
    assert facts["bounds"] == [[-1, -1, -1], [1, 1, 1]]
    assert facts["surface_area"] == pytest.approx(24.0)


def test_obj_writer_round_trips(tmp_path):
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    uv = np.array([[0, 0], [1, 0], [0, 1]], float)
    normals = np.tile([0, 0, 1.0], (3, 1))
    write_obj(tmp_path / "t.obj", positions, np.array([[0, 1, 2]]), uv, normals, texture="t_albedo.png")
    assert "map_Kd t_albedo.png" in (tmp_path / "t.mtl").read_text()
    back = load_mesh(tmp_path / "t.obj")
    np.testing.assert_allclose(back.uv, uv)
    np.testing.assert_allclose(back.positions, positions)
