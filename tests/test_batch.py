"""Batches (`texbake bake` of many configs, --jobs, --keep-going, batch files), --set, --only and the
Python API, through the real CLI; outputs read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

import texbake
from texbake.cli.main import cli
from texbake.errors import ConfigError, JobError
from texbake.io.images import read_image

pytestmark = pytest.mark.integration

_JOB = """
version: 1
meshes: [{{path: box.obj, name: {name}}}]
uv: {{mode: unwrap}}
textures: {{grid: {{type: checker, scale: [4, 4]}}}}
bake:
  resolution: 32
  maps:
    - {{type: albedo, texture: grid, output: "out/{{mesh}}_albedo.png"}}
    - {{type: uv_mask, output: "out/{{mesh}}_mask.png"}}
  mesh_output: null
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """Three small configs (a, b, c) over one box."""
    trimesh.creation.box().export(tmp_path / "box.obj")
    for name in "abc":
        (tmp_path / f"{name}.yaml").write_text(_JOB.format(name=name))
    return tmp_path


def _run(*args: str):
    return CliRunner().invoke(cli, ["bake", *map(str, args)])


@pytest.mark.slow
def test_several_configs_and_a_folder(folder):
    result = _run(folder / "a.yaml", folder / "b.yaml", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert (doc["ok"], doc["failed"], [Path(j["label"]).name for j in doc["jobs"]]) == (2, 0, ["a.yaml", "b.yaml"])
    assert sorted(p.name for p in (folder / "out").iterdir()) == [
        "a_albedo.png",
        "a_mask.png",
        "b_albedo.png",
        "b_mask.png",
    ]
    result = _run(folder, "--json", "--set", "bake.resolution=16", "--only", "uv_mask")
    doc = json.loads(result.stdout)
    assert result.exit_code == 0 and doc["ok"] == 3
    assert read_image(folder / "out" / "c_mask.png")[0].shape == (16, 16, 1)
    assert read_image(folder / "out" / "a_albedo.png")[0].shape[0] == 32  # --only left it alone
    assert not (folder / "out" / "c_albedo.png").exists()


@pytest.mark.slow
def test_parallel_jobs_give_the_bytes_of_a_sequential_run(folder, tmp_path_factory):
    sequential = tmp_path_factory.mktemp("seq")
    parallel = tmp_path_factory.mktemp("par")
    assert _run(folder, "--out", sequential, "-q").exit_code == 0
    result = _run(folder, "--out", parallel, "--jobs", "2", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["ok"] == 3
    names = sorted(p.name for p in (sequential / "out").iterdir())
    assert names == sorted(p.name for p in (parallel / "out").iterdir()) and len(names) == 6
    for name in names:
        assert (sequential / "out" / name).read_bytes() == (parallel / "out" / name).read_bytes(), name


@pytest.mark.slow
def test_a_bad_config_stops_the_batch_before_any_work(folder):
    (folder / "b.yaml").write_text(_JOB.format(name="b").replace("box.obj", "nope.obj"))
    result = _run(folder, "--json")
    assert result.exit_code == 2
    doc = json.loads(result.stdout)
    assert doc["jobs"] == [] and "nope.obj" in doc["error"]
    assert not (folder / "out").exists()
    # With --keep-going the bad one fails and the others are baked.
    result = _run(folder, "--json", "--keep-going")
    assert result.exit_code == 2
    doc = json.loads(result.stdout)
    assert [(Path(j["label"]).name, j["status"]) for j in doc["jobs"]] == [
        ("a.yaml", "ok"),
        ("b.yaml", "failed"),
        ("c.yaml", "ok"),
    ]


def test_two_jobs_writing_one_file_are_refused(folder):
    (folder / "b.yaml").write_text(_JOB.format(name="a"))
    result = _run(folder / "a.yaml", folder / "b.yaml")
    assert result.exit_code == 2
    assert (
        "b.yaml: writes" in result.output
        and "as " in result.output
        and "two jobs of the batch, one file" in result.output
    )
    assert not (folder / "out").exists()


@pytest.mark.slow
def test_a_failing_job_without_keep_going_skips_the_rest(folder, monkeypatch):
    import texbake.pipeline.run as run

    real = run.run_job

    def flaky(job, *args, **kwargs):
        if job.path.name == "a.yaml":
            raise JobError("disk on fire")
        return real(job, *args, **kwargs)

    monkeypatch.setattr(run, "run_job", flaky)
    result = _run(folder, "--json")
    assert result.exit_code == 1
    assert [j["status"] for j in json.loads(result.stdout)["jobs"]] == ["failed", "skipped", "skipped"]
    result = _run(folder, "--json", "--keep-going")
    assert [j["status"] for j in json.loads(result.stdout)["jobs"]] == ["failed", "ok", "ok"]


@pytest.mark.slow
def test_batch_file_with_a_template(folder):
    meshes = folder / "assets"
    meshes.mkdir()
    for name in ("rock_low", "tree_low"):
        trimesh.creation.icosphere(subdivisions=1).export(meshes / f"{name}.obj")
    template = folder / "base.yaml"
    template.write_text(_JOB.format(name="x").replace('"out/{mesh}_albedo.png"', '"out/{stem}/albedo.png"'))
    (folder / "batch.yaml").write_text(
        "batch:\n  template: base.yaml\n  meshes_glob: 'assets/*_low.obj'\n"
        "  items: [{mesh: box.obj, name: crate, set: {bake.resolution: 16}}]\n  configs: [a.yaml]\n"
    )
    result = _run(folder / "batch.yaml", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["ok"] == 4
    assert (folder / "out" / "rock_low" / "albedo.png").is_file() and (folder / "out" / "tree_low_mask.png").is_file()
    assert read_image(folder / "out" / "crate_mask.png")[0].shape[0] == 16
    (folder / "batch2.yaml").write_text("batch:\n  items: [{mesh: box.obj}]\n")
    result = _run(folder / "batch2.yaml")
    assert result.exit_code == 2 and "items and meshes_glob need a template" in result.output


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "bake.resolution"], "write KEY=VALUE"),
        (["--set", "meshes[3].path=x.obj"], "--set meshes[3].path: no item 3 (the list has 1)"),
        (["--set", "bake.resolution=[1, 2"], "the value is not YAML"),
        (["--only", "ao"], "the config bakes none of these"),
        (["--only", "aoo"], "--only aoo: not a map type or step"),
    ],
)
def test_set_and_only_errors(folder, args, message):
    result = _run(folder / "a.yaml", *args)
    assert result.exit_code == 2 and message in result.output, result.output


@pytest.mark.slow
def test_python_api_file_and_dict_go_through_the_same_checks(folder):
    summary = texbake.bake_job(folder / "a.yaml", overrides={"bake.resolution": 16})
    assert summary.resolution == (16, 16)
    import yaml

    data = yaml.safe_load(_JOB.format(name="d"))
    summary = texbake.bake_job(data, base_dir=folder)
    mask = read_image(folder / "out" / "d_mask.png")[0]
    assert summary.meshes[0].name == "d" and mask.shape == (32, 32, 1) and np.isin(mask, [0, 1]).all()
    data["bake"]["maps"][0]["texture"] = "nope"
    with pytest.raises(ConfigError, match="no texture named 'nope'"):
        texbake.load_job(data, base_dir=folder)
    data["bake"]["maps"][0]["texture"] = "grid"
    data["meshes"][0]["path"] = "missing.obj"  # the loader's file checks run for a dict too
    with pytest.raises(ConfigError, match="file not found: missing.obj"):
        texbake.load_job(data, base_dir=folder)


@pytest.mark.slow
def test_warmup_bakes_every_map_type_and_cache_state_is_read(tmp_path, monkeypatch):
    from texbake.bake.maps import MAP_KINDS
    from texbake.pipeline.warmup import cache_is_cold, warmup_maps

    assert {m["type"] for m in warmup_maps()} == set(MAP_KINDS)  # a new map type joins the warm-up
    result = CliRunner().invoke(cli, ["warmup"])
    assert result.exit_code == 0, result.output
    assert "kernels" in result.output
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert cache_is_cold()
    (tmp_path / "texbake").mkdir()
    (tmp_path / "texbake" / "texel_cover._count-131.py311.nbi").write_bytes(b"")
    assert not cache_is_cold()


@pytest.mark.slow
def test_hostile_batch_file_is_a_one_line_error(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("batch:\n  configs: " + "[" * 5000 + "]" * 5000 + "\n")
    result = _run(deep)
    assert result.exit_code == 2 and "not a readable batch file: nested too deeply" in result.output
    odd = tmp_path / "odd.yaml"
    odd.write_text("batch:\n  configs: [{a: 1}]\n")
    result = _run(odd)
    assert result.exit_code == 2 and "entries are paths or globs" in result.output


def test_a_config_listed_twice_is_refused(folder):
    result = _run(folder / "a.yaml", folder / "a.yaml")
    assert result.exit_code == 2 and "two jobs of the batch, one file" in result.output


@pytest.mark.slow
def test_qa_report_flags_transfer_rays_that_miss(tmp_path):
    trimesh.creation.box().export(tmp_path / "low.obj")
    trimesh.creation.icosphere(subdivisions=2, radius=0.1).export(tmp_path / "high.obj")  # far inside the box
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: low.obj, source: high.obj}]\nuv: {mode: unwrap}\n"
        "bake:\n  resolution: 32\n  maps: [{type: normal, output: n.png}, {type: uv_mask, output: m.png}]\n"
        "  mesh_output: null\n"
    )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "--json"])
    assert result.exit_code == 0, result.output
    qa = json.loads(result.stdout)["meshes"][0]["qa"]
    assert qa[0]["type"] == "normal" and qa[0]["ray_miss"] > 0.9
    assert qa[1] == {"map": 1, "type": "uv_mask", "nan_texels": 0}
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml")])
    assert "of the transfer rays met no high mesh" in result.output
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "--set", "bake.qa.ray_miss=1"])
    assert "of the transfer rays met no high mesh" not in result.output


@pytest.mark.slow
def test_progress_json_lines(folder):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "bake", str(folder / "a.yaml"), "--progress", "json", "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in proc.stderr.splitlines()]
    stages = [line["stage"] for line in lines]
    assert stages[0] == "load" and {"uv", "rasterize", "albedo", "uv_mask", "write"} <= set(stages)
    assert all(line["config"].endswith("a.yaml") for line in lines)
    assert [line["seconds"] for line in lines] == sorted(line["seconds"] for line in lines)


@pytest.mark.slow
def test_a_dask_local_cluster_bakes_the_same_bytes(folder, tmp_path):
    pytest.importorskip("distributed")
    # AO too: ray-traced maps on workers with their own thread pools.
    for name in "abc":
        text = _JOB.format(name=name).replace(
            "  mesh_output: null", '    - {type: ao, samples: 8, output: "out/{mesh}_ao.png"}\n  mesh_output: null'
        )
        (folder / f"{name}.yaml").write_text(text)
    local = _run(folder, "--out", tmp_path / "local", "--no-cache", "--json")
    assert local.exit_code == 0, local.output
    dask = _run(folder, "--out", tmp_path / "dask", "--no-cache", "--json", "--scheduler", "local", "--jobs", "2")
    assert dask.exit_code == 0, dask.output
    doc = json.loads(dask.stdout)
    assert doc["ok"] == 3 and [Path(j["label"]).name for j in doc["jobs"]] == ["a.yaml", "b.yaml", "c.yaml"]
    files = sorted(p.name for p in (tmp_path / "local" / "out").iterdir())
    assert len(files) == 9 and files == sorted(p.name for p in (tmp_path / "dask" / "out").iterdir())
    for name in files:
        assert (tmp_path / "local" / "out" / name).read_bytes() == (tmp_path / "dask" / "out" / name).read_bytes()


@pytest.mark.slow
def test_a_dask_job_failure_is_reported_and_stops_the_rest(folder):
    pytest.importorskip("distributed")
    (folder / "box.obj").write_text("not a mesh\n")
    result = _run(folder, "--scheduler", "local", "--jobs", "2", "--json", "--no-cache")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert doc["failed"] >= 1 and all(j["status"] in ("failed", "skipped") for j in doc["jobs"])
    assert "box.obj" in next(j["error"] for j in doc["jobs"] if j["status"] == "failed")


@pytest.mark.slow
def test_an_unreachable_scheduler_is_a_usage_error(folder):
    pytest.importorskip("distributed")
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = _run(folder / "a.yaml", "--scheduler", "tcp://127.0.0.1:1", "--no-cache")
    assert result.exit_code == 2 and "cannot reach the scheduler" in result.output


def test_a_folder_another_worker_makes_meanwhile_is_writable(tmp_path, monkeypatch):
    # Two batch workers plan outputs in one new folder at once: the second one's probe finds it made.
    from texbake.io.atomic import OutputSet
    from texbake.pipeline.plan import writable_problem

    real_mkdir = Path.mkdir

    def racing(self, *args, **kwargs):
        real_mkdir(self, *args, **kwargs)  # the other worker got there first
        raise FileExistsError(17, "File exists", str(self))

    monkeypatch.setattr(Path, "mkdir", racing)
    assert writable_problem(tmp_path / "new" / "a.png") is None
    with OutputSet() as outputs:
        outputs.path(tmp_path / "other" / "b.png").write_bytes(b"x")
    monkeypatch.setattr(Path, "mkdir", real_mkdir)
    assert (tmp_path / "other" / "b.png").read_bytes() == b"x"
