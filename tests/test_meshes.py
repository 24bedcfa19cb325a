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
        ("", "empty"),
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


def test_the_files_own_normals_are_kept(tmp_path):
    # Normals a file states (here: tilted, unlike any computed ones) survive loading, also where the
    # file is split by material; copies that differ (a hard edge) stay apart.
    text = (
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0.6 0 0.8\nvn 0 0.6 0.8\n"
        "usemtl a\nf 1//1 2//1 3//1\nusemtl b\nf 1//2 3//2 4//2\n"
    )
    (tmp_path / "n.obj").write_text(text)
    mesh = load_mesh(tmp_path / "n.obj")
    np.testing.assert_allclose(mesh.normals[mesh.faces[0]], np.tile([0.6, 0, 0.8], (3, 1)))
    np.testing.assert_allclose(mesh.normals[mesh.faces[1]], np.tile([0, 0.6, 0.8], (3, 1)))


def test_obj_parts_and_materials_in_file_order(tmp_path):
    # trimesh splits this file by material and returns the pieces out of order: texbake puts the
    # triangles back in file order and labels each with its object and material.
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\n"
    text += "o body\nusemtl red\nf 1 2 3\nusemtl blue\nf 1 3 4\no lid\nusemtl red\nf 5 6 7\n"
    (tmp_path / "p.obj").write_text(text)
    mesh = load_mesh(tmp_path / "p.obj")
    np.testing.assert_allclose(mesh.positions[mesh.faces][:, 0], [[0, 0, 0], [0, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(mesh.positions[mesh.faces][:, 2], [[1, 1, 0], [0, 1, 0], [1, 1, 1]])
    part, material = mesh.labels("part"), mesh.labels("material")
    assert part.names == ("body", "lid") and part.face.tolist() == [0, 0, 1]
    assert material.names == ("red", "blue") and material.face.tolist() == [0, 1, 0]
    facts = mesh_facts(tmp_path / "p.obj")
    assert facts["parts"] == ["body", "lid"] and facts["materials"] == ["red", "blue"]


def test_gltf_nodes_are_parts_placed_by_their_transforms(tmp_path):
    scene = trimesh.Scene()
    scene.add_geometry(
        trimesh.creation.box(), node_name="lid_low", transform=trimesh.transformations.translation_matrix([3, 0, 0])
    )
    scene.add_geometry(trimesh.creation.icosphere(subdivisions=1), node_name="body_low")
    scene.export(tmp_path / "s.glb")
    mesh = load_mesh(tmp_path / "s.glb")
    part = mesh.labels("part")
    assert sorted(part.names) == ["body_low", "lid_low"]
    lid = mesh.faces[part.face == part.names.index("lid_low")]
    np.testing.assert_allclose(mesh.positions[lid].reshape(-1, 3).mean(axis=0), [3, 0, 0], atol=1e-6)
    # The file's normals: trimesh's 8-vertex box has corner normals (+-1, +-1, +-1) / sqrt(3).
    np.testing.assert_allclose(np.abs(mesh.normals[lid]), 3**-0.5, atol=1e-6)


def test_written_normals_read_back_to_float_precision(tmp_path):
    # Engines compute MikkTSpace from the normals in the file: they must be ours, not rounded copies.
    rng = np.random.default_rng(0)
    p = rng.normal(size=(30, 3))
    n = rng.normal(size=(30, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    faces = np.arange(30).reshape(10, 3)
    write_obj(tmp_path / "w.obj", p, faces, rng.random((30, 2)), n)
    text = (tmp_path / "w.obj").read_text()
    assert "\ns 1\n" in text  # smooth: importers keep the stated normals shared across faces
    mesh = load_mesh(tmp_path / "w.obj")
    np.testing.assert_allclose(mesh.normals[mesh.faces], n[faces], atol=1e-8)


def test_obj_names_with_vertex_colors(tmp_path):
    # `v x y z r g b` lines: positions are the first three numbers.
    text = "o a\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nf 1 2 3\no b\nv 0 0 1 1 1 1\nv 1 0 1 1 1 1\nv 1 1 1 1 1 1\nf 4 5 6\n"
    (tmp_path / "c.obj").write_text(text)
    mesh = load_mesh(tmp_path / "c.obj")
    part = mesh.labels("part")
    assert part.names == ("a", "b")
    np.testing.assert_allclose(mesh.positions[mesh.faces[part.face == 1]][:, :, 2], 1)
    assert mesh.colors is not None


def test_stl_is_welded_with_hard_edges_kept(tmp_path):
    """STL is a triangle soup: welded by position, split where faces meet at more than 60 degrees."""
    trimesh.creation.box().export(tmp_path / "box.stl")
    sphere = trimesh.creation.icosphere(subdivisions=2)
    sphere.export(tmp_path / "sphere.stl")
    box = load_mesh(tmp_path / "box.stl")
    assert len(box.positions) == 24  # 4 corners per side: each side flat
    np.testing.assert_allclose(np.abs(box.normals).max(axis=1), 1.0)
    assert len(load_mesh(tmp_path / "sphere.stl").positions) == len(sphere.vertices)  # smooth: one vertex each


def test_box_and_cylinder_primitives_keep_hard_edges():
    from texbake.io.meshes import primitive_mesh

    box = primitive_mesh("box")
    assert len(box.positions) == 24 and sorted(np.round(box.normals, 9).tolist()) == sorted(
        [list(v) for v in np.repeat(np.vstack([np.eye(3), -np.eye(3)]), 4, axis=0)]
    )
    cylinder = primitive_mesh("cylinder")
    caps = np.abs(cylinder.normals[:, 2]) > 0.999
    sides = np.abs(cylinder.normals[:, 2]) < 1e-9
    assert (caps | sides).all() and caps.sum() == 2 * 48 + 2


def test_info_lists_a_glb_material(tmp_path):
    from texbake.io.meshes import mesh_facts, write_glb

    write_glb(
        tmp_path / "m.glb",
        np.eye(3),
        np.array([[0, 1, 2]]),
        np.zeros((3, 2)),
        np.tile([0, 0, 1.0], (3, 1)),
        texture_rgb8=np.zeros((4, 4, 3), np.uint8),
    )
    assert mesh_facts(tmp_path / "m.glb")["materials"] == ["material 0"]


def test_a_placed_mesh_keeps_its_file_coordinates_exactly():
    """What is defined in the file's coordinates (tangent frames, the output mesh, position bounds) comes
    from the file's own arrays, bit for bit, not from a world round trip."""
    from texbake.bake.tangents import object_tangents
    from texbake.io.meshes import place
    from texbake.rotation import euler_xyz
    from texbake.uv import existing_layout

    mesh = load_mesh_from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    m = np.eye(4)
    m[:3, :3] = euler_xyz((30.0, 40.0, 50.0)) * 3.7
    m[:3, 3] = (10.0, -20.0, 30.0)
    placed = place(mesh, m)
    assert not np.array_equal(placed.positions, mesh.positions)
    assert np.array_equal(placed.file_positions, mesh.positions) and np.array_equal(placed.file_normals, mesh.normals)
    layout = existing_layout(mesh)
    for a, b in zip(object_tangents(placed, layout), object_tangents(mesh, layout)):
        assert np.array_equal(a, b)


def load_mesh_from_trimesh(tm: trimesh.Trimesh):
    """A texbake Mesh of a trimesh, with spherical UVs (so it has a layout of its own)."""
    from texbake.io.meshes import Mesh

    p = np.asarray(tm.vertices, np.float64)
    uv = np.column_stack([np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi) + 0.5, p[:, 2] * 0.5 + 0.5])
    return Mesh("ico", p, np.asarray(tm.faces, np.int64), np.asarray(tm.vertex_normals, np.float64), uv=uv)


def test_glb_normals_and_tangents_are_unit_even_on_degenerate_faces(tmp_path):
    """The glTF validator's ACCESSOR_VECTOR3_NON_UNIT: a vertex of only degenerate faces has no normal and a
    corner there no tangent; the GLB still stores unit vectors (and tangent w = +-1)."""
    import json
    import struct

    from texbake.io.meshes import write_glb

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 0], [2, 2, 0]], float)
    faces = np.array([[0, 1, 2], [3, 4, 3]])
    normals = np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 0], [np.nan, 0, 0]], float)
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [1, 1]], float)
    tangents = np.zeros((2, 3, 4))
    tangents[0, :, :] = [1, 0, 0, 1]
    tangents[1, :, :] = [0, 0, 0, 0]
    path = tmp_path / "m.glb"
    write_glb(path, positions, faces, uv, normals, np.full((2, 2, 3), 128, np.uint8), tangents=tangents)
    data = path.read_bytes()
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + json_len])
    binary = data[20 + json_len + 8 :]
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    for name, width in (("NORMAL", 3), ("TANGENT", 4)):
        acc = doc["accessors"][attrs[name]]
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        values = np.frombuffer(binary, np.float32, acc["count"] * width, start).reshape(-1, width)
        np.testing.assert_allclose(np.linalg.norm(values[:, :3], axis=1), 1.0, atol=1e-6)
        if width == 4:
            assert set(np.abs(values[:, 3])) == {1.0}


def test_glb_without_an_albedo_map_has_a_plain_material_and_no_placeholder_image(tmp_path):
    import json
    import struct

    from texbake.io.meshes import write_glb

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    path = tmp_path / "plain.glb"
    write_glb(path, positions, np.array([[0, 1, 2]]), positions[:, :2], np.tile([0.0, 0.0, 1.0], (3, 1)))
    data = path.read_bytes()
    doc = json.loads(data[20 : 20 + struct.unpack_from("<I", data, 12)[0]])
    assert "images" not in doc and "textures" not in doc
    pbr = doc["materials"][0]["pbrMetallicRoughness"]
    assert pbr["baseColorFactor"] == [1.0, 1.0, 1.0, 1.0] and pbr["metallicFactor"] == 0.0
    assert "TEXCOORD_0" in doc["meshes"][0]["primitives"][0]["attributes"]
