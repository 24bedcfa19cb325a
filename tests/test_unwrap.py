"""UV layouts: existing UVs, xatlas out of process, and the fallback when xatlas crashes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from texbake.bake.rasterize import rasterize
from texbake.errors import InputError
from texbake.io.meshes import load_mesh, primitive_mesh
from texbake.uv import existing_layout, unwrap
from texbake.uv.box import box_charts
from texbake.uv.unwrap import FALLBACK


def uv_areas(layout):
    t = layout.uv[layout.faces]
    return (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])


def check_valid(mesh, layout, resolution=512, front_facing=True):
    """A usable layout: same faces in the same order, inside the unit square, no overlaps.

    xatlas may mirror whole charts (valid for baking: tangent frames carry the sign).
    """
    assert layout.faces.shape == mesh.faces.shape
    assert np.array_equal(layout.vertex_map[layout.faces], mesh.faces)
    assert layout.uv.min() >= 0 and layout.uv.max() <= 1
    areas = uv_areas(layout)
    assert ((areas > 0) if front_facing else (areas != 0)).all()
    _, stats = rasterize(mesh, layout, resolution, resolution)
    assert stats.overlap_texels == 0
    return stats


def test_existing_needs_uvs():
    with pytest.raises(InputError, match="has no UVs"):
        existing_layout(primitive_mesh("box"))


def test_xatlas_unwraps_a_box():
    mesh = primitive_mesh("box")
    layout = unwrap(mesh, 256, 4)
    assert layout.method == "xatlas" and layout.charts == 6
    check_valid(mesh, layout, 256, front_facing=False)


def test_box_charts_are_front_facing_and_apart():
    mesh = primitive_mesh("sphere")
    uv, faces, vertex_map, charts = box_charts(mesh)
    assert charts == 6
    assert np.array_equal(vertex_map[faces], mesh.faces)
    t = uv[faces]
    area = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (area > 0).all()


@pytest.mark.slow
def test_xatlas_crash_falls_back_to_a_valid_layout(tmp_path, monkeypatch):
    # xatlas 0.0.11 segfaults on this mesh in-process; texbake must survive it.
    import importlib

    unwrap_module = importlib.import_module("texbake.uv.unwrap")
    monkeypatch.setattr(unwrap_module, "PARALLEL_MIN_FACES", 10**9)  # the whole mesh in one xatlas run
    path = tmp_path / "ico6.obj"
    trimesh.creation.icosphere(subdivisions=6).export(path)
    mesh = load_mesh(path)
    warnings: list[str] = []
    layout = unwrap(mesh, 512, 4, warn=warnings.append)
    assert layout.method == FALLBACK
    assert len(warnings) == 1 and "SIGSEGV" in warnings[0] and "ico6.obj" in warnings[0]
    stats = check_valid(mesh, layout, front_facing=False)  # xatlas's packer may mirror charts it rotates
    assert stats.covered > 0.4 * 512 * 512


@pytest.mark.slow
def test_large_meshes_unwrap_in_parallel_pieces(tmp_path):
    from texbake.uv.unwrap import PARALLEL

    path = tmp_path / "ico6.obj"
    trimesh.creation.icosphere(subdivisions=6).export(path)
    mesh = load_mesh(path)
    layout = unwrap(mesh, 512, 4)
    assert layout.method == PARALLEL
    check_valid(mesh, layout, front_facing=False)


@pytest.mark.parametrize("subdivisions", [5, 6])  # 10k faces in one piece; 41k in parallel pieces
def test_tiny_triangles_unwrap_as_their_mesh_scaled_up_does(tmp_path, subdivisions):
    # A sphere 2 mm across: its triangles' areas (1e-10 m^2) lie below FLT_EPSILON, which xatlas takes for
    # degenerate (left out of their charts, corners at (0, 0), the charts then overlap). texbake scales the
    # mesh and the UVs xatlas is given by a power of two: the layout is valid and as full as the 2 m one's.
    big = trimesh.creation.icosphere(subdivisions=subdivisions)
    covered = []
    for scale in (1.0, 1e-3):
        path = tmp_path / f"ico_{scale}.obj"
        trimesh.Trimesh(big.vertices * scale, big.faces, process=False).export(path)
        mesh = load_mesh(path)
        layout = unwrap(mesh, 512, 4)
        stats = check_valid(mesh, layout, front_facing=False)
        covered.append(stats.covered)
    assert covered[1] > 0.9 * covered[0], covered


def test_split_faces_into_compact_pieces():
    from texbake.uv.unwrap import split_faces

    centers = np.random.default_rng(0).random((1000, 3)) * [4, 1, 1]
    pieces = split_faces(centers, 300)
    assert sorted(np.concatenate(pieces).tolist()) == list(range(1000))
    assert max(len(p) for p in pieces) <= 300 and len(pieces) == 4
    # Cut along x first (the longest axis): pieces are slabs in x.
    spans = sorted((centers[p, 0].min(), centers[p, 0].max()) for p in pieces)
    assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:]))


def test_a_preset_keeps_its_values_under_explicit_keys():
    from texbake.config.schema import UVSpec
    from texbake.uv import xatlas_options

    options = xatlas_options(UVSpec(mode="unwrap", preset="lightmap", charts={"max_iterations": 2}))
    assert options["charts"] == {"normal_seam_weight": 1.0, "max_cost": 4.0, "max_iterations": 2}
    assert options["pack"] == {"bilinear": True, "block_align": True}


@pytest.mark.slow
def test_unwrap_cli_fits_projections_to_the_mesh(tmp_path):
    import json

    mesh = trimesh.creation.box(extents=(8.0, 3.0, 2.0))
    mesh.apply_translation((10.0, -4.0, 1.0))
    mesh.export(tmp_path / "b.obj")
    for method in ("planar", "cylindrical", "spherical", "projective"):
        proc = subprocess.run(
            [
                sys.executable,
                "-P",
                "-m",
                "texbake",
                "unwrap",
                str(tmp_path / "b.obj"),
                "-o",
                str(tmp_path / f"{method}.obj"),
                "--method",
                method,
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        report = json.loads(proc.stdout)
        uv = load_mesh(tmp_path / f"{method}.obj").uv
        if method in ("planar", "projective"):
            assert report["outside_faces"] == 0 and uv.min() > -1e-9 and uv.max() < 1 + 1e-9, (
                method,
                uv.min(),
                uv.max(),
            )
        else:  # the seam's triangles reach just past u = 1
            assert uv[:, 1].min() > -1e-9 and uv[:, 1].max() < 1 + 1e-9 and uv[:, 0].max() < 2


@pytest.mark.slow
def test_chart_and_pack_options_reach_xatlas():
    """A chart-area limit makes more, smaller charts; a texel density sets the layout's scale."""
    from texbake.config.schema import UVSpec
    from texbake.uv import make_layout
    from texbake.uv.metrics import layout_metrics

    sphere = primitive_mesh("sphere")
    free = make_layout(sphere, UVSpec(mode="unwrap"), 256)
    small = make_layout(sphere, UVSpec(mode="unwrap", charts={"max_chart_area": 0.05}), 256)
    assert layout_metrics(sphere, small, 256).charts > layout_metrics(sphere, free, 256).charts
    dense = make_layout(sphere, UVSpec(mode="unwrap", pack={"texels_per_unit": 40.0}), 256)
    sparse = make_layout(sphere, UVSpec(mode="unwrap", pack={"texels_per_unit": 20.0}), 256)
    ratio = layout_metrics(sphere, dense, 256).utilization / layout_metrics(sphere, sparse, 256).utilization
    assert ratio == pytest.approx(4.0, rel=0.15)  # UV area grows with the density squared
