"""MikkTSpace tangents: hand-computed values, the reference implementation, the tangent-space encoding."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import blender_command, shared_mesh

from texbake.bake.tangents import (
    corner_tangents,
    from_tangent_space,
    layout_corners,
    object_tangents,
    tangent_basis,
    to_tangent_space,
)
from texbake.io.meshes import Mesh, load_mesh, primitive_mesh
from texbake.uv import projections as P
from texbake.uv.layout import UVLayout, existing_layout

REFERENCE = Path(__file__).parent / "reference" / "mikktspace"


@pytest.fixture(scope="session")
def mikktspace(tmp_path_factory):
    """The reference: the mikktspace crate (Mikkelsen's C code ported to Rust) in WebAssembly, run by Node.js."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("Node.js and npm are needed to run the MikkTSpace reference")
    # Installed into a copy of the reference's folder: the tests never write into the checkout.
    reference = REFERENCE
    if not (REFERENCE / "node_modules" / "mikktspace").is_dir():
        reference = tmp_path_factory.mktemp("mikktspace-reference")
        for name in ("package.json", "package-lock.json", "tangents.js"):
            shutil.copy(REFERENCE / name, reference / name)
        done = subprocess.run(
            ["npm", "ci", "--silent", "--no-audit", "--no-fund"],
            cwd=reference,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if done.returncode != 0:
            pytest.skip(f"npm could not install the MikkTSpace reference: {done.stderr.strip()[-300:]}")
    work = tmp_path_factory.mktemp("mikktspace")

    def run(p: np.ndarray, n: np.ndarray, t: np.ndarray) -> np.ndarray:
        names = []
        for key, a in zip("pnt", (p, n, t)):
            a.astype("<f4").tofile(work / key)
            names.append(str(work / key))
        subprocess.run(["node", str(reference / "tangents.js"), *names, str(work / "out")], check=True, timeout=300)
        return np.fromfile(work / "out", "<f4").reshape(-1, 3, 4).astype(np.float64)

    return run


def assert_matches_reference(mikktspace, p, n, t):
    # The reference works in float32: give both the same float32 values.
    p, n, t = (np.asarray(a, np.float32).astype(np.float64) for a in (p, n, t))
    ours, ref = corner_tangents(p, n, t), mikktspace(p, n, t)
    assert np.array_equal(ours[..., 3], ref[..., 3]), f"{(ours[..., 3] != ref[..., 3]).sum()} bitangent signs differ"
    np.testing.assert_allclose(ours[..., :3], ref[..., :3], atol=2e-6)


def plane_with(uv) -> tuple[Mesh, UVLayout]:
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    mesh = Mesh("p", p, faces, np.tile([0, 0, 1.0], (4, 1)), np.asarray(uv, float))
    return mesh, UVLayout(mesh.uv, faces, np.arange(4), "existing")


def test_hand_computed_frames():
    # uv = (2x, y): the tangent is +x and the winding agrees: sign +1.
    mesh, layout = plane_with([[0, 0], [2, 0], [2, 1], [0, 1]])
    np.testing.assert_allclose(object_tangents(mesh, layout)[0], np.tile([1.0, 0, 0, 1], (2, 3, 1)))
    # Mirrored in u: the tangent points along -x and the bitangent sign flips.
    mesh, layout = plane_with([[0, 0], [-1, 0], [-1, 1], [0, 1]])
    np.testing.assert_allclose(object_tangents(mesh, layout)[0], np.tile([-1.0, 0, 0, -1], (2, 3, 1)))
    # u along the diagonal of a face: tangent (1, 1, 0)/sqrt(2) at every corner.
    mesh, layout = plane_with([[0, 0], [1, 1], [2, 0], [1, -1]])
    t = object_tangents(mesh, layout)[0]
    np.testing.assert_allclose(t[..., :3], np.tile([2**-0.5, 2**-0.5, 0], (2, 3, 1)), atol=1e-12)


def test_corner_angles_in_the_normal_plane_weight_the_average():
    # Two faces share the edge (0,0,0)-(0,1,0). At (0,0,0) face 0 has a 90-degree corner and tangent +x,
    # face 1 a 45-degree corner and tangent (1, 1, 0)/sqrt(2): the frame there is their angle-weighted mean.
    p = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [-1, 1, 0]]], float)
    n = np.tile([0, 0, 1.0], (2, 3, 1))
    uv = np.array([[[0, 0], [1, 0], [0, 1]], [[0, 0], [0, 1], [-1, 2]]], float)
    t = corner_tangents(p, n, uv)
    expected = np.pi / 2 * np.array([1.0, 0, 0]) + np.pi / 4 * np.array([1.0, 1, 0]) / np.sqrt(2)
    np.testing.assert_allclose(t[0, 0, :3], expected / np.linalg.norm(expected), atol=1e-12)
    np.testing.assert_allclose(t[1, 0, :3], t[0, 0, :3], atol=1e-12)
    # Not welded (the second face's UVs elsewhere): each corner keeps its own face's tangent.
    uv[1] += 5
    t = corner_tangents(p, n, uv)
    np.testing.assert_allclose(t[0, 0, :3], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(t[1, 0, :3], [2**-0.5, 2**-0.5, 0], atol=1e-12)


def test_frames_are_orthonormal_to_the_normals():
    mesh = primitive_mesh("torus")
    layout = P.cylindrical(mesh, axis=(0, 0, 1), height=0.3)
    t = object_tangents(mesh, layout)[0]
    n = layout_corners(mesh, layout)[1]
    np.testing.assert_allclose(np.linalg.norm(t[..., :3], axis=2), 1, atol=1e-9)
    assert np.abs((t[..., :3] * n).sum(axis=2)).max() < 1e-9
    assert set(np.unique(t[..., 3])) <= {-1.0, 1.0}


def test_consistent_across_split_vertices():
    # A cylinder mapped cylindrically: vertices on the seam (u = 0 and u = 1) are split, and
    # the UV gradient is continuous across it, so both copies get the same frame.
    tm = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=32)
    side = np.abs(tm.face_normals[:, 2]) < 0.5
    positions = np.asarray(tm.vertices, float)
    normals = positions * [1, 1, 0]
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    mesh = Mesh("c", positions, np.asarray(tm.faces[side], np.int64), normals)
    layout = P.cylindrical(mesh, axis=(0, 0, 1), origin=(0, 0, -1), height=2.0)
    t = object_tangents(mesh, layout)[0].reshape(-1, 4)
    vertex = layout.vertex_map[layout.faces].reshape(-1)
    u = layout.uv[layout.faces].reshape(-1, 2)[:, 0]
    seam = (u < 1e-9) | (u > 1 - 1e-9)
    both = [v for v in np.unique(vertex[seam]) if {0, 1} <= set(np.round(u[vertex == v]).astype(int))]
    assert len(both) == 2  # the seam's bottom and top vertices, each seen from u = 0 and u = 1
    for v in both:
        np.testing.assert_allclose(t[vertex == v], np.tile(t[vertex == v][0], ((vertex == v).sum(), 1)), atol=1e-9)


def test_matches_the_reference_on_spot(mikktspace):
    mesh = load_mesh(shared_mesh("spot.obj"))
    assert_matches_reference(mikktspace, *layout_corners(mesh, existing_layout(mesh)))


@pytest.mark.slow
def test_matches_the_reference_on_the_uv_bunny(mikktspace):
    mesh = load_mesh(shared_mesh("stanford-bunny-uv.obj"))
    assert_matches_reference(mikktspace, *layout_corners(mesh, existing_layout(mesh)))


def test_matches_the_reference_with_mirrored_degenerate_and_zero_area_triangles(mikktspace):
    mesh = primitive_mesh("sphere")
    layout = P.spherical(mesh)
    p, n, t = layout_corners(mesh, layout)
    rng = np.random.default_rng(7)
    pick = rng.permutation(len(p))
    p, t = p.copy(), t.copy()
    p[pick[:40], 1] = p[pick[:40], 0]  # degenerate triangles
    t[pick[40:80], 2] = t[pick[40:80], 0]  # zero UV area: group with anything
    t[pick[80:200]] *= [-1, 1]  # mirrored islands
    assert_matches_reference(mikktspace, p, n, t)
    # Random UVs: orientation flips everywhere, fans split at every vertex.
    assert_matches_reference(mikktspace, p, n, rng.random(t.shape))


def test_tangent_space_round_trip():
    rng = np.random.default_rng(3)
    tangent, normal = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    tangent = 1.3 * (tangent - (tangent * normal).sum(1, keepdims=True) * normal)  # unnormalized, as interpolated
    bitangent = np.where(rng.random((100, 1)) < 0.5, -1.0, 1.0) * np.cross(normal, tangent)
    n = rng.normal(size=(100, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = to_tangent_space(n, tangent, bitangent, normal)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(from_tangent_space(v, tangent, bitangent, normal), n, atol=1e-12)
    # The normal itself encodes as (0, 0, 1).
    np.testing.assert_allclose(
        to_tangent_space(normal, tangent, bitangent, normal), np.tile([0, 0, 1.0], (100, 1)), atol=1e-12
    )


def test_basis_interpolates_corner_values():
    frames = np.array([[[1.0, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, -1]]])
    normals = np.array([[[0, 0, 1.0], [0, 0, 2.0], [1, 0, 0]]])
    t, b, n = tangent_basis(frames, normals, np.array([0, 0]), np.array([[1, 0, 0], [0.25, 0.25, 0.5]], np.float32))
    np.testing.assert_allclose(t, [[1, 0, 0], [0.25, 0.25, 0.5]])
    np.testing.assert_allclose(n, [[0, 0, 1], [0.5, 0, 0.75]])
    # w interpolates to 0 in the second texel: the sign stays +1 (>= 0).
    np.testing.assert_allclose(b, np.cross(n, t))


@pytest.mark.external
@pytest.mark.skipif(
    blender_command() is None,
    reason="Blender is not installed (apt install blender, or pip install bpy "
    "into a Python 3.11 named by TEXBAKE_BLENDER_PYTHON)",
)
def test_blender_decodes_with_the_same_tangents(tmp_path, write_config):
    # A texbake bake of spot with its own UVs; Blender imports the output OBJ and computes its tangents.
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: {shared_mesh("spot.obj")}}}]
        uv: {{mode: existing}}
        bake: {{resolution: 64, maps: [{{type: position, output: p.exr}}], mesh_formats: [obj]}}
        """
    )
    from click.testing import CliRunner

    from texbake.cli.main import cli

    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    baked = tmp_path / "spot_baked.obj"
    script = Path(__file__).parent / "reference" / "blender_tangents.py"
    subprocess.run(
        [*(blender_command() or []), str(script), "--", str(baked), str(tmp_path / "b.bin")],
        check=True,
        capture_output=True,
        timeout=300,
    )
    mesh = load_mesh(baked)
    loops = 3 * len(mesh.faces)
    raw = np.fromfile(tmp_path / "b.bin", np.uint8)
    tangent = raw[: 12 * loops].view(np.float32).reshape(-1, 3)
    sign = raw[12 * loops : 16 * loops].view(np.float32)
    ours = object_tangents(mesh, existing_layout(mesh))[0].reshape(-1, 4)
    assert np.array_equal(np.sign(sign), ours[:, 3])
    # Blender stores imported normals as 16-bit custom normals (errors ~1e-3): tangents follow them.
    d = np.abs(ours[:, :3] - tangent).max(axis=1)
    assert d.max() < 5e-3 and np.quantile(d, 0.999) < 1e-4


def glb_attribute(path: Path, name: str) -> np.ndarray:
    """A float vertex attribute of the first primitive of a GLB, read from its JSON and BIN chunks."""
    import json
    import struct

    data = path.read_bytes()
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + json_len])
    binary = data[20 + json_len + 8 :]
    accessor = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"][name]]
    view = doc["bufferViews"][accessor["bufferView"]]
    width = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    return np.frombuffer(binary, np.float32, accessor["count"] * width, start).reshape(-1, width)


@pytest.mark.slow
def test_glb_carries_the_normal_map_and_its_tangents(tmp_path, write_config, mikktspace):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: torus}]
        uv: {mode: unwrap}
        bake:
          resolution: 64
          maps:
            - {type: normal, space: tangent, bump: {type: perlin, coords: position, transform: {scale: 9}}, strength: 0.02,
               output: n.png}
          mesh_formats: [glb]
        """
    )
    from click.testing import CliRunner

    from texbake.cli.main import cli

    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    glb = tmp_path / "torus_baked.glb"
    scene = trimesh.load(glb, process=False)
    mesh = next(iter(scene.geometry.values()))
    assert mesh.visual.material.normalTexture is not None
    tangent = glb_attribute(glb, "TANGENT")
    assert tangent.shape == (len(mesh.vertices), 4)
    # The file's TANGENT is what the reference MikkTSpace computes from the file's own positions, normals
    # and UVs (v up, as loaded): what a viewer that generates tangents would get.
    corners = mesh.faces
    p, n = np.asarray(mesh.vertices)[corners], glb_attribute(glb, "NORMAL")[corners]
    uv = np.asarray(mesh.visual.uv)[corners]
    reference = mikktspace(p.astype(np.float64), n.astype(np.float64), uv.astype(np.float64))
    assert np.array_equal(tangent[corners][..., 3], reference[..., 3])
    np.testing.assert_allclose(tangent[corners][..., :3], reference[..., :3], atol=1e-5)
