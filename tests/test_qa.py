"""The QA report: per map and layout figures, thresholds that make them warnings, --report files."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import shared_mesh

from texbake.cli.main import cli
from texbake.io.images import read_image, write_image


def _bake(config, *args):
    result = CliRunner().invoke(cli, ["bake", str(config), "--json", "--no-cache", *map(str, args)])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_values_that_are_not_numbers_are_replaced_counted_and_warned(tmp_path):
    (tmp_path / "plane.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    image = np.full((8, 8, 3), 0.5, np.float32)
    image[:4] = np.nan  # the top half of the texture is NaN
    from texbake.io.nonfinite import policy

    with policy("keep"):
        write_image(tmp_path / "bad.exr", image, pixel_type="float")
    # Kept as they are (`nonfinite: keep`), the NaNs reach the map: the QA replaces and counts them.
    (tmp_path / "job.yaml").write_text(
        "version: 1\nnonfinite: keep\nmeshes: [{path: plane.obj}]\nuv: {mode: existing}\n"
        "textures: {bad: {type: image, path: bad.exr, colorspace: lin_rec709, filter: nearest}}\n"
        "bake: {resolution: 32, margin: 0, mesh_output: null,"
        " maps: [{type: albedo, texture: bad, output: out.exr}]}\n"
    )
    summary = _bake(tmp_path / "job.yaml")
    (entry,) = summary["qa"]["meshes"][0]["maps"]
    assert entry["nan_texels"] > 0
    assert any("were not finite numbers" in w for w in summary["warnings"])
    values, _ = read_image(tmp_path / "out.exr")
    assert np.isfinite(values).all() and set(np.unique(values)) <= {0.0, 0.5}
    # The threshold is the share of texels: above it, no warning.
    summary = _bake(tmp_path / "job.yaml", "--set", "bake.qa.nan=1")
    assert not any("finite" in w for w in summary["warnings"])


def test_layout_stretch_and_density_spread_are_reported_and_limited(tmp_path):
    # spot's own UVs pack its parts at very different scales: the QA names it.
    shutil.copy(shared_mesh("spot.obj"), tmp_path / "spot.obj")
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: spot.obj}]\nuv: {mode: existing}\n"
        "bake: {resolution: 64, mesh_output: null, maps: [{type: uv_mask, output: m.png}]}\n"
    )
    summary = _bake(tmp_path / "job.yaml")
    mesh = summary["qa"]["meshes"][0]
    assert mesh["stretch_l2"] > 2 and mesh["texel_density_spread"] > 4
    assert any("texel density varies" in w for w in summary["warnings"])
    assert any("L2 stretch" in w for w in summary["warnings"])
    relaxed = _bake(tmp_path / "job.yaml", "--set", "bake.qa.stretch=20", "--set", "bake.qa.density_spread=10")
    assert not any("texel density" in w or "stretch" in w for w in relaxed["warnings"])


@pytest.mark.slow
def test_report_file_for_a_job_and_a_batch(tmp_path):
    trimesh.creation.box().export(tmp_path / "box.obj")
    for name in "ab":
        (tmp_path / f"{name}.yaml").write_text(
            f"version: 1\nmeshes: [{{path: box.obj, name: {name}}}]\nuv: {{mode: unwrap}}\n"
            "bake: {resolution: 32, mesh_output: null, maps: [{type: ao, samples: 4, output: '{mesh}_ao.png'}]}\n"
        )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "a.yaml"), "--report", str(tmp_path / "qa.json"), "-q"])
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "qa.json").read_text())
    assert report["meshes"][0]["name"] == "a" and report["meshes"][0]["maps"][0]["type"] == "ao"
    assert report["meshes"][0]["overlap_share"] == 0.0
    result = CliRunner().invoke(
        cli,
        ["bake", str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml"), "--report", str(tmp_path / "batch.json"), "-q"],
    )
    assert result.exit_code == 0, result.output
    batch = json.loads((tmp_path / "batch.json").read_text())
    assert [j["meshes"][0]["name"] for j in batch["jobs"]] == ["a", "b"]
    # A report file that is a config, or of another format, is refused before work.
    bad = CliRunner().invoke(cli, ["bake", str(tmp_path / "a.yaml"), "--report", str(tmp_path / "qa.txt")])
    assert bad.exit_code == 2 and "--report" in bad.output
