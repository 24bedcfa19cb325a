"""`target: vertices`: AO and light maps baked into vertex colors (PLY, GLB COLOR_0), read back."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.cli.main import cli


def _sphere(tmp_path):
    trimesh.creation.icosphere(subdivisions=3, radius=1.0).export(tmp_path / "ball.obj")


@pytest.mark.slow
def test_a_sun_lit_sphere_gets_cosine_vertex_colors(tmp_path, write_config):
    _sphere(tmp_path)
    d = np.array([0.0, -0.6, -0.8])
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: ball.obj}}]
        uv: {{mode: unwrap}}
        lights: [{{type: sun, direction: {d.tolist()}, irradiance: 0.9}}]
        bake:
          resolution: 64
          mesh_output: null
          maps:
            - {{type: lightmap, target: vertices, samples: 4, bounces: 0, output: lit.glb}}
            - {{type: ao, target: vertices, samples: 32, output: ao.ply}}
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    lit = trimesh.load(tmp_path / "lit.glb", force="mesh", process=False)
    colors = lit.visual.vertex_colors[:, :3].astype(float) / 255.0  # glTF COLOR_0 is linear
    n = lit.vertices / np.linalg.norm(lit.vertices, axis=1, keepdims=True)
    expect = 0.9 * np.clip(n @ (-d / np.linalg.norm(d)), 0.0, None)
    # Samples spread over the faces around a vertex: a little smoother than the cosine at the vertex.
    np.testing.assert_allclose(colors[:, 0], expect, atol=0.06)
    assert np.allclose(colors[:, 0], colors[:, 1]) and np.allclose(colors[:, 1], colors[:, 2])
    ao = trimesh.load(tmp_path / "ao.ply", process=False)
    assert len(ao.vertices) == len(lit.vertices)
    assert (ao.visual.vertex_colors[:, :3] >= 250).all()  # a sphere alone is open (but for grazing facet hits)


def test_vertex_targets_refuse_image_options(tmp_path, write_config):
    _sphere(tmp_path)
    for extra, message in (
        ("output: ao.png", "unsupported image format '.png' (valid: .ply, .glb)"),
        ("output: ao.ply, bent_normal: b.exr", "bent_normal is for texture targets"),
    ):
        config = write_config(
            f"version: 1\nmeshes: [{{path: ball.obj}}]\nbake: {{maps: [{{type: ao, target: vertices, {extra}}}]}}\n"
        )
        result = CliRunner().invoke(cli, ["validate", str(config)])
        assert result.exit_code == 2 and message in result.output, result.output


@pytest.mark.slow
@pytest.mark.external
def test_vertex_color_glb_is_valid_gltf(tmp_path, write_config):
    from conftest import validate_gltf

    _sphere(tmp_path)
    config = write_config(
        "version: 1\nmeshes: [{path: ball.obj}]\n"
        "bake: {mesh_output: null, maps: [{type: ao, target: vertices, samples: 4, output: ao.glb}]}\n"
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"]).exit_code == 0
    (report,) = validate_gltf([tmp_path / "ao.glb"])
    assert report["errors"] == 0, report["messages"]


@pytest.mark.slow
@pytest.mark.external
def test_vertex_color_glb_has_unit_normals_at_degenerate_faces(tmp_path, write_config):
    """Vertices only a zero-area face uses get a unit normal (glTF-Validator: NORMAL must be unit length)."""
    from conftest import validate_gltf

    box = trimesh.creation.box()
    sliver = np.array([[2.0, 0, 0], [2.5, 0, 0], [3.0, 0, 0]])  # collinear: zero area, its own vertices
    faces = np.vstack([box.faces, [[8, 9, 10]]])
    trimesh.Trimesh(np.vstack([box.vertices, sliver]), faces, process=False).export(tmp_path / "m.obj")
    config = write_config(
        "version: 1\nmeshes: [{path: m.obj}]\n"
        "bake: {mesh_output: null, maps: [{type: ao, target: vertices, samples: 4, output: ao.glb}]}\n"
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    (report,) = validate_gltf([tmp_path / "ao.glb"])
    assert report["errors"] == 0, report["messages"]
    import pygltflib  # an independent reader of the NORMAL accessor

    gltf = pygltflib.GLTF2().load(str(tmp_path / "ao.glb"))
    accessor = gltf.accessors[gltf.meshes[0].primitives[0].attributes.NORMAL]
    view = gltf.bufferViews[accessor.bufferView]
    blob = gltf.binary_blob()
    start = view.byteOffset + (accessor.byteOffset or 0)
    normals = np.frombuffer(blob[start : start + accessor.count * 12], np.float32).reshape(-1, 3)
    assert len(normals) == 11
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-4)
