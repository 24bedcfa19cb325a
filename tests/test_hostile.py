"""Hostile input and faults: every case runs the real CLI in a child process and checks the promises.

For each case: the exit code (2 config/usage, 1 job failure, 128+N a signal), stderr is one line
without "Traceback" or "internal error" and names what is wrong, the inputs' bytes are unchanged,
and the output folder holds either the whole set or nothing (no temporary files).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

# A 4 x 4 grid of quads on z = 0 with UVs filling the unit square (v up), as OBJ text.
_N = 4


def _grid_obj(uv_offset: float = 0.0, header: bytes = b"") -> bytes:
    lines = []
    for j in range(_N + 1):
        for i in range(_N + 1):
            lines.append(f"v {i / _N} {j / _N} 0")
            lines.append(f"vt {i / _N + uv_offset} {j / _N + uv_offset}")
    for j in range(_N):
        for i in range(_N):
            a = j * (_N + 1) + i + 1
            b, c, d = a + 1, a + _N + 2, a + _N + 1
            lines.append(f"f {a}/{a} {b}/{b} {c}/{c} {d}/{d}")
    return header + ("\n".join(lines) + "\n").encode()


BASE = """\
version: 1
meshes: [{path: grid.obj}]
uv: {mode: existing}
textures:
  grid: {type: checker, scale: [8, 8]}
  photo: {type: image, path: photo.png}
bake:
  resolution: 32
  margin: 2
  maps:
    - {type: albedo, texture: grid, output: "out/{mesh}_albedo.png"}
    - {type: albedo, texture: photo, output: "out/{mesh}_photo.png"}
    - {type: normal, output: "out/{mesh}_normal.exr"}
"""
# What BASE writes: three maps and the mesh (OBJ + MTL, GLB).
BASE_OUTPUTS = {
    "grid_albedo.png",
    "grid_photo.png",
    "grid_normal.exr",
    "grid_baked.obj",
    "grid_baked.mtl",
    "grid_baked.glb",
}


def _write_png(path: Path, channels: int = 3, size: int = 8) -> None:
    from texbake.io.images import write_image

    pixels = np.random.default_rng(1).random((size, size, channels)).astype(np.float32)
    write_image(path, pixels, pixel_type="uint8" if path.suffix == ".png" else "float")


@pytest.fixture
def job(tmp_path: Path) -> Path:
    """A folder with grid.obj, photo.png and job.yaml (BASE)."""
    (tmp_path / "grid.obj").write_bytes(_grid_obj())
    _write_png(tmp_path / "photo.png")
    (tmp_path / "job.yaml").write_text(BASE)
    return tmp_path


def texbake(
    cwd: Path,
    *args: str,
    timeout: float = 120,
    limits: Callable[[], None] | None = None,
    env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess[str]:
    """texbake in a child process, in `cwd`."""
    return subprocess.run(
        [sys.executable, "-P", "-m", "texbake", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limits,
        env={**os.environ, **(env or {})},
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below `folder` (outputs under out/ excluded), by relative path."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "out" not in p.parts
    }


def assert_one_line(proc: subprocess.CompletedProcess[str], code: int, *needles: str) -> None:
    """Exit code `code`, and stderr one line naming every needle, no traceback."""
    err = proc.stderr
    assert proc.returncode == code, (proc.returncode, err)
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "internal error" not in err, err
    for needle in needles:
        assert needle in err, (needle, err)


def out_names(folder: Path) -> set[str]:
    """Names in folder/out (none if it is missing or not a folder)."""
    out = folder / "out"
    return {p.name for p in out.iterdir()} if out.is_dir() else set()


def assert_whole_or_nothing(folder: Path, expected: set[str] | None = None, existing: set[str] | None = None) -> None:
    """No temporary or backup file anywhere; out/ holds what it held before (`existing`) and either
    nothing more or exactly `expected` more."""
    leftovers = [
        p for p in folder.rglob("*") if ".tmp" in p.name or p.name.endswith(".bak") or p.name.startswith(".texbake")
    ]
    assert not leftovers, leftovers
    new = out_names(folder) - (existing or set())
    assert new in (set(), expected or set()), new


# Config cases: (name, change to the job folder, command, exit code, what stderr names) ---------------


def _yaml(text: str) -> Callable[[Path], None]:
    return lambda d: (d / "job.yaml").write_text(textwrap.dedent(text))


def _edit(old: str, new: str) -> Callable[[Path], None]:
    def change(d: Path) -> None:
        text = (d / "job.yaml").read_text()
        assert old in text
        (d / "job.yaml").write_text(text.replace(old, new))

    return change


def _also(*changes: Callable[[Path], None]) -> Callable[[Path], None]:
    return lambda d: [c(d) for c in changes] and None


def _file(name: str, data: bytes) -> Callable[[Path], None]:
    return lambda d: (d / name).write_bytes(data)


_BOMB = "version: 1\na: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
)

# Variables that repeat each other twice per level: 2^40 characters if expanded.
_VARS_BOMB = (
    "version: 1\nmeshes: [{primitive: box}]\nvars:\n"
    + "".join(f"  v{i}: '${{v{i + 1}}}${{v{i + 1}}}'\n" for i in range(40))
    + "  v40: ab\nbake: {maps: [{type: ao, output: '${v0}.png'}]}\n"
)

CASES: list[tuple[str, Callable[[Path], None], tuple[str, ...], int, tuple[str, ...]]] = [
    # Hangs: refused at once.
    ("alias bomb", _yaml(_BOMB), ("bake", "job.yaml"), 2, ("expands to more than",)),
    ("vars bomb", _yaml(_VARS_BOMB), ("bake", "job.yaml"), 2, ("${v", "expands to more than 1,048,576 characters")),
    ("complex YAML key", _yaml("version: 1\n? [a, b]\n: 1\n"), ("validate", "job.yaml"), 2, ("a key must be a name",)),
    (
        "ten million frames",
        lambda p: None,
        ("bake", "job.yaml", "--frames", "1-10000000"),
        2,
        ("--frames", "at most 100,000"),
    ),
    (
        "deep nesting",
        _yaml("version: 1\nx: " + "[" * 3000 + "]" * 3000 + "\n"),
        ("bake", "job.yaml"),
        2,
        ("nested more than",),
    ),
    (
        "padding that cannot fit",
        _edit("{mode: existing}", "{mode: unwrap, padding: 256}"),
        ("bake", "job.yaml"),
        2,
        ("uv.padding", "cannot fit in a 32-texel map"),
    ),
    (
        "coordinates of 1e308",
        _also(
            _file("grid.obj", b"v 1e308 0 0\nv -1e308 0 0\nv 0 1e308 0\nf 1 2 3\n"),
            _edit("{mode: existing}", "{mode: unwrap}"),
        ),
        ("bake", "job.yaml"),
        1,
        ("grid.obj", "vertex coordinates reach 1e+308"),
    ),
    (
        "NaN translate",
        _edit("[{path: grid.obj}]", "[{path: grid.obj, transform: {translate: [.nan, 0, 0]}}]"),
        ("bake", "job.yaml"),
        2,
        ("meshes[0].transform.translate[0]", "finite"),
    ),
    (
        "inf in a matrix",
        _edit(
            "[{path: grid.obj}]",
            "[{path: grid.obj, transform: {matrix: [[1,0,0,.inf],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}]",
        ),
        ("validate", "job.yaml"),
        2,
        ("matrix", "finite"),
    ),
    (
        "zero up",
        _edit("{mode: existing}", "{mode: spherical, spherical: {up: [0, 0, 0]}}"),
        ("bake", "job.yaml"),
        2,
        ("uv.spherical.up", "zero vector"),
    ),
    (
        "zero axis",
        _edit("{mode: existing}", "{mode: cylindrical, cylindrical: {axis: [0, 0, 0]}}"),
        ("bake", "job.yaml"),
        2,
        ("uv.cylindrical.axis",),
    ),
    (
        "up parallel to the view",
        _edit("{mode: existing}", "{mode: projective, projective: {position: [0, 5, 0], up: [0, 1, 0]}}"),
        ("bake", "job.yaml"),
        2,
        ("uv.projective", "up is parallel"),
    ),
    (
        "zero light direction",
        _edit("bake:\n", "lights: [{type: sun, direction: [0, 0, 0]}]\nbake:\n"),
        ("bake", "job.yaml"),
        2,
        ("lights[0].direction",),
    ),
    # Inputs overwritten: refused before work.
    (
        "map over its texture",
        _edit('"out/{mesh}_photo.png"', "photo.png"),
        ("bake", "job.yaml"),
        2,
        ("bake.maps[1].output", "would overwrite an input", "textures.photo.path"),
    ),
    (
        "map over the config",
        _edit('"out/{mesh}_photo.png"', "job.yaml"),
        ("bake", "job.yaml"),
        2,
        ("bake.maps[1].output",),
    ),
    # Two outputs on one file after normalization.
    (
        "same file twice",
        _edit('"out/{mesh}_photo.png"', '"out/./grid_albedo.png"'),
        ("bake", "job.yaml"),
        2,
        ("bake.maps[1].output", "the same file as bake.maps[0].output"),
    ),
    # Outputs that cannot be written: found by validate too.
    (
        "output is a directory",
        lambda d: (d / "out" / "grid_normal.exr").mkdir(parents=True),
        ("validate", "job.yaml"),
        2,
        ("bake.maps[2].output", "is a directory"),
    ),
    (
        "parent is a file",
        lambda d: (d / "out").write_text("x"),
        ("validate", "job.yaml"),
        2,
        ("out is a file, not a folder",),
    ),
    (
        "under /proc",
        _edit('"out/{mesh}_albedo.png"', '"/proc/nope/{mesh}.png"'),
        ("validate", "job.yaml", "--allow-outside"),
        2,
        ("cannot write in /proc",),
    ),
    (
        "outside the output folder",
        _edit('"out/{mesh}_albedo.png"', '"../{mesh}_albedo.png"'),
        ("bake", "job.yaml"),
        2,
        ("lies outside the output folder", "--allow-outside"),
    ),
    (
        "mesh named ..",
        _edit("[{path: grid.obj}]", "[{path: grid.obj, name: '..'}]"),
        ("validate", "job.yaml"),
        2,
        ("meshes[0]",),
    ),
    # Internal errors that are now messages.
    (
        "UVs outside the square",
        _file("grid.obj", _grid_obj(uv_offset=5.0)),
        ("bake", "job.yaml"),
        2,
        ("uv.mode", "outside the unit UV square", "mode: unwrap"),
    ),
    ("UVs of 1e300", _file("grid.obj", _grid_obj(uv_offset=1e300)), ("validate", "job.yaml"), 2, ("unit square",)),
    (
        "resolution 1 covers nothing",
        _also(_edit("resolution: 32", "resolution: 1"), _file("grid.obj", _grid_obj(uv_offset=0.6))),
        ("bake", "job.yaml"),
        2,
        ("covers no texel center at 1x1",),
    ),
    (
        "format spec {mesh:d}",
        _edit("{mesh}_albedo", "{mesh:d}_albedo"),
        ("validate", "job.yaml"),
        2,
        ("bad placeholder", "{mesh:d}"),
    ),
    (
        "format spec {width:s}",
        _edit("{mesh}_albedo", "{width:s}_albedo"),
        ("validate", "job.yaml"),
        2,
        ("bad placeholder",),
    ),
    (
        "unknown {foo} in mesh_output",
        _edit("bake:\n", "bake:\n  mesh_output: '{foo}'\n"),
        ("validate", "job.yaml"),
        2,
        ("bake.mesh_output", "unknown placeholder '{foo}'"),
    ),
    (
        "seed beyond 64 bits",
        _edit(
            "    - {type: normal",
            "    - {type: ao, samples: 2, seed: 99999999999999999999999, output: out/ao.png}\n    - {type: normal",
        ),
        ("validate", "job.yaml"),
        2,
        ("bake.maps[2].seed",),
    ),
    (
        "light map composite naming no texture",
        _edit(
            "    - {type: normal",
            "    - {type: lightmap, samples: 1, composite: nope, output: out/l.exr}\n    - {type: normal",
        ),
        ("validate", "job.yaml"),
        2,
        ("bake.maps[2].composite", "no texture named 'nope'"),
    ),
    (
        "missing OCIO config",
        _edit("bake:\n", "color: {config: nope.ocio}\nbake:\n"),
        ("validate", "job.yaml"),
        2,
        ("color.config", "file not found: nope.ocio"),
    ),
    (
        "garbage OCIO config",
        _also(_edit("bake:\n", "color: {config: g.ocio}\nbake:\n"), _file("g.ocio", bytes(range(256)) * 4)),
        ("validate", "job.yaml"),
        2,
        ("g.ocio", "cannot load OCIO config"),
    ),
    (
        "unknown color space",
        _edit("photo: {type: image, path: photo.png}", "photo: {type: image, path: photo.png, colorspace: nope}"),
        ("validate", "job.yaml"),
        2,
        ("textures.photo.colorspace", "unknown color space 'nope'"),
    ),
    ("version 2", _edit("version: 1", "version: 2"), ("bake", "job.yaml"), 2, ("version: invalid value 2 (valid: 1)",)),
    ("/dev/zero as config", lambda d: None, ("bake", "/dev/zero"), 2, ("/dev/zero", "not a regular file")),
    ("huge config", _file("big.yaml", b"#" * (17 << 20)), ("bake", "big.yaml"), 2, ("too large for a config",)),
    ("binary config", _file("bin.yaml", bytes(range(128, 256))), ("bake", "bin.yaml"), 2, ("not UTF-8",)),
    # Inputs that are not what they claim.
    (
        "mesh is a directory",
        _also(_edit("grid.obj", "sub.obj"), lambda d: (d / "sub.obj").mkdir()),
        ("bake", "job.yaml"),
        2,
        ("meshes[0].path", "is a directory"),
    ),
    (
        "random bytes as a mesh",
        _file("grid.obj", bytes(range(256)) * 8),
        ("bake", "job.yaml"),
        1,
        ("grid.obj", "binary data"),
    ),
    (
        "empty GLB",
        _also(_edit("grid.obj", "e.glb"), _file("e.glb", b"")),
        ("validate", "job.yaml"),
        1,
        ("e.glb", "empty"),
    ),
    (
        "text as GLB",
        _also(_edit("grid.obj", "e.glb"), _file("e.glb", b"hello")),
        ("bake", "job.yaml"),
        1,
        ("e.glb", "not a GLB"),
    ),
    (
        "image that is not one",
        _file("photo.png", b"not a png"),
        ("validate", "job.yaml"),
        2,
        ("textures.photo.path", "photo.png"),
    ),
    (
        "truncated PNG texture",
        lambda d: (d / "photo.png").write_bytes((d / "photo.png").read_bytes()[:60]),
        ("bake", "job.yaml"),
        2,
        ("textures.photo.path", "photo.png", "hit end of file"),
    ),
    (
        "per-axis wrap",
        _edit("photo: {type: image, path: photo.png}", "photo: {type: image, path: photo.png, wrap: [repeat, clamp]}"),
        ("validate", "job.yaml"),
        0,
        (),
    ),
    (
        "5-channel EXR, named channels missing",
        _also(
            _edit("photo: {type: image, path: photo.png}", "photo: {type: image, path: five.exr, channels: [R, G, Q]}"),
            lambda d: _write_exr(d / "five.exr", 5),
        ),
        ("validate", "job.yaml"),
        1,
        ("five.exr", "no channel named 'Q'"),
    ),
]


def _write_exr(path: Path, channels: int) -> None:
    import OpenImageIO as oiio

    spec = oiio.ImageSpec(4, 4, channels, "float")
    spec.channelnames = ("R", "G", "B", "A", "Z")[:channels]
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(np.zeros((4, 4, channels), np.float32))
    out.close()


@pytest.mark.slow
@pytest.mark.parametrize("name, change, args, code, needles", CASES, ids=[c[0] for c in CASES])
def test_hostile_config(job, name, change, args, code, needles):
    change(job)
    before, existing = snapshot(job), out_names(job)
    proc = texbake(job, *args)
    if code == 0:
        assert proc.returncode == 0, proc.stderr
        return
    assert_one_line(proc, code, *needles)
    assert snapshot(job) == before, "an input was modified"
    assert_whole_or_nothing(job, existing=existing)


@pytest.mark.slow
def test_mesh_output_equal_to_the_input_mesh(job):
    _edit('"out/{mesh}_albedo.png"', '"{mesh}_albedo.png"')(job)
    _edit("bake:\n", "bake:\n  mesh_output: grid\n  mesh_formats: [obj]\n")(job)
    before = snapshot(job)
    proc = texbake(job, "bake", "job.yaml")
    assert_one_line(proc, 2, "bake.mesh_output", "grid.obj: would overwrite an input of the job (meshes[0].path)")
    assert snapshot(job) == before


@pytest.mark.slow
def test_base_job_writes_the_whole_set(job):
    """The corpus' reference: BASE bakes, and validate lists what bake then writes."""
    listed = texbake(job, "validate", "job.yaml", "--json")
    assert listed.returncode == 0, listed.stderr
    proc = texbake(job, "bake", "job.yaml", "--quiet")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert_whole_or_nothing(job, BASE_OUTPUTS)
    import json

    assert {Path(p).name for p in json.loads(listed.stdout)["outputs"]} == BASE_OUTPUTS


@pytest.mark.slow
def test_five_channel_exr_uses_rgba(job):
    _edit("photo: {type: image, path: photo.png}", "photo: {type: image, path: five.exr}")(job)
    _write_exr(job / "five.exr", 5)
    proc = texbake(job, "bake", "job.yaml", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert_whole_or_nothing(job, BASE_OUTPUTS)


@pytest.mark.slow
def test_latin1_obj_is_read(job):
    (job / "grid.obj").write_bytes(_grid_obj(header=b"# caf\xe9 cr\xe8me\n"))
    proc = texbake(job, "bake", "job.yaml", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert_whole_or_nothing(job, BASE_OUTPUTS)


# Command outputs -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_unwrap_and_render_refuse_to_overwrite_their_inputs(job):
    (job / "t.yaml").write_text("type: image\npath: photo.png\n")
    (job / "link.png").symlink_to(job / "photo.png")
    before = snapshot(job)
    assert_one_line(
        texbake(job, "unwrap", "grid.obj", "-o", "grid.obj", "--method", "box"), 2, "--output 'grid.obj'", "input"
    )
    assert_one_line(
        texbake(job, "texture", "render", "t.yaml", "-o", "t.yaml"), 2, "--output 't.yaml'", "unsupported format"
    )
    # Through a symlink: link.png is photo.png, which the texture reads.
    assert_one_line(texbake(job, "texture", "render", "t.yaml", "-o", "link.png"), 2, "--output 'link.png'", "input")
    assert snapshot(job) == before


@pytest.mark.slow
def test_unwrap_with_a_bad_preview_writes_nothing(job):
    proc = texbake(job, "unwrap", "grid.obj", "-o", "out/g.glb", "--method", "box", "--preview", "out/p.jpgx")
    assert_one_line(proc, 2, "--preview 'out/p.jpgx'", "unsupported format")
    assert not (job / "out").exists()


def test_an_output_that_becomes_a_directory_mid_run_leaves_nothing(job, monkeypatch):
    """The commit itself fails (a directory appeared at the last output): earlier files are rolled back."""
    from texbake.errors import JobError
    from texbake.io.atomic import OutputSet

    (job / "keep.png").write_bytes(b"old")
    with pytest.raises(JobError, match=r"out/b\.png: is a directory"):
        with OutputSet() as outputs:
            outputs.path(job / "keep.png").write_bytes(b"new")
            outputs.path(job / "out" / "b.png").write_bytes(b"b")
            (job / "out" / "b.png").mkdir()
    assert (job / "keep.png").read_bytes() == b"old"
    assert_whole_or_nothing(job, existing={"b.png"})


@pytest.mark.slow
def test_a_write_that_fails_mid_job_leaves_nothing(job):
    """A file-size limit (like a full disk) fails a later write: one line, exit 1, no file left."""
    limit = 100_000

    def small_files() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    _write_png(job / "photo.png", size=256)  # noise: its bake does not compress below the limit
    _edit("resolution: 32", "resolution: 512")(job)
    proc = texbake(job, "bake", "job.yaml", limits=small_files)
    assert_one_line(proc, 1, "cannot write")
    assert ".tmp" not in proc.stderr, "the message must name the real output"
    assert_whole_or_nothing(job)


def test_memory_limit_of_the_process_is_honored(job):
    def three_gib() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

    _edit("resolution: 32", "resolution: 12000")(job)
    proc = texbake(job, "validate", "job.yaml", limits=three_gib)
    assert_one_line(proc, 2, "bake.resolution: 12000x12000", "this process may use 3.0 GiB")


def test_debug_after_the_subcommand(job):
    proc = texbake(job, "bake", "nope.yaml", "--debug")
    assert proc.returncode == 2 and "Traceback" in proc.stderr and "nope.yaml: config file not found" in proc.stderr


# Signals ---------------------------------------------------------------------------------------------

SLOW = """\
version: 1
meshes: [{primitive: sphere}]
uv: {mode: box}
bake:
  resolution: 256
  maps:
    - {type: ao, samples: 4096, output: "out/{mesh}_ao.png"}
    - {type: normal, output: "out/{mesh}_normal.png"}
"""


def _children(pid: int) -> list[int]:
    """Pids of the processes whose parent is `pid`."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _start(cwd: Path, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "TMPDIR": str(cwd / "tmp")}
    (cwd / "tmp").mkdir(exist_ok=True)
    return subprocess.Popen(
        [sys.executable, "-P", "-m", "texbake", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
@pytest.mark.parametrize("after", [0.5, 4.0])
def test_signal_during_a_bake(tmp_path, sig, after):
    (tmp_path / "job.yaml").write_text(SLOW)
    proc = _start(tmp_path, "bake", "job.yaml")
    time.sleep(after)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the bake finished before the signal")
    assert proc.returncode == 128 + sig, err
    assert err.count("\n") == 1 and f"stopped by {sig.name}" in err and "Traceback" not in err, err
    assert_whole_or_nothing(tmp_path)


def _unwrap_job(tmp_path: Path) -> None:
    import trimesh

    trimesh.creation.icosphere(subdivisions=5).export(tmp_path / "ico.obj")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL], ids=lambda s: s.name)
def test_signal_during_an_unwrap_leaves_no_child(tmp_path, sig):
    _unwrap_job(tmp_path)
    proc = _start(tmp_path, "unwrap", "ico.obj", "-o", "out/ico.glb")
    children: list[int] = []
    deadline = time.monotonic() + 60
    while not children and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        children = _children(proc.pid)  # the xatlas runs
    assert children, "no xatlas child seen"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (128 + sig, -sig), err
    deadline = time.monotonic() + 10
    while any(_alive(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [c for c in children if _alive(c)], "an xatlas child outlived texbake"
    if sig != signal.SIGKILL:
        assert f"stopped by {sig.name}" in err and err.count("\n") == 1, err
        assert not list((tmp_path / "tmp").iterdir()), "a texbake-xatlas-* folder was left"
    assert_whole_or_nothing(tmp_path)


@pytest.mark.slow
def test_an_image_the_meshs_material_names_is_an_input(job):
    """An OBJ's MTL and the images it names are read with the mesh: no output may overwrite them."""
    (job / "grid.obj").write_bytes(_grid_obj(header=b"mtllib grid.mtl\n"))
    (job / "grid.mtl").write_text("newmtl m\nmap_Kd -bm 1.0 skin.png\n")
    _write_png(job / "skin.png")
    _edit('"out/{mesh}_photo.png"', "skin.png")(job)
    before = snapshot(job)
    assert_one_line(texbake(job, "bake", "job.yaml"), 2, "bake.maps[1].output", "skin.png: would overwrite an input")
    assert snapshot(job) == before


# -- Numbers from the command line are checked like config numbers ------------------------------------


def _commands(group, prefix=()):
    """(name, click command) of every command, subcommands included."""
    import click

    for name, command in group.commands.items():
        if isinstance(command, click.Group):
            yield from _commands(command, (*prefix, name))
        else:
            yield " ".join((*prefix, name)), command


def test_every_float_option_of_every_command_must_be_finite():
    """No command takes a float option that lets nan or inf through (the config's rule for numbers)."""
    import click

    from texbake.cli.main import cli
    from texbake.cli.options import FiniteFloat

    floats = [
        (name, p.name)
        for name, command in _commands(cli)
        for p in command.params
        if isinstance(p.type, click.types.FloatParamType) and not isinstance(p.type, FiniteFloat)
    ]
    assert floats == []
    assert any(isinstance(p.type, FiniteFloat) for _, c in _commands(cli) for p in c.params)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_command_line_numbers_are_refused(tmp_path, value):
    from click.testing import CliRunner

    from texbake.cli.main import cli
    from texbake.io.images import write_image

    write_image(tmp_path / "sky.exr", np.ones((8, 16, 3), np.float32), pixel_type="float")
    before = (tmp_path / "sky.exr").read_bytes()
    for args in (
        ["envmap", "convert", "sky.exr", "--rotate", value, "-o", "c.exr"],
        ["envmap", "convert", "sky.exr", "--clamp", value, "-o", "c.exr"],
        ["texture", "convert", "sky.exr", "--roughness", value, "-o", "t.png"],
    ):
        result = CliRunner().invoke(
            cli, [args[0], args[1], str(tmp_path / args[2]), *args[3:-1], str(tmp_path / args[-1])]
        )
        assert result.exit_code == 2, (args, result.output)
        assert "finite" in result.output or "range" in result.output, result.output
        assert not (tmp_path / args[-1]).exists()
    assert (tmp_path / "sky.exr").read_bytes() == before


# -- Every error at once; every --json a document ----------------------------------------------------

_MANY = (
    "version: 1\nmeshes: [{primitive: box, nme: x}]\nbake:\n  resolution: 7000000\n"
    "  maps: [{type: aoo, output: a.png}, {type: ao, samples: 0, output: b.png}]\n"
)


@pytest.mark.slow
def test_every_config_error_is_listed_with_its_place(tmp_path):
    (tmp_path / "job.yaml").write_text(_MANY)
    proc = texbake(tmp_path, "validate", "job.yaml")
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2 and len(lines) == 4 and "Traceback" not in proc.stderr, proc.stderr
    expected = [
        "job.yaml:2:27: meshes[0].nme",
        "job.yaml:5:17: bake.maps[0].type",
        "job.yaml:4:15: bake.resolution",
        "job.yaml:5:58: bake.maps[1].samples",
    ]
    for line, place in zip(lines, expected):
        assert line.startswith("texbake: error: ") and place in line, (place, line)


@pytest.mark.slow
def test_semantic_errors_are_listed_too_and_bounded(tmp_path):
    maps = "".join(f"    - {{type: albedo, texture: nope{i}, output: a{i}.png}}\n" for i in range(30))
    (tmp_path / "job.yaml").write_text(f"version: 1\nmeshes: [{{primitive: box}}]\nbake:\n  maps:\n{maps}")
    proc = texbake(tmp_path, "validate", "job.yaml")
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2 and len(lines) == 21, proc.stderr
    assert all("no texture named 'nope" in line for line in lines[:20]) and lines[-1].endswith("... and 10 more")


@pytest.mark.parametrize(
    "command",
    [["validate", "job.yaml"], ["plan", "job.yaml"], ["bake", "job.yaml"], ["validate", "job.yaml", "--nope"]],
)
def test_every_json_prints_one_document_also_on_failure(tmp_path, command):
    import json

    (tmp_path / "job.yaml").write_text(_MANY)
    proc = texbake(tmp_path, *command, "--json")
    doc = json.loads(proc.stdout)
    assert proc.returncode == doc["exit_code"] == 2, proc.stdout
    assert doc["errors"] and doc["errors"][0] in doc["error"]
    if "--nope" not in command:
        assert len(doc["errors"]) == 4


# -- Non-finite and negative input texels --------------------------------------------------------------


def _nan_exr(path: Path, shape=(16, 32, 3)) -> None:
    from texbake.io.images import write_image
    from texbake.io.nonfinite import policy

    pixels = np.full(shape, 0.5, np.float32)
    pixels[3, 5] = np.nan
    pixels[9, 2, 1] = np.inf
    with policy("keep"):  # a file as a broken renderer writes it
        write_image(path, pixels, pixel_type="float")


_NAN_INPUTS = {
    "texture image": "textures: {t: {type: image, path: nan.exr}}\nbake: {resolution: 16, mesh_output: null, maps: [{type: albedo, texture: t, output: a.png}]}\n",
    "sky light": "lights: [{type: sky, image: nan.exr}]\nbake: {resolution: 16, mesh_output: null, maps: [{type: lightmap, samples: 2, bounces: 0, output: l.exr}]}\n",
    "envmap step": "bake: {resolution: 16, mesh_output: null, maps: [], envmaps: [{input: nan.exr, output: c.exr, size: 4}]}\n",
}


@pytest.mark.slow
@pytest.mark.parametrize("where", list(_NAN_INPUTS))
def test_non_finite_inputs_are_refused_by_validate_and_repaired_on_request(tmp_path, where):
    import json

    _nan_exr(tmp_path / "nan.exr")
    before = (tmp_path / "nan.exr").read_bytes()
    (tmp_path / "job.yaml").write_text("version: 1\nmeshes: [{primitive: box}]\n" + _NAN_INPUTS[where])
    for command in ("validate", "bake"):
        proc = texbake(tmp_path, command, "job.yaml")
        assert_one_line(proc, 2, "nan.exr", "2 non-finite texel(s)", "x=5, y=3", "nonfinite: repair")
        assert_whole_or_nothing(tmp_path, set())
    proc = texbake(tmp_path, "bake", "job.yaml", "--fixnan", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert any("2 non-finite texel(s) repaired" in w for w in summary["warnings"]), summary["warnings"]
    from texbake.io.images import read_image

    written = [p for p in tmp_path.rglob("*") if p.suffix in (".png", ".exr") and p.name != "nan.exr"]
    assert written and all(np.isfinite(read_image(p)[0]).all() for p in written)
    assert (tmp_path / "nan.exr").read_bytes() == before


@pytest.mark.slow
def test_negative_radiance_is_clamped_with_a_warning(tmp_path):
    from texbake.io.images import read_image, write_image

    sky = np.full((16, 32, 3), 1.0, np.float32)
    sky[:4] = -3.0  # a band of negative "radiance"
    write_image(tmp_path / "neg.exr", sky, pixel_type="float")
    proc = texbake(tmp_path, "envmap", "irradiance", "neg.exr", "--size", "4", "-o", "irr.exr")
    assert proc.returncode == 0 and "negative radiance value(s) clamped to 0" in proc.stderr, proc.stderr
    assert read_image(tmp_path / "irr.exr")[0].min() >= 0


def test_no_writer_stores_non_finite_texels(tmp_path):
    from texbake.errors import JobError
    from texbake.io.images import write_image
    from texbake.outputs.containers import TextureImage, TextureSettings, write_texture

    bad = np.zeros((8, 8, 3), np.float32)
    bad[1, 2] = np.nan
    for path in ("a.exr", "a.png"):
        with pytest.raises(JobError, match="would store 1 non-finite texel"):
            write_image(tmp_path / path, bad, pixel_type="half")
    for path in ("a.tx", "a.dds", "a.ktx2"):
        with pytest.raises(JobError, match="x=2, y=1"):
            write_texture(tmp_path / path, TextureImage(bad, "lin_rec709", "color"), TextureSettings())
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_validate_finds_every_unreadable_input_with_exit_2(tmp_path):
    """A missing environment-map input, a sky image that is not an image and a bad $OCIO are config
    problems found by validate (exit 2, one line naming the key or variable), as a missing mesh is."""
    (tmp_path / "sky.exr").write_text("not an image")
    cases = {
        "bake: {maps: [], envmaps: [{input: missing.exr, output: c.exr, size: 4}]}\n": (
            "bake.envmaps[0].input",
            "missing.exr",
        ),
        "lights: [{type: sky, image: sky.exr}]\nbake: {maps: [{type: lightmap, samples: 2, output: l.exr}]}\n": (
            "lights[0].image",
            "sky.exr",
        ),
    }
    for body, needles in cases.items():
        (tmp_path / "job.yaml").write_text("version: 1\nmeshes: [{primitive: box}]\n" + body)
        for command in ("validate", "bake"):
            assert_one_line(texbake(tmp_path, command, "job.yaml"), 2, *needles)
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{primitive: box}]\nbake: {maps: [{type: ao, output: a.png}]}\n"
    )
    env = {**os.environ, "OCIO": str(tmp_path / "nope.ocio")}
    proc = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "validate", "job.yaml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert_one_line(proc, 2, "$OCIO=", "nope.ocio", "cannot load OCIO config")


@pytest.mark.slow
def test_preview_never_overwrites_what_the_job_reads_or_baked(tmp_path):
    import shutil

    for name in ("quickstart.yaml", "crate.obj", "wood.png"):
        shutil.copy(Path(__file__).resolve().parents[1] / "examples" / "quickstart" / name, tmp_path / name)
    assert texbake(tmp_path, "bake", "quickstart.yaml", "-q").returncode == 0
    before = snapshot(tmp_path)
    for target in ("wood.png", "out/crate_albedo.png"):
        assert_one_line(texbake(tmp_path, "preview", "quickstart.yaml", "-o", target), 2, target, "would overwrite")
    assert snapshot(tmp_path) == before


@pytest.mark.slow
def test_an_unreachable_scheduler_is_refused_within_its_timeout(job):
    pytest.importorskip("distributed")
    started = time.monotonic()
    proc = texbake(job, "bake", "job.yaml", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1")
    assert_one_line(proc, 2, "--scheduler tcp://127.0.0.1:9", "within 1 s")
    assert time.monotonic() - started < 20
    assert_whole_or_nothing(job, set())


@pytest.mark.slow
def test_leftovers_of_a_killed_bake_are_removed_by_the_next_run(tmp_path):
    """SIGKILL runs no cleanup: a killed bake's temporary files stay. The next run that writes into that
    folder removes texbake's own leftovers whose process is gone, and nothing else."""
    (tmp_path / "job.yaml").write_text(SLOW)
    proc = _start(tmp_path, "bake", "job.yaml")
    time.sleep(4.0)
    proc.kill()
    proc.wait(timeout=60)
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    fakes = [out / f".x_ao.texbake-{gone.pid}.abcd1234.tmp.png", out / f".x_ao.png.texbake-{gone.pid}.bak"]
    for fake in fakes:
        fake.write_bytes(b"left behind")
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = out / f".x_ao.texbake-{sleeper.pid}.efgh5678.tmp.png"  # a live process's: not touched
        mine = out / ".notes.txt"  # not texbake's naming: not touched
        live.write_bytes(b"in use")
        mine.write_bytes(b"mine")
        result = texbake(tmp_path, "bake", "job.yaml", "--set", "bake.maps[0].samples=1", timeout=300)
        assert result.returncode == 0, result.stderr
        left = {p.name for p in out.iterdir() if p.name.startswith(".")}
        assert left == {live.name, mine.name}, left
    finally:
        sleeper.kill()
        sleeper.wait()


@pytest.mark.slow
def test_every_command_estimates_its_memory_before_work_naming_its_own_option(tmp_path):
    from texbake.io.images import write_image

    write_image(tmp_path / "sky.exr", np.ones((8, 16, 3), np.float32), pixel_type="float")
    limit = 8 * 2**30  # an 8 GiB container

    def small() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    started = time.monotonic()
    proc = texbake(tmp_path, "envmap", "convert", "sky.exr", "--size", "8192", "-o", "c.exr", limits=small)
    assert_one_line(proc, 2, "--size 8192", "GiB", "may use 8.0 GiB")
    assert "bake.resolution" not in proc.stderr and time.monotonic() - started < 30
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{primitive: box}]\nbake: {maps: [], envmaps: "
        "[{input: sky.exr, output: c.exr, size: 8192, filters: [ggx]}]}\n"
    )

    assert_one_line(texbake(tmp_path, "validate", "job.yaml", limits=small), 2, "bake.envmaps[0].size 8192", "GiB")
    assert_whole_or_nothing(tmp_path, set())


def test_envmap_command_ranges_are_the_configs():
    """A command's option takes what the config's key takes (texbake.config.envmaps), no more."""
    import click

    from texbake.cli.envmap import envmap
    from texbake.config.envmaps import EnvOutputSpec

    def bounds(field: str) -> tuple[int, int]:
        meta = EnvOutputSpec.model_fields[field].metadata
        return next(m.ge for m in meta if hasattr(m, "ge")), next(m.le for m in meta if hasattr(m, "le"))

    def option(command: str, name: str) -> click.IntRange:
        return next(p.type for p in envmap.commands[command].params if p.name == name)

    for command, name, field in (
        ("convert", "size", "size"),
        ("prefilter", "size", "size"),
        ("irradiance", "size", "irradiance_size"),
        ("convert", "samples", "ggx_samples"),
        ("prefilter", "samples", "ggx_samples"),
    ):
        t = option(command, name)
        assert (t.min, t.max) == bounds(field), (command, name)
