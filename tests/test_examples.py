"""Every example config bakes as shipped, at a small size, through the real CLI; its outputs are read back.

Each example folder is copied to a temporary folder (its own scripts make the meshes it needs there),
its config is shrunk (resolution 64, at most 16 samples, one bounce) and baked.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import gltf_validator, read_normals, validate_gltf

from texbake.io.images import read_image

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SHARED = ROOT.parent / "shared" / "meshes"


def shrink(config: Path, resolution: int = 64) -> None:
    """Rewrite a copied config to bake small and fast (same maps, same outputs)."""
    data = yaml.safe_load(config.read_text())
    data["bake"]["resolution"] = resolution
    data["bake"]["margin"] = min(data["bake"].get("margin", 8), 2)
    for step in data["bake"].get("envmaps", []) + data["bake"].get("probes", []):
        step["size"] = min(step.get("size", 256), 16)
        step["ggx_samples"] = min(step.get("ggx_samples", 1024), 16)
        step["samples"] = min(step.get("samples", 64), 2)
        step["bounces"] = min(step.get("bounces", 2), 1)
    for step in data["bake"].get("envmaps", []):
        del step["samples"], step["bounces"]
    for imp in data["bake"].get("impostors", []):
        imp["frame_size"] = min(imp.get("frame_size", 256), 32)
        imp["frames"] = min(imp.get("frames", 12), 4)
        imp["ao_samples"] = min(imp.get("ao_samples", 32), 4)
    for m in data["bake"].get("maps", []):
        if "samples" in m:
            m["samples"] = min(m["samples"], 16)
        if "bounces" in m:
            m["bounces"] = min(m["bounces"], 1)
    config.write_text(yaml.safe_dump(data, sort_keys=False))


def bake(config: Path, *args: str) -> dict:
    """`texbake bake --json`, in a child process; the summary."""
    proc = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "bake", str(config), "--json", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    # Every GLB an example writes passes the Khronos glTF-Validator, where it is installed (tools/).
    glbs = [Path(o["path"]) for m in summary["meshes"] for o in m["outputs"] if o["kind"] == "mesh:glb"]
    glbs += [Path(f) for i in summary.get("impostors", []) for f in i.get("files", []) if f.endswith(".glb")]
    if glbs and gltf_validator() is not None:
        reports = validate_gltf(glbs)
        assert [(r["errors"], r["warnings"], r["messages"]) for r in reports] == [(0, 0, [])] * len(glbs), reports
    return summary


def copy_example(name: str, tmp_path: Path) -> Path:
    folder = tmp_path / name
    shutil.copytree(EXAMPLES / name, folder, ignore=shutil.ignore_patterns("out"))
    return folder


def maps_of(summary: dict) -> dict[str, tuple[np.ndarray, str]]:
    """{file name: (pixels, kind)} of every image the job wrote, read back, all finite."""
    found = {}
    for mesh in summary["meshes"]:
        for o in mesh["outputs"]:
            path = Path(o["path"])
            assert path.is_file(), path
            if o["kind"].startswith("mesh:"):
                continue
            pixels, _ = read_image(path)
            assert pixels.shape == (o["height"], o["width"], o["channels"]) and np.isfinite(pixels).all(), path
            found[path.name] = (pixels, o["kind"])
    return found


@pytest.mark.slow
def test_quickstart(tmp_path):
    folder = copy_example("quickstart", tmp_path)
    shrink(folder / "quickstart.yaml")
    images = maps_of(bake(folder / "quickstart.yaml"))
    assert set(images) == {"crate_albedo.png", "crate_wood.png", "crate_normal.exr", "crate_position.exr"}
    normal = read_normals(folder / "out" / "crate_normal.exr")[0]
    covered = np.linalg.norm(normal, axis=2) > 0.5
    assert covered.mean() > 0.3
    # A box: every covered texel's normal is an axis (the crate keeps its hard edges).
    assert (np.abs(normal[covered]).max(axis=1) > 0.99).mean() > 0.95


@pytest.mark.slow
def test_cornell(tmp_path):
    folder = copy_example("cornell", tmp_path)
    shrink(folder / "cornell.yaml")
    summary = bake(folder / "cornell.yaml")
    images = maps_of(summary)
    assert len(summary["meshes"]) == 7
    floor = images["floor_irradiance.exr"][0]
    lit = floor[np.linalg.norm(floor, axis=2) > 0]
    assert lit.size and (lit >= 0).all() and lit.mean() > 0.1  # the ceiling light reaches the floor
    red_wall = images["red_irradiance.exr"][0]
    assert red_wall.max() > 0


@pytest.mark.slow
def test_envmap(tmp_path):
    """The sky is made by its script, converted to a cross with its filters, and a probe of the ball scene."""
    import OpenImageIO as oiio

    folder = copy_example("envmap", tmp_path)
    subprocess.run(
        [sys.executable, str(folder / "make_sky.py"), "--size", "64"], check=True, capture_output=True, timeout=300
    )
    shrink(folder / "envmap.yaml")
    summary = bake(folder / "envmap.yaml")
    files = {Path(f).name for step in summary["environments"] for f in step["files"]}
    assert files == {
        "sky_cube.exr",
        "sky_cube_irradiance.exr",
        "sky_cube_sh9.json",
        "sky_cube_ggx.exr",
        "probe.exr",
        "probe_irradiance.exr",
        "probe_sh9.json",
    }
    cross, _ = read_image(folder / "out" / "sky_cube.exr")
    assert cross.shape == (48, 64, 3) and np.isfinite(cross).all()
    # The probe sees the red ball toward -X (the ball sits at the origin, the probe at x = 1.2): the middle
    # of the -X face (column 0, row 1 of the cross) is red.
    probe, _ = read_image(folder / "out" / "probe.exr")
    minus_x = probe[22:26, 6:10].reshape(-1, 3).mean(0)
    assert minus_x[0] > 1.5 * minus_x[2]
    inp = oiio.ImageInput.open(str(folder / "out" / "sky_cube_ggx.exr"))
    assert inp.seek_subimage(0, 4) and inp.spec().width == 4
    inp.close()


@pytest.mark.slow
def test_impostor(tmp_path):
    """The bunny's octahedral and hemi-octahedral impostors and its billboard: atlases, JSON and GLB."""
    import trimesh
    from PIL import Image

    high = SHARED / "stanford-bunny.obj"
    if not high.is_file():
        pytest.skip(f"{high} not present")
    folder = copy_example("impostor", tmp_path)
    data = yaml.safe_load((folder / "impostor.yaml").read_text())
    data["meshes"][0]["path"] = str(high)
    (folder / "impostor.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    shrink(folder / "impostor.yaml")
    summary = bake(folder / "impostor.yaml")
    names = {Path(f).name for step in summary["impostors"] for f in step["files"]}
    assert names == {
        "bunny_octahedral_albedo.png",
        "bunny_octahedral_normal.png",
        "bunny_octahedral_impostor.json",
        "bunny_hemi_albedo.png",
        "bunny_hemi_normal.png",
        "bunny_hemi_ao.png",
        "bunny_hemi_impostor.json",
        "bunny_billboard_albedo.png",
        "bunny_billboard_normal.png",
        "bunny_billboard_impostor.json",
        "bunny_billboard.glb",
    }
    octa = np.asarray(Image.open(folder / "out" / "bunny_octahedral_albedo.png"))
    assert octa.shape == (128, 128, 4) and 0.05 < (octa[..., 3] > 0).mean() < 0.9
    meta = json.loads((folder / "out" / "bunny_hemi_impostor.json").read_text())
    assert all(f["direction"][1] >= 0 for f in meta["frames"])  # the upper hemisphere only
    glb = trimesh.load(folder / "out" / "bunny_billboard.glb")
    assert len(list(glb.geometry.values())[0].faces) == 18


@pytest.mark.slow
def test_multipart(tmp_path):
    folder = copy_example("multipart", tmp_path)
    subprocess.run([sys.executable, str(folder / "make_parts.py")], check=True, capture_output=True, timeout=300)
    shrink(folder / "chest.yaml")
    images = maps_of(bake(folder / "chest.yaml"))
    normal = images["chest_low_normal.png"][0]
    decoded = normal * 2 - 1
    covered = images["chest_low_parts.png"][0].max(axis=2) > 0
    # Tangent space: the high surface mostly follows the low one (z up), grooves tilt it.
    assert np.median(decoded[covered][:, 2]) > 0.9
    assert (decoded[covered][:, 2] < 0.99).mean() > 0.02  # the planks' grooves are there
    assert images["chest_low_ray_miss.png"][0][covered].mean() < 0.05


@pytest.mark.slow
def test_highpoly(tmp_path):
    pytest.importorskip("fast_simplification")
    high = SHARED / "stanford-bunny.obj"
    if not high.is_file():
        pytest.skip(f"{high} not present")
    folder = copy_example("highpoly", tmp_path)
    import trimesh

    # What make_low.py does, beside the copied config.
    low = trimesh.load(high, process=False, force="mesh").simplify_quadric_decimation(face_count=5000)
    low.export(folder / "bunny_low.obj")
    data = yaml.safe_load((folder / "highpoly.yaml").read_text())
    data["meshes"][0]["source"] = str(high)
    (folder / "highpoly.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    shrink(folder / "highpoly.yaml", resolution=256)
    images = maps_of(bake(folder / "highpoly.yaml"))
    miss = images["bunny_low_ray_miss.png"][0]
    ao = images["bunny_low_ao.png"][0]
    assert miss.mean() < 0.05 and 0.3 < ao.mean() < 1.0
    # `texbake preview`: the normal-mapped low bunny is closer to the high bunny than the plain low one.
    proc = subprocess.run(
        [
            sys.executable,
            "-P",
            "-m",
            "texbake",
            "preview",
            str(folder / "highpoly.yaml"),
            "-o",
            str(folder / "out" / "preview.png"),
            "--size",
            "128",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    rms = json.loads(proc.stdout)["rms"]
    assert len(rms) == 4 and all(r["normal_mapped_rms"] < r["plain_rms"] for r in rms), rms
    sheet, _ = read_image(folder / "out" / "preview.png")
    assert sheet.shape[1] > 3 * 128 and sheet.shape[2] == 3


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ao.yaml", "lightmap.yaml"])
def test_starting_point_configs_bake(tmp_path, name):
    """configs/ presets, copied beside a mesh with UVs (`model.obj`) as their README says, bake small."""
    import trimesh

    shutil.copy(ROOT / "configs" / name, tmp_path / name)
    box = trimesh.creation.box()
    box.unmerge_vertices()
    # Six sides side by side in the unit square: a layout of its own, for `mode: existing`.
    uv = np.zeros((len(box.vertices), 2))
    for face_pair in range(6):
        corners = box.faces[2 * face_pair : 2 * face_pair + 2].ravel()
        local = box.vertices[corners] @ np.linalg.svd(box.vertices[corners] - box.vertices[corners].mean(0))[2][:2].T
        local = (local - local.min(0)) / np.ptp(local, axis=0).max() * 0.3
        uv[corners] = local + [0.02 + 0.33 * (face_pair % 3), 0.02 + 0.5 * (face_pair // 3)]
    box.visual = trimesh.visual.TextureVisuals(uv=uv)
    box.export(tmp_path / "model.obj")
    shrink(tmp_path / name)
    images = maps_of(bake(tmp_path / name))
    assert images, "the preset wrote no map"
    for pixels, kind in images.values():
        if kind == "ao":
            assert 0.3 < pixels[pixels > 0].mean() <= 1.0  # an open box: mostly unoccluded


@pytest.mark.slow
def test_engine(tmp_path):
    """Engine-ready textures: KTX2 / DDS / TX maps and packs, and a GLB with the complete material."""
    import OpenImageIO as oiio

    from texbake.io.ktx2 import read_header

    folder = copy_example("engine", tmp_path)
    shrink(folder / "engine.yaml")
    summary = bake(folder / "engine.yaml")
    out = folder / "out"
    assert {Path(o["path"]).name for o in summary["meshes"][0]["outputs"]} >= {
        "ring_albedo.ktx2",
        "ring_albedo.dds",
        "ring_albedo.tx",
        "ring_normal.dds",
        "ring_orm.ktx2",
        "ring_mask.dds",
    }
    albedo = read_header((out / "ring_albedo.ktx2").read_bytes())
    assert (albedo.vk_format, albedo.transfer, albedo.levels, albedo.supercompression) == (0, 2, 7, 2)
    assert read_header((out / "ring_orm.ktx2").read_bytes()).transfer == 1  # data: linear
    assert oiio.ImageBuf(str(out / "ring_normal.dds")).nmiplevels == 7
    assert oiio.ImageBuf(str(out / "ring_mask.dds")).spec().nchannels == 4
    data = (out / "ring_baked.glb").read_bytes()
    material = json.loads(data[20 : 20 + int.from_bytes(data[12:16], "little")])["materials"][0]
    pbr = material["pbrMetallicRoughness"]
    assert material["occlusionTexture"]["index"] == pbr["metallicRoughnessTexture"]["index"]
    assert {"baseColorTexture", "metallicRoughnessTexture"} <= set(pbr) and "normalTexture" in material


@pytest.mark.slow
def test_lookdev(tmp_path):
    """The USD stage and package pass usdchecker's validators and read every map; the multi-layer EXR
    holds each layer under its Houdini/Nuke name."""
    pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
    import OpenImageIO as oiio

    from texbake.io.usd import checker_report

    folder = copy_example("lookdev", tmp_path)
    shrink(folder / "lookdev.yaml")
    summary = bake(folder / "lookdev.yaml")
    out = folder / "out"
    kinds = {o["kind"] for o in summary["meshes"][0]["outputs"]}
    assert {"mesh:usd", "mesh:usdz", "layers"} <= kinds
    for name in ("ring_baked.usda", "ring_baked.usdz"):
        assert checker_report(out / name) == [], name
    stage_text = (out / "ring_baked.usda").read_text()
    for texture in ("ring_albedo.png", "ring_normal.png", "ring_ao.png", "ring_orm.png"):
        assert f"@{texture}@" in stage_text
    if importlib.util.find_spec("MaterialX") is not None:
        import MaterialX as mx

        doc = mx.createDocument()
        mx.readFromXmlFile(doc, str(out / "ring_baked.mtlx"))
        library = mx.createDocument()
        mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), library)
        doc.importLibrary(library)
        assert doc.validate()[0]
        graph = doc.getNodeGraph("NG_M_ring")
        assert {n.getInput("file").getValueString() for n in graph.getNodes("image")} == {
            "ring_albedo.png",
            "ring_normal.png",
            "ring_ao.png",
            "ring_orm.png",
        }
    spec = oiio.ImageInput.open(str(out / "ring_layers.exr")).spec()
    assert sorted(spec.channelnames) == sorted(
        ["albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z", "ao.Y", "P.X", "P.Y", "P.Z"]
    )


@pytest.mark.slow
def test_udim(tmp_path):
    """Every map of the pillar is one image per tile of its UVs; the USD stage reads each set through its
    <UDIM> path and passes usdchecker's validators; OIIO's TextureSystem reads the position set back."""
    import OpenImageIO as oiio

    folder = copy_example("udim", tmp_path)
    shrink(folder / "pillar.yaml")
    summary = bake(folder / "pillar.yaml")
    mesh = summary["meshes"][0]
    assert mesh["tiles"] == [1001, 1002, 1011, 1012]
    names = {Path(o["path"]).name for o in mesh["outputs"]}
    for kind in ("albedo", "normal", "ao"):
        assert {f"pillar_{kind}.{t}.png" for t in mesh["tiles"]} <= names
    assert {f"pillar_layers.{t}.exr" for t in mesh["tiles"]} <= names
    # The top cap (tile 1011) at its center: the top of the shaft (y = 0.8) on its axis.
    ts = oiio.TextureSystem(False)
    udim = str(folder / "out" / "pillar_position.<UDIM>.exr")
    center = ts.texture(udim, oiio.TextureOpt(), 0.5, 1.5, 0, 0, 0, 0, 3)
    np.testing.assert_allclose(center, [0.0, 0.8, 0.0], atol=0.02)
    pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
    from pxr import Sdf, UsdUtils

    from texbake.io.usd import checker_report

    stage = folder / "out" / "pillar_baked.usda"
    # usdchecker's NormalMapTextureValidator resolves inputs:file with the plain resolver, which a <UDIM>
    # path never satisfies (OpenUSD pxr/usd/usdShade/validators.cpp, _NormalMapTextureValidator): that one
    # finding is expected for a UDIM normal map, nothing else.
    found = checker_report(stage)
    udim_normal = "NormalMapTextureValidator.InvalidFile"
    assert [m for _, m in found if udim_normal not in m] == []
    assert [m for _, m in found if udim_normal in m and "pillar_normal.<UDIM>.png" in m] and len(found) == 1
    _, assets, unresolved = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(str(stage)))
    assert unresolved == [] and len(assets) == 3 * 4  # albedo, normal and AO of each tile


@pytest.mark.slow
def test_sets(tmp_path):
    """The column's two materials bake a set each (the stone's over tiles 1001 and 1002), named by
    {material} and <UDIM>; OIIO's TextureSystem reads each set through <UDIM>; the USD stage binds each
    set's material to its faces and resolves every tile."""
    import OpenImageIO as oiio

    folder = copy_example("sets", tmp_path)
    shrink(folder / "plinth.yaml")
    summary = bake(folder / "plinth.yaml")
    mesh = summary["meshes"][0]
    assert mesh["texture_sets"] == ["stone", "bronze"] and mesh["tiles"] == [1001, 1002]
    names = {Path(o["path"]).name for o in mesh["outputs"]}
    for kind in ("albedo", "normal", "ao"):
        assert {
            f"plinth_stone_{kind}.1001.png",
            f"plinth_stone_{kind}.1002.png",
            f"plinth_bronze_{kind}.1001.png",
        } <= names
    assert not any(n.startswith("plinth_bronze_") and ".1002." in n for n in names)
    # Through <UDIM> (t read top-down within a tile): each set's texel where the bake put it.
    ts = oiio.TextureSystem(False)
    opt = oiio.TextureOpt()
    opt.interpmode = oiio.InterpMode.Closest
    out = folder / "out"
    for name, tile, row, col in (("stone", 1001, 31, 31), ("stone", 1002, 20, 45), ("bronze", 1001, 31, 15)):
        image = read_image(out / f"plinth_{name}_albedo.{tile}.png")[0]
        size = image.shape[0]
        u, t = tile - 1001 + (col + 0.5) / size, (row + 0.5) / size  # a texel's center
        got = ts.texture(str(out / f"plinth_{name}_albedo.<UDIM>.png"), opt, u, t, 0, 0, 0, 0, 3)
        np.testing.assert_allclose(got, image[row, col], atol=1 / 255, err_msg=f"{name} {tile}")
    # Each set has its look (by_material): the bronze cap is not the stone's marble.
    bronze = read_image(out / "plinth_bronze_albedo.1001.png")[0][size // 2, size // 4]
    stone = read_image(out / "plinth_stone_albedo.1001.png")[0]
    assert np.ptp(bronze) > 0.2  # a saturated bronze or verdigris, where the marble is near grey
    assert np.median(stone[..., 0]) > 0.6 and np.ptp(np.median(stone.reshape(-1, 3), axis=0)) < 0.1
    pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
    from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdUtils

    from texbake.io.usd import checker_report

    stage_path = out / "plinth_baked.usda"
    found = [m for _, m in checker_report(stage_path) if "NormalMapTextureValidator.InvalidFile" not in m]
    assert found == []  # (a <UDIM> normal map is the one finding: see test_udim)
    stage = Usd.Stage.Open(str(stage_path))
    geom = UsdGeom.Imageable(stage.GetPrimAtPath("/plinth/geom"))
    assert UsdGeom.Subset.ValidateFamily(geom, UsdGeom.Tokens.face, "materialBind")[0]
    subsets = UsdShade.MaterialBindingAPI(geom.GetPrim()).GetMaterialBindSubsets()
    assert {s.GetPrim().GetName(): len(s.GetIndicesAttr().Get()) for s in subsets} == {"stone": 9216, "bronze": 192}
    _, assets, unresolved = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(str(stage_path)))
    assert unresolved == [] and len(assets) == 3 * 3  # albedo, normal and AO of stone's two tiles, bronze's one
