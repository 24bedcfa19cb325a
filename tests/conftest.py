"""Shared fixtures: tiny configs and meshes built on the fly."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_MESHES = ROOT.parent / "shared" / "meshes"


def pytest_configure(config):
    """Bakes outside a test's own cache (module fixtures) use a fresh one, never the user's."""
    import os
    import tempfile

    os.environ["TEXBAKE_CACHE"] = tempfile.mkdtemp(prefix="texbake-test-cache-")


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory, monkeypatch):
    """Every test bakes with a cache of its own (a second bake within a test hits it)."""
    monkeypatch.setenv("TEXBAKE_CACHE", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture
def write_config(tmp_path: Path):
    """write_config(yaml_text, name='job.yaml') -> Path, dedented, in a temp folder."""

    def write(text: str, name: str = "job.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip("\n"))
        return path

    return write


@pytest.fixture
def box_obj(tmp_path: Path) -> Path:
    """A unit box as OBJ in the temp folder."""
    import trimesh

    path = tmp_path / "box.obj"
    trimesh.creation.box().export(path)
    return path


def shared_mesh(name: str) -> Path:
    """A mesh from ../shared/meshes, or skip the test when it is not there."""
    path = SHARED_MESHES / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


def read_normals(path: Path):
    """A normal map's unit vectors (H, W, 3) and file info, decoded by the file's own
    `texbake:normal_encoding` (n*0.5+0.5 or raw); background texels (stored 0) stay 0. A coverage alpha
    (`texbake:alpha`) is left out."""
    from texbake.io.images import read_image

    stored, info = read_image(path)
    if info.metadata.get("texbake:alpha") == "coverage":
        stored = stored[..., :3]
    if info.metadata.get("texbake:normal_encoding", "raw") == "raw":
        return stored, info
    covered = stored[..., :3].any(axis=-1, keepdims=True)
    return (stored * 2 - 1) * covered, info


def ktx_validate(path: Path, gltf_basisu: bool = False) -> str | None:
    """KTX-Software's `ktx validate` (with `-g`: KHR_texture_basisu's rules) on a file: None when it is
    valid, else the report. Skips the test where no `ktx` is installed (`$TEXBAKE_KTX` or on PATH; build
    it from KhronosGroup/KTX-Software with -DKTX_FEATURE_TOOLS=ON)."""
    import os
    import shutil
    import subprocess

    ktx = os.environ.get("TEXBAKE_KTX") or shutil.which("ktx")
    if ktx is None:
        pytest.skip("needs KTX-Software's ktx (TEXBAKE_KTX or PATH)")
    run = subprocess.run([ktx, "validate", *(["-g"] if gltf_basisu else []), str(path)], capture_output=True, text=True)
    return None if run.returncode == 0 else run.stdout + run.stderr


def job_config(write_config, maps: str, meshes: str, res: int = 16) -> Path:
    """A one-line-maps job with existing UVs, no margin and no output mesh, written by `write_config`."""
    return write_config(
        f"""
        version: 1
        meshes: {meshes}
        uv: {{mode: existing}}
        bake:
          resolution: {res}
          margin: 0
          maps: {maps}
          mesh_output: null
        """
    )


def bake_cli(config: Path, *args: str, ok: bool = True):
    """`texbake bake CONFIG -q ARGS` in process (click's runner); with `ok`, assert it succeeded."""
    from click.testing import CliRunner

    from texbake.cli.main import cli

    result = CliRunner().invoke(cli, ["bake", str(config), "-q", *args])
    if ok:
        assert result.exit_code == 0, result.output
    return result


BOX_JOB = """
version: 1
meshes: [{{path: box.obj}}]
uv: {{mode: unwrap}}
textures:
  holes: {{type: checker, scale: [4, 4], colors: [0.0, 1.0]}}
  wood: {{type: wood}}
  glow: {{type: mix, a: [0.5, 0.25, 0.0], b: [0.5, 0.25, 0.0]}}
bake:
{bake}
"""


def box_job(folder: Path, bake: str) -> Path:
    """A job baking trimesh's unit box (unwrapped) with the textures `holes` (a checker of 0 and 1), `wood`
    and `glow` (a constant orange): `bake` is the bake mapping's text, indented two spaces."""
    import trimesh

    trimesh.creation.box().export(folder / "box.obj")
    config = folder / "job.yaml"
    config.write_text(BOX_JOB.format(bake=bake))
    return config


TOOLS = ROOT / "tools"


def gltf_validator() -> list[str] | None:
    """The command that runs the Khronos glTF-Validator over files, or None without Node.js and tools/."""
    import shutil

    node = shutil.which("node")
    if node is None or not (TOOLS / "node_modules" / "gltf-validator").is_dir():
        return None
    return [node, str(TOOLS / "validate_gltf.mjs")]


def validate_gltf(paths: list[Path]) -> list[dict]:
    """The validator's report of each file (errors, warnings, infos, messages); skips without it."""
    import json
    import subprocess

    command = gltf_validator()
    if command is None:
        pytest.skip("needs Node.js and `npm ci --prefix tools` (the Khronos glTF-Validator)")
    run = subprocess.run([*command, *map(str, paths)], capture_output=True, text=True, check=True, timeout=300)
    return [json.loads(line) for line in run.stdout.splitlines()]


def render_in_browser(folder: Path, query: str, timeout: float = 240.0):
    """(H, W, 3) uint8 three.js render of tools/three_render.html in headless Chromium (WebGL through
    SwiftShader), files named by `query` relative to `folder`; skips without Chromium or tools/."""
    import base64
    import http.server
    import io
    import re
    import shutil
    import subprocess
    import threading
    from functools import partial

    import numpy as np
    from PIL import Image

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    three = TOOLS / "node_modules" / "three"
    if chromium is None or not three.is_dir():
        pytest.skip("needs Debian's chromium and `npm ci --prefix tools` (three.js)")
    if not (folder / "three").exists():
        (folder / "three").symlink_to(three, target_is_directory=True)
    shutil.copy(TOOLS / "three_render.html", folder / "three_render.html")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args: object) -> None:
            pass

    handler = partial(Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_port}/three_render.html?{query}"
    try:
        # The page writes its PNG (or ERROR and the exception) into #out; a machine under load can dump the
        # page before it has: that is tried once more, with twice the time.
        for budget in (120_000, 240_000):
            run = subprocess.run(
                [
                    chromium,
                    "--headless=new",
                    "--no-sandbox",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--disable-gpu-sandbox",
                    f"--user-data-dir={folder / '.chromium'}",
                    f"--virtual-time-budget={budget}",
                    "--dump-dom",
                    url,
                ],
                capture_output=True,
                text=True,
                timeout=timeout,
            )
            shown = re.search(r'<pre id="out">(.*?)</pre>', run.stdout, re.S)
            if shown is None or shown.group(1) != "PENDING":
                break
    finally:
        server.shutdown()
    found = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", run.stdout)
    if found is None:
        what = shown.group(1)[:400] if shown is not None else run.stdout[-400:] + run.stderr[-400:]
        raise AssertionError(f"three.js did not render: {what}")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(found.group(1)))).convert("RGB"))


def blender_command() -> list[str] | None:
    """How to run a Blender script: a Python with the bpy module (TEXBAKE_BLENDER_PYTHON; PyPI's bpy), or
    the blender binary; None without either."""
    import os
    import shutil

    python = os.environ.get("TEXBAKE_BLENDER_PYTHON")
    if python:
        return [python]
    return ["blender", "-b", "--python"] if shutil.which("blender") else None
