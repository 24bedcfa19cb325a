"""A real consumer renders texbake's files: three.js in headless Chromium (WebGL through SwiftShader) draws
a baked GLB under texbake's cube map, against three.js's own reading of the source lat-long and against
Blender's Cycles rendering the same GLB under the same sky (glTF importer, equirectangular world)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import ROOT, blender_command, render_in_browser, shared_mesh

from texbake.cli.main import cli
from texbake.envmap.image import from_function
from texbake.io.images import write_image
from texbake.io.usd import usd_available

pytestmark = [pytest.mark.slow, pytest.mark.external]

VIEW = "0.9,0.05,0.45"  # toward the camera, glTF frame: the cow's side, a marker of the sky in view


def _sky(d: np.ndarray) -> np.ndarray:
    """(N, 3) a sky whose orientation shows: a warm light toward +X and up, a red patch toward +Z, a green
    one toward -X, a blue zenith and a checkered ground."""
    up = d[:, 1:2]
    horizon, zenith = np.array([0.85, 0.9, 1.0]), np.array([0.1, 0.25, 0.8])
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(up, 0, 1))
    az, el = np.arctan2(d[:, 0], d[:, 2]), np.arcsin(np.clip(-d[:, 1], 0, 1))
    check = ((np.floor(az / (np.pi / 8)) + np.floor(el / (np.pi / 8))) % 2)[:, None]
    out = np.where(up >= 0, sky, np.where(check > 0, [0.35, 0.25, 0.15], [0.15, 0.12, 0.10]))
    light = np.array([0.6, 0.6, 0.2]) / np.linalg.norm([0.6, 0.6, 0.2])
    out = out + 3.0 * np.exp((d @ light - 1) * 30)[:, None] * [1.0, 0.8, 0.5]
    out = out + 1.5 * (d @ np.array([0, 0.2, 0.98]) > 0.95)[:, None] * [1.0, 0.0, 0.0]
    return out + 1.5 * (d @ np.array([-0.98, 0.2, 0]) > 0.95)[:, None] * [0.0, 1.0, 0.0]


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """A folder with sky.exr (lat-long, glTF's orientation), texbake's cube of it for three.js (and one read
    in OIIO's orientation, a quarter turn off), and a GLB of spot baked with albedo, normal and ORM."""
    folder = tmp_path_factory.mktemp("browser")
    write_image(
        folder / "sky.exr", from_function("latlong", 256, _sky).convert("latlong", 128).faces[0], pixel_type="half"
    )
    run = CliRunner()
    for name, extra in (("cube", []), ("turned", ["--in-latlong", "oiio"])):
        r = run.invoke(
            cli,
            [
                "envmap",
                "convert",
                str(folder / "sky.exr"),
                "--to",
                "cube",
                "--size",
                "128",
                "--convention",
                "threejs",
                "-o",
                str(folder / f"{name}_{{face}}.exr"),
                *extra,
            ],
        )
        assert r.exit_code == 0, r.output
    formats = "[glb, usdz]" if usd_available() else "[glb]"  # USD needs the usd extra
    (folder / "job.yaml").write_text(
        f"""
version: 1
meshes: [{{name: spot, path: {shared_mesh("spot.obj")}}}]
uv: {{mode: existing}}
textures:
  photo: {{type: image, path: {shared_mesh("spot_texture.png")}}}
  grain: {{type: fbm, octaves: 4, coords: position, transform: {{scale: 20}}}}
bake:
  resolution: 256
  maps:
    - {{type: albedo, texture: photo, output: "out/{{mesh}}_albedo.png"}}
    - {{type: normal, space: tangent, bump: grain, strength: 0.1, output: "out/{{mesh}}_normal.png"}}
  pack:
    - {{preset: gltf_orm, roughness: 0.6, metallic: 0.0, output: "out/{{mesh}}_orm.png"}}
  mesh_formats: {formats}
"""
    )
    r = run.invoke(cli, ["bake", str(folder / "job.yaml"), "-q", "--no-cache"])
    assert r.exit_code == 0, r.output
    return folder


def _query(env: str) -> str:
    return f"{env}&glb=out/spot_baked.glb&view={VIEW}&size=256"


def test_three_js_draws_texbakes_cube_as_it_draws_the_source(scene):
    """texbake's cube (three.js's convention) in three.js: background and lit GLB equal three.js's own
    lat-long render of the source within 1/255 on average; the cube read a quarter turn off does not."""
    own = render_in_browser(scene, _query("equirect=sky.exr")).astype(np.float64)
    ours = render_in_browser(scene, _query("cube=cube_{face}.exr")).astype(np.float64)
    turned = render_in_browser(scene, _query("cube=turned_{face}.exr")).astype(np.float64)
    diff = np.abs(own - ours)
    assert diff.mean() < 1.0 and np.percentile(diff, 99.9) < 12, (diff.mean(), np.percentile(diff, 99.9))
    assert np.percentile(np.abs(own - turned), 99) > 40  # the markers moved: the test can fail


@pytest.mark.skipif(not usd_available(), reason="the usd extra (usd-core) is not installed")
def test_three_js_draws_the_usdz_as_it_draws_the_glb_of_the_same_bake(scene):
    """three.js's USD reader (UsdPreviewSurface as its standard material) draws the USDZ within 1.2/255 on
    average of the GLB (measured 0.68: three.js derives the USD's tangents from the UVs, the GLB has
    them); the normal map's green read flipped (scale/bias of a DirectX map) is off by more than 1.8
    (measured 2.1): the test can fail."""
    glb = render_in_browser(scene, _query("equirect=sky.exr")).astype(np.float64)
    usdz = render_in_browser(
        scene, _query("equirect=sky.exr").replace("glb=out/spot_baked.glb", "usd=out/spot_baked.usdz")
    )
    assert np.abs(glb - usdz).mean() < 1.2, np.abs(glb - usdz).mean()
    # The same stage with the normal texture's green scale and bias flipped, as text beside its maps.
    import zipfile

    with zipfile.ZipFile(scene / "out" / "spot_baked.usdz") as z:
        z.extractall(scene / "flipped")
    from pxr import Gf, Usd, UsdShade

    stage = Usd.Stage.Open(str(scene / "flipped" / "spot_baked.usdc"))
    node = UsdShade.Shader(stage.GetPrimAtPath("/spot/materials/spot_mat/spot_normal"))
    node.GetInput("scale").Set(Gf.Vec4f(2, -2, 2, 1))
    node.GetInput("bias").Set(Gf.Vec4f(-1, 1, -1, 0))
    stage.GetRootLayer().Export(str(scene / "flipped" / "flipped.usda"))
    flipped = render_in_browser(
        scene, _query("equirect=sky.exr").replace("glb=out/spot_baked.glb", "usd=flipped/flipped.usda")
    )
    assert np.abs(glb - flipped).mean() > 1.8, np.abs(glb - flipped).mean()


def test_three_js_draws_texture_sets_as_the_one_material_they_split(scene):
    """spot split into two materials (head and body: the side of z = 0.1 its faces lie on, both in view) and
    baked as two texture sets:
    three.js draws the GLB's two primitives, each reading its own set's maps, within 1/255 on average of
    the one-material GLB (measured 0.018: they differ only along the split, where a texel's filter reaches
    the other set's margin); with the primitives' materials swapped, by more than 3 (measured 13.0): the
    test can fail."""
    from texbake.io.meshes import _join_glb, _split_glb

    lines = shared_mesh("spot.obj").read_text().splitlines()
    z = [float(line.split()[3]) for line in lines if line.startswith("v ")]
    split, current = [], None
    for line in lines:
        if line.startswith("f "):
            side = "head" if z[int(line.split()[1].split("/")[0]) - 1] > 0.1 else "body"
            if side != current:
                split.append(f"usemtl {side}")
                current = side
        split.append(line)
    (scene / "spot2.obj").write_text("\n".join(split) + "\n")
    job = (scene / "job.yaml").read_text().replace(shared_mesh("spot.obj").as_posix(), "spot2.obj")
    job = job.replace('"out/{mesh}_', '"sets/{mesh}_{material}_').replace("[glb, usdz]", "[glb]")
    job = job.replace("  maps:", "  texture_sets: material\n  maps:", 1)
    (scene / "sets.yaml").write_text(job)
    r = CliRunner().invoke(cli, ["bake", str(scene / "sets.yaml"), "-q", "--no-cache"])
    assert r.exit_code == 0, r.output
    doc, binary = _split_glb((scene / "sets" / "spot_baked.glb").read_bytes())
    assert doc["meshes"][0]["primitives"][0]["material"] == 0 and len(doc["materials"]) == 2
    for primitive in doc["meshes"][0]["primitives"]:
        primitive["material"] = 1 - primitive["material"]
    (scene / "sets" / "swapped.glb").write_bytes(_join_glb(doc, binary))
    query = _query("equirect=sky.exr")
    one = render_in_browser(scene, query).astype(np.float64)
    sets = render_in_browser(scene, query.replace("out/spot_baked", "sets/spot_baked")).astype(np.float64)
    swapped = render_in_browser(scene, query.replace("out/spot_baked", "sets/swapped")).astype(np.float64)
    assert np.abs(one - sets).mean() < 1.0, np.abs(one - sets).mean()
    assert np.abs(one - swapped).mean() > 3.0, np.abs(one - swapped).mean()


@pytest.mark.skipif(
    blender_command() is None,
    reason="Blender is not installed (apt install blender, or pip install "
    "bpy into a Python 3.11 named by TEXBAKE_BLENDER_PYTHON)",
)
def test_three_js_render_of_the_glb_matches_blender_cycles(scene):
    """The GLB under texbake's cube in three.js against Cycles (64 paths a pixel) under the source sky:
    the background within 2/255 on average (measured 0.6), the object within 14/255 (measured 11.6) (Cycles traces the cow's
    self-shadowing, three.js's image-based light does not)."""
    from PIL import Image

    ours = render_in_browser(scene, _query("cube=cube_{face}.exr")).astype(np.float64)
    script = ROOT / "tools" / "blender_render.py"
    subprocess.run(
        [
            *(blender_command() or []),
            str(script),
            "--",
            str(scene / "out" / "spot_baked.glb"),
            str(scene / "sky.exr"),
            str(scene / "cycles.png"),
            f"--view={VIEW}",
            "--size",
            "256",
            "--samples",
            "64",
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    cycles = np.asarray(Image.open(scene / "cycles.png").convert("RGB"), np.float64)
    empty = render_in_browser(scene, _query("cube=cube_{face}.exr") + "&hide=1").astype(np.float64)
    # The object's pixels: where three.js's render differs from the same view without the GLB.
    cow = np.abs(ours - empty).max(axis=2) > 3
    assert 0.1 < cow.mean() < 0.6
    diff = np.abs(ours - cycles).mean(axis=2)
    assert diff[~cow].mean() < 2.0, diff[~cow].mean()
    assert diff[cow].mean() < 14.0, diff[cow].mean()  # measured 11.6: three.js 7% brighter on the cow
