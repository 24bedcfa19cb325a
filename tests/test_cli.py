"""End-to-end CLI runs: exit codes, messages, and the files they write, read back."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import read_normals

from texbake.cli.main import cli
from texbake.io.color import convert
from texbake.io.images import read_image
from texbake.io.meshes import load_mesh

ROOT = Path(__file__).resolve().parents[1]
QUICKSTART = ROOT / "examples" / "quickstart"


def run(*args: str) -> subprocess.CompletedProcess:
    """texbake in a real child process (real exit codes, signals, stderr)."""
    return subprocess.run([sys.executable, "-P", "-m", "texbake", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory):
    """The quickstart baked once into a temp folder: (folder, JSON summary)."""
    out = tmp_path_factory.mktemp("quickstart")
    result = CliRunner().invoke(cli, ["bake", str(QUICKSTART / "quickstart.yaml"), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


@pytest.mark.slow
def test_quickstart_summary(quickstart):
    out, summary = quickstart
    (mesh,) = summary["meshes"]
    assert mesh["name"] == "crate" and mesh["faces"] == 12 and mesh["uv_method"] == "xatlas"
    assert mesh["overlap_texels"] == 0 and 0.3 < mesh["coverage"] < 0.9
    assert mesh["charts"] == mesh["layout"]["charts"]  # one chart count everywhere
    kinds = [o["kind"] for o in mesh["outputs"]]
    assert kinds == ["albedo", "albedo", "normal", "position", "mesh:obj", "mesh:glb"]
    for o in mesh["outputs"]:
        assert Path(o["path"]).is_file() and Path(o["path"]).parent.parent == out
    assert set(mesh["seconds"]) >= {"load", "uv", "rasterize", "albedo", "normal", "write", "mesh"}


@pytest.mark.slow
def test_quickstart_checker_is_srgb_encoded_and_padded(quickstart):
    out, summary = quickstart
    albedo, info = read_image(out / "out" / "crate_albedo.png")
    assert (info.width, info.height, info.channels, info.pixel_type) == (1024, 1024, 3, "uint8")
    assert len(info.metadata["texbake:settings_hash"]) == 64
    # The two linear checker colors, encoded to sRGB by OCIO and quantized.
    expect = np.round(convert(np.array([[0.1] * 3, [0.9] * 3], np.float32), "lin_rec709", "srgb_texture") * 255)
    assert expect[:, 0].tolist() == [89.0, 243.0]
    values = {tuple(v) for v in np.round(albedo.reshape(-1, 3) * 255).astype(int)}
    assert values == {(89, 89, 89), (243, 243, 243), (0, 0, 0)}
    covered = (albedo.sum(axis=2) > 0).mean()
    assert covered > summary["meshes"][0]["coverage"] + 0.01  # the margin grew the charts


def test_quickstart_normals_and_positions(quickstart):
    out, _ = quickstart
    normal, info = read_normals(out / "out" / "crate_normal.exr")
    assert info.pixel_type == "half" and info.colorspace in ("Raw", "data")  # a data map
    assert info.metadata["texbake:normal_encoding"] == "n*0.5+0.5"  # float files too, as Blender bakes them
    # A fourth channel holds the charts' coverage: 1 on the faces, 0 in the margin the normals are padded into.
    alpha = read_image(out / "out" / "crate_normal.exr")[0][..., 3]
    assert info.channels == 4 and info.metadata["texbake:alpha"] == "coverage" and set(np.unique(alpha)) == {0.0, 1.0}
    inside = alpha == 1
    assert np.allclose(np.linalg.norm(normal[inside], axis=1), 1, atol=2e-3)
    margin = ~inside & (np.abs(normal).sum(axis=2) > 0)
    assert margin.mean() > 0.01  # padded texels carry normals but no coverage
    n = normal.reshape(-1, 3)
    n = n[np.abs(n).sum(axis=1) > 0]
    # A flat-shaded box: every texel holds one of the six axis directions.
    assert np.allclose(np.abs(n).max(axis=1), 1, atol=1e-3) and np.allclose(np.abs(n).sum(axis=1), 1, atol=1e-3)
    assert {tuple(np.round(v).astype(int)) for v in n[::50]} == {
        (1, 0, 0),
        (-1, 0, 0),
        (0, 1, 0),
        (0, -1, 0),
        (0, 0, 1),
        (0, 0, -1),
    }
    position, info = read_image(out / "out" / "crate_position.exr")
    assert info.pixel_type == "float"
    p = position.reshape(-1, 3)
    p = p[np.abs(p).sum(axis=1) > 0]
    assert np.abs(p).max() <= 0.5 + 1e-6 and np.isclose(np.abs(p).max(axis=1), 0.5, atol=1e-5).all()


def test_quickstart_mesh_outputs(quickstart):
    out, _ = quickstart
    obj = trimesh.load(out / "out" / "crate_baked.obj", process=False)
    src = load_mesh(QUICKSTART / "crate.obj")  # quad k of the file is triangles 2k, 2k + 1
    assert len(obj.faces) == 12
    # Face i of the output is face i of the input (same corner positions).
    np.testing.assert_allclose(obj.vertices[obj.faces], src.positions[src.faces], atol=1e-7)
    assert "map_Kd crate_albedo.png" in (out / "out" / "crate_baked.mtl").read_text()
    assert obj.visual.uv.min() >= 0 and obj.visual.uv.max() <= 1
    glb = trimesh.load(out / "out" / "crate_baked.glb", force="mesh")
    assert len(glb.faces) == 12
    assert glb.visual.material.baseColorTexture.size == (1024, 1024)


@pytest.mark.slow
def test_bake_is_deterministic(tmp_path, quickstart):
    out, _ = quickstart
    args = ["bake", str(QUICKSTART / "quickstart.yaml"), "--out", str(tmp_path), "-q", "--no-cache"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0 and result.output == ""
    for name in (
        "crate_albedo.png",
        "crate_wood.png",
        "crate_normal.exr",
        "crate_position.exr",
        "crate_baked.obj",
        "crate_baked.glb",
    ):
        a = hashlib.sha256((out / "out" / name).read_bytes()).hexdigest()
        b = hashlib.sha256((tmp_path / "out" / name).read_bytes()).hexdigest()
        assert a == b, name


def test_v_zero_is_the_bottom_row(tmp_path, write_config):
    # A plane whose UVs are its x, y: the position map's top row holds y = 1.
    (tmp_path / "plane.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    config = write_config(
        """
        version: 1
        meshes: [{path: plane.obj}]
        uv: {mode: existing}
        bake:
          resolution: [8, 4]
          maps: [{type: position, output: pos.exr, pixel_type: float}]
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    pos, _ = read_image(tmp_path / "pos.exr")
    np.testing.assert_allclose(pos[:, :, 1], np.repeat(1 - (np.arange(4)[:, None] + 0.5) / 4, 8, axis=1), atol=1e-6)
    np.testing.assert_allclose(pos[:, :, 0], np.repeat((np.arange(8)[None, :] + 0.5) / 8, 4, axis=0), atol=1e-6)


def test_config_error_is_one_line_exit_2():
    proc = run("bake", str(ROOT / "tests" / "data" / "typo.yaml"))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "typo.yaml:8:3: bake.margn: unknown key 'margn'; did you mean 'margin'?" in proc.stderr


def test_debug_shows_a_traceback():
    proc = run("--debug", "validate", str(ROOT / "tests" / "data" / "typo.yaml"))
    assert proc.returncode != 0 and "Traceback" in proc.stderr


@pytest.mark.slow
def test_failed_job_exit_1_and_writes_nothing(tmp_path, write_config):
    trimesh.creation.box().export(tmp_path / "good.obj")
    (tmp_path / "broken.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\n")
    config = write_config(
        """
        version: 1
        meshes: [{path: good.obj}, {path: broken.ply}]
        bake:
          resolution: 64
          maps: [{type: normal, output: "out/{mesh}_n.png"}]
        """
    )
    proc = run("bake", str(config))
    assert proc.returncode == 1, proc.stderr
    assert "broken.ply" in proc.stderr and proc.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def test_memory_estimate_refuses_before_work(tmp_path, write_config, monkeypatch):
    trimesh.creation.box().export(tmp_path / "box.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: box.obj}]
        bake:
          resolution: 16384
          maps: [{type: normal, output: n.exr}]
        """
    )
    import texbake.pipeline.budget as budget

    monkeypatch.setattr(budget, "available_memory", lambda: 8 << 30)
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert (
        "bake.resolution: 16384x16384 (supersample 1) needs about 30.0 GiB, this process may use 8.0 GiB"
        in result.output
    )


def test_validate_and_schema():
    result = CliRunner().invoke(cli, ["validate", str(QUICKSTART / "quickstart.yaml")])
    assert result.exit_code == 0 and "valid (1 meshes, 4 maps, 1024x1024)" in result.output
    schema = json.loads(CliRunner().invoke(cli, ["schema"]).output)
    assert schema["required"] == ["version", "meshes", "bake"]
    maps = schema["$defs"]["BakeSpec"]["properties"]["maps"]["items"]["discriminator"]["mapping"]
    from texbake.bake.maps import MAP_KINDS

    assert set(maps) == set(MAP_KINDS)  # an editor completes exactly the types texbake bakes
    assert maps["ao"] == "#/$defs/AOMap" and "samples" in schema["$defs"]["AOMap"]["properties"]


def test_info_on_a_mesh_and_an_image(quickstart):
    out, _ = quickstart
    result = CliRunner().invoke(cli, ["info", str(QUICKSTART / "crate.obj"), "--json"])
    facts = json.loads(result.output)
    assert facts["faces"] == 12 and facts["watertight"] is True and facts["uv_sets"] == []
    result = CliRunner().invoke(cli, ["info", str(out / "out" / "crate_albedo.png")])
    assert result.exit_code == 0
    assert (
        "width: 1024" in result.output
        and "pixel_type: uint8" in result.output
        and "texbake:settings_hash" in result.output
    )


def test_info_on_a_bad_file_exit_1(tmp_path):
    bad = tmp_path / "x.png"
    bad.write_text("nope")
    proc = run("info", str(bad))
    assert proc.returncode == 1 and "x.png" in proc.stderr and "Traceback" not in proc.stderr


def test_cli_start_imports_no_heavy_library():
    code = "import sys, texbake.cli.main; print([m for m in ('numpy', 'OpenImageIO', 'trimesh', 'numba', 'PyOpenColorIO', 'rich') if m in sys.modules])"
    proc = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "[]"


def test_loading_a_config_compiles_nothing():
    """Loading and checking a job (what `validate` does first) imports the variant modules but not numba:
    its kernels are for the work."""
    config = ROOT / "examples" / "quickstart" / "quickstart.yaml"
    code = f"import sys; from texbake.config.loader import load_job; load_job({str(config)!r}); print('numba' in sys.modules)"
    proc = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "False", proc.stderr


def test_version():
    from texbake import __version__

    proc = run("--version")
    assert proc.returncode == 0 and __version__ in proc.stdout


@pytest.mark.slow
def test_several_meshes_in_one_job(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: box}, {primitive: torus, name: ring}]
        textures: {grid: {type: checker}}
        bake:
          resolution: 128
          maps:
            - {type: albedo, texture: grid, output: "{mesh}/{type}_{width}.png"}
          mesh_formats: [obj]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    names = [m["name"] for m in json.loads(result.stdout)["meshes"]]
    assert names == ["box", "ring"]
    for name in names:
        assert read_image(tmp_path / name / "albedo_128.png")[1].width == 128
        assert (tmp_path / name / f"{name}_baked.obj").is_file()
    assert not list(tmp_path.glob("*/*.glb"))


def test_second_uv_set_keeps_the_input_uvs(tmp_path, write_config):
    import struct

    (tmp_path / "plane.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 0.5 0\nvt 0.5 0.5\nvt 0 0.5\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    config = write_config(
        """
        version: 1
        meshes: [{path: plane.obj}]
        textures: {grid: {type: checker}}
        bake:
          resolution: 64
          maps: [{type: albedo, texture: grid, output: a.png}]
          mesh_formats: [glb]
          second_uv_set: true
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    glb = (tmp_path / "plane_baked.glb").read_bytes()
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    assert {"TEXCOORD_0", "TEXCOORD_1"} <= set(attrs)
    assert doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] == 1
    mesh = trimesh.load(tmp_path / "plane_baked.glb", force="mesh")
    np.testing.assert_allclose(mesh.visual.uv.max(axis=0), [0.5, 0.5], atol=1e-6)  # the input set is TEXCOORD_0


@pytest.mark.slow
def test_unwritable_output_is_refused_before_work(tmp_path, write_config):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    config = write_config(
        f"""
        version: 1
        meshes: [{{primitive: box}}]
        bake:
          resolution: 16
          maps: [{{type: normal, output: "{blocker}/n.png"}}]
        """
    )
    for command in ("validate", "bake"):
        proc = run(command, str(config), "--allow-outside")
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert f"bake.maps[0].output: {blocker}/n.png: {blocker} is a file, not a folder" in proc.stderr


@pytest.mark.slow
def test_bad_option_values_are_usage_errors(tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text("type: checker\n")
    proc = run("texture", "render", str(spec), "-o", str(tmp_path / "c.png"), "--size", "0")
    assert proc.returncode == 2 and "--size" in proc.stderr and "Traceback" not in proc.stderr
