"""Texture coordinates projected from positions (`coords: planar | cylindrical | spherical | projective |
box`): the same UVs as the layout projections, footprints taken the short way across seams, and a decal
projected onto a mesh baked into another layout."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.io.images import read_image, write_image
from texbake.textures import evaluate_texture
from texbake.uv import projections as proj

RNG = np.random.default_rng(5)
POINTS = RNG.uniform(-1, 1, (400, 3))


def _checker(coords: str, **params) -> dict:
    return {"type": "checker", "scale": [7, 5], "colors": [[0, 0, 0], [1, 1, 1]], "coords": coords, **params}


@pytest.mark.parametrize(
    ("coords", "params", "uv"),
    [
        (
            "planar",
            {"planar": {"rotate": [0, 0, 30], "scale": [2, 3], "offset": [0.1, 0.2]}},
            proj.planar_uv(POINTS, rotate=(0, 0, 30), scale=(2, 3), offset=(0.1, 0.2)),
        ),
        (
            "cylindrical",
            {"cylindrical": {"axis": [0, 1, 0], "height": 2, "alpha": 2}},
            proj.cylindrical_uv(POINTS, axis=(0, 1, 0), height=2, alpha=2),
        ),
        ("spherical", {"spherical": {"up": [1, 0, 0]}}, proj.spherical_uv(POINTS, up=(1, 0, 0))),
        (
            "projective",
            {"projective": {"position": [0, 0, 4], "fov": 40}},
            proj.projective_uv(POINTS, (0, 0, 4), (0, 0, 0), fov=40)[0],
        ),
    ],
)
def test_projected_coords_are_the_layout_projections(coords, params, uv):
    got = evaluate_texture(_checker(coords, **params), position=POINTS)
    expect = evaluate_texture(_checker("uv"), uv=uv)
    np.testing.assert_array_equal(got, expect)


def test_box_coords_take_the_plane_the_normal_faces():
    normals = np.array([[0.9, 0.1, 0.1], [0.1, -0.8, 0.2], [0.0, 0.3, 1.0]])
    points = RNG.uniform(-1, 1, (3, 3))
    got = evaluate_texture(_checker("box"), position=points, normal=normals)
    uv = np.array([points[0, [1, 2]], points[1, [2, 0]], points[2, [0, 1]]])
    np.testing.assert_array_equal(got, evaluate_texture(_checker("uv"), uv=uv))


def test_a_footprint_across_the_cylinder_seam_is_short():
    # Points just either side of phi = 0 (u = 0 and u = 1): a texel step there is small, not a whole turn.
    from texbake.textures import parse_node
    from texbake.textures.graph import Samples, coordinates
    from texbake.textures.nodes import record

    points = np.array([[1.0, -1e-4, 0.0]])
    node = record(parse_node({"type": "checker", "coords": "cylindrical"}))
    samples = Samples(position=points, dposition=np.array([[0.0, 2e-4, 0.0, 0.0, 0.0, 0.01]]))
    uv, deriv = coordinates(node, samples)
    assert uv[0, 0] > 0.99  # just below the seam
    assert abs(deriv[0, 0, 0]) < 1e-3 and deriv[0, 1, 1] == pytest.approx(0.01)


@pytest.mark.slow
def test_a_decal_is_projected_onto_a_mesh_in_its_own_layout(tmp_path):
    # A box unwrapped with xatlas; a red-left / blue-right decal projected from +z onto its front.
    trimesh.creation.box().export(tmp_path / "box.obj")
    decal = np.zeros((8, 8, 3), np.float32)
    decal[:, :4] = (1, 0, 0)
    decal[:, 4:] = (0, 0, 1)
    write_image(tmp_path / "decal.png", decal, pixel_type="uint8", colorspace="srgb_texture")
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: box.obj}]\nuv: {mode: unwrap}\n"
        "textures:\n  decal: {type: image, path: decal.png, filter: nearest, wrap: clamp, coords: projective,\n"
        "          projective: {position: [0, 0, 3], target: [0, 0, 0], extent: 1.0}}\n"
        "bake: {resolution: 64, margin: 0, mesh_output: null, maps: [{type: albedo, texture: decal, output: a.exr},\n"
        "       {type: position, output: p.exr}]}\n"
    )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    albedo, _ = read_image(tmp_path / "a.exr")
    position, _ = read_image(tmp_path / "p.exr")
    front = np.isclose(position[..., 2], 0.5, atol=1e-4) & (np.abs(position[..., :2]) < 0.45).all(axis=-1)
    left, right = front & (position[..., 0] < -0.05), front & (position[..., 0] > 0.05)
    assert left.sum() > 20 and right.sum() > 20
    assert (albedo[left, 0] > 0.9).all() and (albedo[left, 2] < 0.1).all()
    assert (albedo[right, 2] > 0.9).all() and (albedo[right, 0] < 0.1).all()
