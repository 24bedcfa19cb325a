"""Projections against hand-computed coordinates; the seam rule; layout metrics on known layouts."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.io.meshes import Mesh, load_mesh, primitive_mesh
from texbake.uv import projections as P
from texbake.uv.metrics import layout_metrics


def points_mesh(points) -> Mesh:
    """A 'mesh' of isolated triangles through the given points (3 per triangle)."""
    p = np.asarray(points, float)
    faces = np.arange(len(p)).reshape(-1, 3)
    return Mesh("pts", p, faces, np.tile([0, 0, 1.0], (len(p), 1)), None)


def corner_uv(layout):
    return layout.uv[layout.faces].reshape(-1, 2)


def test_planar_orthonormal_and_skewed_frames():
    m = points_mesh([[1, 2, 3], [0, 0, 0], [2, -1, 5]])
    # Rotated 90 degrees about z: the frame's x axis is world +y, its y axis world -x.
    uv = corner_uv(P.planar(m, origin=(0, 0, 0), rotate=(0, 0, 90), scale=(2, 1), offset=(0.5, 0)))
    np.testing.assert_allclose(uv, [[2 * 2 + 0.5, -1], [0.5, 0], [-1 * 2 + 0.5, -2]], atol=1e-12)
    # A non-orthogonal frame: coordinates come from its inverse.
    axes = ((1, 0, 0), (1, 1, 0), (0, 0, 1))
    uv = corner_uv(P.planar(m, axes=axes))
    np.testing.assert_allclose(uv, [[-1, 2], [0, 0], [3, -1]], atol=1e-12)


def test_cylindrical_coordinates():
    # Points at radius 1 around z: phi = 0, 90, 180 degrees, heights 0, 1, 2 (height 4).
    m = points_mesh([[1, 0, 0], [0, 1, 1], [-1, 0, 2]])
    uv = corner_uv(P.cylindrical(m, axis=(0, 0, 1), origin=(0, 0, 0), height=4.0, reference=None))
    np.testing.assert_allclose(uv, [[0, 0], [0.25, 0.25], [0.5, 0.5]], atol=1e-12)


def test_spherical_coordinates():
    m = points_mesh([[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    uv = corner_uv(P.spherical(m, center=(0, 0, 0), up=(0, 0, 1)))
    # Equator at v = 0.5 (phi 0 and 90 degrees); the north pole at v = 1 takes its triangle's mean u.
    np.testing.assert_allclose(uv, [[0, 0.5], [0.25, 0.5], [0.125, 1.0]], atol=1e-12)


def test_projective_frustum_and_facing():
    # A camera at z = 2 looking at the origin, 90 degree fov: the square [-2, 2]^2 at z = 0 fills the image.
    quad = Mesh(
        "q",
        np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [5, 5, 0.0]]),
        np.array([[0, 1, 2], [0, 2, 3], [0, 2, 1]]),
        np.tile([0, 0, 1.0], (4, 1)),
        None,
    )
    layout = P.projective(quad, position=(0, 0, 2), target=(0, 0, 0), up=(0, 1, 0), fov=90.0)
    np.testing.assert_allclose(layout.uv[:3], [[0, 0], [1, 0], [1, 1]], atol=1e-12)
    # Face 0 faces the camera and is inside; face 1 reaches outside; face 2 faces away.
    assert layout.face_valid.tolist() == [True, False, False]
    ortho = P.projective(quad, position=(0, 0, 2), target=(0, 0, 0), extent=8.0)
    np.testing.assert_allclose(ortho.uv[:3], [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75]], atol=1e-12)


def test_seam_rule_on_a_uv_sphere():
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[16, 24])
    mesh = Mesh(
        "s",
        np.asarray(sphere.vertices, float),
        np.asarray(sphere.faces, np.int64),
        np.asarray(sphere.vertex_normals, float),
        None,
    )
    layout = P.spherical(mesh, up=(0, 0, 1))
    span = np.ptp(layout.uv[layout.faces][:, :, 0], axis=1)
    assert span.max() <= 0.5  # no triangle straddles the wrap-around
    assert np.array_equal(layout.vertex_map[layout.faces], mesh.faces)  # faces keep their order
    assert len(layout.uv) > len(np.unique(mesh.faces))  # vertices were duplicated along the seam
    m = layout_metrics(mesh, layout, 256)
    assert m.overlapping_faces == 0 and m.flipped_faces == 0


def test_metrics_of_known_layouts():
    plane = primitive_mesh("plane")
    m = layout_metrics(plane, P.planar(plane, origin=(-0.5, -0.5, 0)), 64)
    assert (m.charts, m.utilization, m.overlapping_faces, m.flipped_faces) == (1, 1.0, 0, 0)
    assert m.stretch_l2 == pytest.approx(1.0) and m.angle_distortion == pytest.approx(1.0)
    assert m.area_distortion == pytest.approx(1.0) and m.texel_density_spread == pytest.approx(1.0)
    # Squashing v by 2: L2 stretch sqrt((1/2 + 2) / 2) * sqrt(1/2) normalized... angle distortion 2.
    squashed = layout_metrics(plane, P.planar(plane, origin=(-0.5, -0.5, 0), scale=(1, 0.5)), 64)
    assert squashed.angle_distortion == pytest.approx(2.0)
    assert squashed.stretch_l2 == pytest.approx(np.sqrt((1 + 4) / 2) * np.sqrt(0.5))
    # The unit cube's six faces in a box layout: isometric charts, one density.
    cube = primitive_mesh("box")
    b = layout_metrics(cube, P.box(cube, 256, 4), 256)
    assert b.charts == 6 and b.overlapping_faces == 0 and b.flipped_faces == 0
    assert b.stretch_l2 == pytest.approx(1.0, abs=1e-4) and b.texel_density_spread == pytest.approx(1.0, abs=0.01)


def test_folds_are_flipped_faces():
    plane = primitive_mesh("plane")
    layout = P.planar(plane, origin=(-0.5, -0.5, 0))
    uv = layout.uv.copy()
    uv[1] = [0.0, 0.9]  # vertex 1 dragged across: face 0 folds over
    from texbake.uv.layout import UVLayout

    folded = layout_metrics(plane, UVLayout(uv, layout.faces, layout.vertex_map, "test"), 64)
    assert folded.flipped_faces == 1 and folded.overlapping_faces == 2


@pytest.mark.slow
@pytest.mark.parametrize("method, ext", [("xatlas", "obj"), ("box", "glb"), ("spherical", "ply")])
def test_unwrap_cli(tmp_path, method, ext):
    src = tmp_path / "torus.obj"
    trimesh.creation.torus(major_radius=1, minor_radius=0.4).export(src)
    out, preview = tmp_path / f"t.{ext}", tmp_path / "layout.png"
    result = CliRunner().invoke(
        cli,
        [
            "unwrap",
            str(src),
            "-o",
            str(out),
            "--method",
            method,
            "--resolution",
            "256",
            "--preview",
            str(preview),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["charts"] >= 1 and 0 < report["utilization"] <= 1 and report["stretch_l2"] >= 1 - 1e-9
    back = load_mesh(out)
    assert back.uv is not None and len(back.faces) == len(load_mesh(src).faces)
    from texbake.io.images import read_image

    img, _ = read_image(preview)
    assert img.shape == (256, 256, 3) and img.max() > 0.3


def test_unwrap_cli_bad_output(tmp_path):
    src = tmp_path / "b.obj"
    trimesh.creation.box().export(src)
    result = CliRunner().invoke(cli, ["unwrap", str(src), "-o", str(tmp_path / "x.fbx")])
    assert result.exit_code == 2 and "x.fbx" in result.output


def test_projection_modes_bake_through_the_config(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: cylinder}]
        uv: {mode: cylindrical, cylindrical: {axis: [0, 0, 1], origin: [0, 0, -0.5], height: 1}}
        bake:
          resolution: 64
          maps: [{type: normal, output: n.png}]
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)["meshes"][0]
    assert summary["uv_method"] == "cylindrical" and summary["layout"]["charts"] >= 1


def test_projector_lights_the_nearest_face_and_masks_the_rest(tmp_path, write_config):
    # Two parallel squares facing a projector on +z; the nearer one owns the texels, the mask says
    # which texels the projector reaches.
    near = trimesh.creation.box(extents=(1, 1, 0.01))
    near.apply_translation([0, 0, 0.5])
    far = trimesh.creation.box(extents=(2, 2, 0.01))
    trimesh.util.concatenate([far, near]).export(tmp_path / "pair.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: pair.obj}]
        uv: {mode: projective, projective: {position: [0, 0, 3], target: [0, 0, 0], extent: 2.2}}
        bake:
          resolution: 64
          margin: 0
          maps:
            - {type: position, output: p.exr, pixel_type: float}
            - {type: uv_mask, output: m.png}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    from texbake.io.images import read_image

    pos, _ = read_image(tmp_path / "p.exr")
    mask, _ = read_image(tmp_path / "m.png")
    center = pos[28:36, 28:36, 2]
    assert np.allclose(center, 0.505, atol=1e-3)  # the near square's front face, not the far one
    assert mask[32, 32, 0] == 1.0 and mask[0, 0, 0] == 0.0  # the corner lies outside both squares
