"""Incremental re-bakes: unchanged outputs are not written, a changed input re-bakes only what reads it,
cached files are byte-identical to fresh bakes, damaged entries are rebuilt, processes share one cache."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.io.images import read_image, write_image

CONFIG = """
version: 1
meshes: [{name: crate, path: crate.obj}]
uv: {mode: unwrap, padding: 2}
textures:
  grid: {type: checker, scale: [4, 4], colors: [[0.1, 0.1, 0.1], [0.9, 0.9, 0.9]]}
  photo: {type: image, path: wood.png}
bake:
  resolution: 64
  margin: 2
  mesh_output: null
  maps:
    - {type: albedo, texture: grid, output: "out/{mesh}_grid.png"}
    - {type: albedo, texture: photo, output: "out/{mesh}_wood.png"}
    - {type: ao, samples: 8, output: "out/{mesh}_ao.png"}
"""

FILES = ("crate_grid.png", "crate_wood.png", "crate_ao.png")


def _wood(path: Path, shade: float) -> None:
    ramp = np.linspace(0.0, 1.0, 16 * 16 * 3, dtype=np.float32).reshape(16, 16, 3) * shade
    write_image(path, ramp, pixel_type="uint8", colorspace="srgb_texture")


@pytest.fixture
def project(tmp_path, box_obj):
    """A folder with the config, a box as crate.obj and wood.png."""
    folder = tmp_path / "project"
    folder.mkdir()
    shutil.copy(box_obj, folder / "crate.obj")
    _wood(folder / "wood.png", 1.0)
    (folder / "job.yaml").write_text(CONFIG)
    return folder


def bake(config: Path, *args: str) -> dict:
    result = CliRunner().invoke(cli, ["bake", str(config), "--json", *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def stamps(folder: Path) -> dict[str, tuple[int, int]]:
    """(inode, mtime) of each output: what changes when a file is written."""
    return {n: (os.stat(folder / n).st_ino, os.stat(folder / n).st_mtime_ns) for n in FILES}


def test_a_rerun_with_nothing_changed_writes_nothing(project):
    first = bake(project / "job.yaml")
    assert first["cache"]["baked"] == 3 and first["cache"]["current"] == 0
    before = stamps(project / "out")
    second = bake(project / "job.yaml")
    assert second["cache"] == {**first["cache"], "baked": 0, "current": 3}
    assert stamps(project / "out") == before
    # The cached summary is the baked one, file for file.
    assert second["meshes"][0]["outputs"] == first["meshes"][0]["outputs"]
    assert second["meshes"][0]["coverage"] == first["meshes"][0]["coverage"]


@pytest.mark.slow
def test_a_changed_texture_rebakes_only_the_map_that_reads_it(project, tmp_path):
    bake(project / "job.yaml")
    before = stamps(project / "out")
    _wood(project / "wood.png", 0.5)
    summary = bake(project / "job.yaml")
    assert summary["cache"]["baked"] == 1 and summary["cache"]["current"] == 2
    after = stamps(project / "out")
    assert after["crate_grid.png"] == before["crate_grid.png"] and after["crate_ao.png"] == before["crate_ao.png"]
    assert after["crate_wood.png"] != before["crate_wood.png"]
    # What it wrote is what a bake without the cache writes.
    fresh = tmp_path / "fresh"
    shutil.copytree(project, fresh, ignore=shutil.ignore_patterns("out"))
    bake(fresh / "job.yaml", "--no-cache")
    for name in FILES:
        assert (fresh / "out" / name).read_bytes() == (project / "out" / name).read_bytes(), name


def test_a_changed_map_setting_neither_unwraps_nor_parses_again(project, monkeypatch):
    from texbake.pipeline.api import bake_job

    cache = project.parent / "api-cache"
    bake_job(project / "job.yaml", cache=cache)

    def refuse(*args, **kwargs):
        raise AssertionError("called again")

    import texbake.io.meshes
    import texbake.uv

    monkeypatch.setitem(texbake.uv.UV_METHODS, "unwrap", refuse)
    monkeypatch.setattr(texbake.io.meshes, "load_mesh", refuse)
    summary = bake_job(project / "job.yaml", cache=cache, overrides={"bake.maps[2].samples": 16})
    assert summary.cache["baked"] == 1 and summary.cache["current"] == 2


def test_missing_or_edited_outputs_are_put_back_byte_for_byte(project):
    bake(project / "job.yaml")
    original = {n: (project / "out" / n).read_bytes() for n in FILES}
    (project / "out" / "crate_ao.png").unlink()
    (project / "out" / "crate_grid.png").write_bytes(b"edited")
    summary = bake(project / "job.yaml")
    assert summary["cache"] == {**summary["cache"], "baked": 0, "restored": 2, "current": 1}
    assert {n: (project / "out" / n).read_bytes() for n in FILES} == original


@pytest.mark.slow
def test_a_damaged_cache_is_never_used(project):
    root = Path(os.environ["TEXBAKE_CACHE"]) / "v1"
    bake(project / "job.yaml")
    original = {n: (project / "out" / n).read_bytes() for n in FILES}
    # Truncate every stored file and garble every entry: each is then absent, and rebuilt.
    for blob in (root / "blobs").rglob("*"):
        if blob.is_file():
            blob.write_bytes(blob.read_bytes()[:10])
    for entry in (root / "entries" / "map").rglob("*.json"):
        entry.write_text(entry.read_text().replace('"uint8"', '"float"'))
    shutil.rmtree(project / "out")
    summary = bake(project / "job.yaml")
    assert summary["cache"]["baked"] == 3
    assert {n: (project / "out" / n).read_bytes() for n in FILES} == original
    # Rebuilt: the next run finds them whole.
    again = bake(project / "job.yaml")
    assert again["cache"]["current"] == 3, (again["cache"], again["warnings"])


def test_a_copy_of_the_project_elsewhere_hits_the_cache(project, tmp_path):
    bake(project / "job.yaml")
    copy = tmp_path / "checkout"
    shutil.copytree(project, copy, ignore=shutil.ignore_patterns("out"))
    summary = bake(copy / "job.yaml")
    assert summary["cache"]["restored"] == 3 and summary["cache"]["baked"] == 0
    for name in FILES:
        assert (copy / "out" / name).read_bytes() == (project / "out" / name).read_bytes()
    assert all(o["path"].startswith(str(copy)) for o in summary["meshes"][0]["outputs"])


@pytest.mark.slow
def test_a_file_names_the_settings_it_was_made_with(project):
    # Another map's settings change neither the grid map's settings hash nor its bytes.
    bake(project / "job.yaml", "--no-cache")
    grid = (project / "out" / "crate_grid.png").read_bytes()
    _, info = read_image(project / "out" / "crate_grid.png")
    bake(project / "job.yaml", "--no-cache", "--set", "bake.maps[2].samples=16")
    assert (project / "out" / "crate_grid.png").read_bytes() == grid
    bake(project / "job.yaml", "--no-cache", "--set", "bake.maps[0].texture=photo")
    _, changed = read_image(project / "out" / "crate_grid.png")
    assert changed.metadata["texbake:settings_hash"] != info.metadata["texbake:settings_hash"]


@pytest.mark.slow
def test_two_processes_share_one_cache(project, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(project, other)
    env = {**os.environ, "TEXBAKE_CACHE": str(tmp_path / "shared-cache")}
    runs = [
        subprocess.Popen([sys.executable, "-P", "-m", "texbake", "bake", str(folder / "job.yaml"), "-q"], env=env)
        for folder in (project, other)
    ]
    assert [p.wait(timeout=300) for p in runs] == [0, 0]
    for name in FILES:
        assert (project / "out" / name).read_bytes() == (other / "out" / name).read_bytes()
    result = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "bake", str(project / "job.yaml"), "--json"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(result.stdout)["cache"]["current"] == 3


def test_plan_says_what_changed_and_writes_nothing(project):
    bake(project / "job.yaml")
    _wood(project / "wood.png", 0.25)
    before = stamps(project / "out")
    result = CliRunner().invoke(cli, ["plan", str(project / "job.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    units = {u["unit"]: u for u in json.loads(result.stdout)["jobs"][0]["units"]}
    assert units["crate: bake.maps[1] (albedo)"]["action"] == "bake"
    assert units["crate: bake.maps[1] (albedo)"]["why"] == [f"{(project / 'wood.png').resolve()} changed"]
    assert units["crate: bake.maps[0] (albedo)"]["action"] == "current"
    assert units["crate: bake.maps[2] (ao)"]["action"] == "current"
    text = CliRunner().invoke(cli, ["bake", str(project / "job.yaml"), "--dry-run", "--set", "bake.margin=3"])
    assert text.exit_code == 0 and "setting settings.bake.margin changed" in text.output
    assert stamps(project / "out") == before


@pytest.mark.slow
def test_no_cache_bakes_everything(project):
    bake(project / "job.yaml")
    summary = bake(project / "job.yaml", "--no-cache")
    assert "cache" not in summary or not summary["cache"]


@pytest.mark.slow
def test_cache_info_and_clear(project, tmp_path):
    cache = tmp_path / "c"
    bake(project / "job.yaml", "--cache", str(cache))
    info = CliRunner().invoke(cli, ["cache", "info", "--cache", str(cache), "--json"])
    report = json.loads(info.stdout)
    assert report["entries"]["map"] == 3 and report["entries"]["layout"] == 1 and report["bytes"] > 0
    cleared = CliRunner().invoke(cli, ["cache", "clear", "--cache", str(cache)])
    assert cleared.exit_code == 0 and "cleared" in cleared.output
    assert json.loads(CliRunner().invoke(cli, ["cache", "info", "--cache", str(cache), "--json"]).stdout)["blobs"] == 0
    assert bake(project / "job.yaml", "--cache", str(cache))["cache"]["baked"] == 3


@pytest.mark.slow
def test_cached_files_swapped_for_other_valid_files_are_baked_again_in_the_same_run(project):
    """Blobs replaced by other valid PNGs (a bad sync, files copied into the cache folder): the next bake
    finds the swap (a blob's bytes no longer hash to its name), bakes those units in the same run with a
    warning, and writes what a fresh bake writes."""
    root = Path(os.environ["TEXBAKE_CACHE"]) / "v1"
    bake(project / "job.yaml")
    original = {n: (project / "out" / n).read_bytes() for n in FILES}
    blobs = sorted(b for b in (root / "blobs").rglob("*") if b.is_file())
    assert len(blobs) >= 3
    first = blobs[0].read_bytes()
    for a, b in zip(blobs, blobs[1:]):
        a.write_bytes(b.read_bytes())  # every blob holds another's (valid) bytes
    blobs[-1].write_bytes(first)
    shutil.rmtree(project / "out")
    summary = bake(project / "job.yaml")
    assert summary["cache"]["baked"] == 3, summary["cache"]
    assert sum("was damaged and is baked again" in w for w in summary["warnings"]) >= 3, summary["warnings"]
    assert {n: (project / "out" / n).read_bytes() for n in FILES} == original
    assert bake(project / "job.yaml")["cache"]["current"] == 3
