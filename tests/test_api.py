"""texbake as a library: a baker called on a Surface and a context built in the test, and the one-off
commands' functions (texbake.pipeline.tools) called without the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import texbake
from texbake.errors import ConfigError
from texbake.io.images import read_image, write_image


def _plane_context(resolution: int = 8):
    """A plane (its own [0, 1]^2 UVs: u along x, v along y, the plane at z = 0) rasterized at resolution^2,
    and its BakeContext."""
    from texbake.bake.maps import BakeContext
    from texbake.bake.rasterize import rasterize
    from texbake.config.schema import UVSpec, job_model
    from texbake.io.meshes import Mesh
    from texbake.uv import make_layout

    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float64)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    mesh = Mesh(name="plane", positions=positions, faces=faces, normals=normals, uv=positions[:, :2].copy())
    layout = make_layout(mesh, UVSpec(mode="existing"), resolution)
    surface, _ = rasterize(mesh, layout, resolution, resolution)
    job = job_model().model_validate(
        {"version": 1, "meshes": [{"primitive": "plane"}], "bake": {"maps": [{"type": "position", "output": "p.exr"}]}}
    )
    return surface, BakeContext(mesh=mesh, job=job, base_dir=Path("."), layout=layout)


def test_a_baker_is_a_function_of_a_surface_and_a_context():
    """The position baker on a plane whose UVs are its x, y: every texel center holds (u, v, 0) exactly."""
    from texbake.bake.kinds.position import PositionMap
    from texbake.bake.maps import MAP_KINDS

    surface, ctx = _plane_context()
    out = MAP_KINDS["position"].bake(surface, ctx, PositionMap(type="position", output="p.exr"))["output"]
    assert len(surface) == 64
    np.testing.assert_allclose(out[:, 0], surface.uv[:, 0], atol=1e-6)
    np.testing.assert_allclose(out[:, 1], surface.uv[:, 1], atol=1e-6)
    assert np.abs(out[:, 2]).max() < 1e-7
    # Texel centers: ((i + 0.5) / 8, ...).
    assert set(np.round(surface.uv[:, 0] * 16).astype(int)) == set(range(1, 16, 2))


def test_unwrap_mesh_writes_the_mesh_and_reports_its_layout(tmp_path, box_obj):
    report = texbake.unwrap_mesh(
        box_obj, tmp_path / "box_uv.obj", {"mode": "unwrap", "padding": 2}, 256, preview=tmp_path / "layout.png"
    )
    assert report["method"] == "xatlas" and report["charts"] >= 1 and report["outside_faces"] == 0
    assert (tmp_path / "box_uv.obj").is_file() and read_image(tmp_path / "layout.png")[0].shape[:2] == (256, 256)
    # A planar projection with no keys is fitted to the mesh's bounds: every face inside the square.
    planar = texbake.unwrap_mesh(box_obj, tmp_path / "planar.obj", {"mode": "planar"}, 64)
    assert planar["method"] == "planar" and planar["outside_faces"] == 0
    with pytest.raises(ConfigError, match="output"):
        texbake.unwrap_mesh(box_obj, box_obj, {"mode": "unwrap"})  # never over its input


def test_envmap_functions_convert_and_prefilter_a_map(tmp_path):
    from texbake.envmap.image import constant

    env = constant("latlong", 16, [0.5, 0.25, 1.0])
    report = texbake.convert_envmap(env, str(tmp_path / "c.exr"), "cube", 8, layout="hcross", filters=["sh9"])
    assert sorted(report["files"]) == sorted([str(tmp_path / "c.exr"), str(tmp_path / "c_sh9.json")])
    cube, _ = read_image(tmp_path / "c.exr")
    face = cube[8:16, 8:16]  # +Z of the cross
    np.testing.assert_allclose(face, np.broadcast_to([0.5, 0.25, 1.0], face.shape), rtol=2e-3)
    chain = texbake.prefilter_envmap(env, str(tmp_path / "g.exr"), 8, 16)
    assert chain["levels"] == 4 and chain["roughness"] == [0.0, 1 / 3, 2 / 3, 1.0]
    write_image(tmp_path / "sky.exr", env.faces[0], pixel_type="float")
    loaded = texbake.load_envmap(str(tmp_path / "sky.exr"))
    assert np.allclose(loaded.faces, env.faces)
