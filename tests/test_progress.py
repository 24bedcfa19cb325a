"""Chunk progress: bakers count their chunks, the outermost count reports, the CLI's JSON lines carry it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from texbake import progress


def test_only_the_outermost_count_reports():
    seen: list[tuple[int, int]] = []
    previous = progress.set_sink(lambda done, total: seen.append((done, total)))
    try:
        with progress.chunks(2) as outer:
            with progress.chunks(5) as inner:  # a ray query inside a path batch: silent
                inner.tick()
            outer.tick()
            outer.tick()
        with progress.chunks(1) as later:  # the outer one closed: the next count reports again
            later.tick()
    finally:
        progress.set_sink(previous)
    assert seen == [(0, 2), (1, 2), (2, 2), (0, 1), (1, 1)]


def test_ray_maps_count_their_batches(tmp_path):
    from texbake.bake.ao import bake_ao, geometric_normals
    from texbake.bake.rasterize import rasterize
    from texbake.io.meshes import load_mesh
    from texbake.raytrace.scene import RayScene
    from texbake.uv.layout import existing_layout

    trimesh.creation.box().export(tmp_path / "box.obj")
    mesh = load_mesh(tmp_path / "box.obj")
    mesh = type(mesh)(**{**vars(mesh), "uv": np.c_[mesh.positions[:, 0], mesh.positions[:, 1]] * 0.5 + 0.5})
    surface, _ = rasterize(mesh, existing_layout(mesh), 256, 256)
    seen: list[tuple[int, int]] = []
    previous = progress.set_sink(lambda done, total: seen.append((done, total)))
    try:
        with RayScene([mesh], threads=2) as scene:
            bake_ao(surface, scene, geometric_normals(mesh.positions, mesh.faces), samples=512)
    finally:
        progress.set_sink(previous)
    total = seen[0][1]
    assert total > 1 and seen[0] == (0, total) and seen[-1] == (total, total)
    assert sorted(d for d, _ in seen) == list(range(total + 1))


@pytest.mark.slow
def test_progress_json_has_chunk_lines(tmp_path):
    trimesh.creation.box().export(tmp_path / "box.obj")
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: box.obj}]\nuv: {mode: unwrap}\n"
        "bake: {resolution: 128, mesh_output: null, maps: [{type: ao, samples: 256, output: ao.png}]}\n"
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-P",
            "-m",
            "texbake",
            "bake",
            str(tmp_path / "job.yaml"),
            "--progress",
            "json",
            "-q",
            "--no-cache",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in proc.stderr.splitlines()]
    counted = [line for line in lines if "done" in line]
    assert counted and all(line["stage"] == "ao" for line in counted)
    assert counted[-1]["done"] == counted[-1]["total"]


def test_the_status_line_fits_an_80_column_terminal_and_the_compile_note_has_its_own_line(capsys):
    """The first run's compile note is printed once, on its own line; the stage's name is shortened so
    the bar and the times stay on the line."""
    import io

    from rich.console import Console

    from texbake.cli.progress import StageBar

    out = io.StringIO()
    note = "texbake: compiling kernels on this first run (`texbake warmup` does it ahead)"
    bar = StageBar(note, Console(file=out, width=80, force_terminal=True))
    with bar:
        bar.stage("a_mesh_with_a_rather_long_name_from_a_vendor_pack_lod0", "rasterize")
        bar.chunks(3, 10)
        bar.bar.refresh()
    lines = [line for line in out.getvalue().replace("\r", "\n").splitlines() if line.strip()]
    assert lines[0].startswith("texbake: compiling kernels") and len(lines[0]) <= 80
    description = bar.bar.tasks[-1].description
    assert description.endswith("…") and len(description) <= 80 - 54
