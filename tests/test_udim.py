"""UDIM tiles: a mesh whose own UVs span tiles bakes one image per tile, named by Mari's, Houdini's,
texbake's and Mudbox's tokens; OIIO's TextureSystem reads the set through `<UDIM>` and finds at each
tile's points what the bake put there; USD names the set with `<UDIM>`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.udim import face_tiles, fill_tile, straddling, tile_number, tile_offset, tiles_of, udim_name

# Quad k of the strip: its corner (0, 0) in 3D is (k, 0, 0); its UVs fill this tile's square, inset by 0.05.
TILES = ((0, 0), (1, 0), (0, 1))


def test_tile_numbers_and_names_follow_mari_and_mudbox():
    assert [tile_number(u, v) for u, v in ((0, 0), (9, 0), (0, 1), (3, 2))] == [1001, 1010, 1011, 1024]
    assert tile_offset(1024) == (3, 2)
    assert fill_tile("a.<UDIM>.png", 1012) == "a.1012.png"
    assert fill_tile("a.%(UDIM)d.exr", 1012) == "a.1012.exr"
    assert fill_tile("a_<UVTILE>.png", 1012) == "a_u2_v2.png"  # one-based u and v
    assert fill_tile("a.{udim}.png", 1012) == "a.{udim}.png"  # a format placeholder: filled with the others
    assert udim_name("a.1012.png", 1012) == "a.<UDIM>.png" and udim_name("a_u2_v2.png", 1012) == "a_<UVTILE>.png"


def test_faces_belong_to_the_tile_of_their_uv_centroid_and_straddlers_are_counted():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.5, 0.9], [1.2, 1.1], [1.8, 1.1], [1.5, 1.9], [0.7, 0.5], [1.1, 0.5]])
    faces = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 1]])
    assert face_tiles(uv, faces).tolist() == [1001, 1012, 1001]
    assert tiles_of(uv, faces) == (1001, 1012)
    assert straddling(uv, faces) == 1  # the third face reaches u = 1.1


def _strip(folder: Path) -> Path:
    """Three unit quads side by side in x (sharing their edges in 3D), quad k's UVs in tile TILES[k]."""
    verts, uvs, faces = [], [], []
    for k, (tu, tv) in enumerate(TILES):
        base = len(verts)
        for x, y in ((0, 0), (1, 0), (1, 1), (0, 1)):
            verts.append([k + x, y, 0.0])
            uvs.append([tu + 0.05 + 0.9 * x, tv + 0.05 + 0.9 * y])
        faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    mesh = trimesh.Trimesh(np.array(verts, float), np.array(faces), process=False)
    mesh.visual = trimesh.visual.TextureVisuals(uv=np.array(uvs))
    mesh.export(folder / "strip.obj")
    return folder / "strip.obj"


_JOB = """
version: 1
meshes: [{{path: strip.obj, name: strip}}]
uv: {{mode: existing}}
textures:
  wood: {{type: wood, coords: position}}
bake:
  resolution: 32
  maps:
{maps}
{extra}
"""

_MAPS = """\
    - {type: position, output: "out/{mesh}_P.<UDIM>.exr", pixel_type: float}
    - {type: albedo, texture: wood, output: "out/{mesh}_albedo.%(UDIM)d.png"}
    - {type: ao, samples: 4, output: "out/{mesh}_ao.{udim}.png"}
    - {type: normal, space: tangent, output: "out/{mesh}_normal_<UVTILE>.png"}"""


def _write(folder: Path, maps: str = _MAPS, extra: str = "  mesh_formats: [obj, usd]") -> Path:
    _strip(folder)
    config = folder / "job.yaml"
    config.write_text(_JOB.format(maps=maps, extra=extra))
    return config


@pytest.mark.slow
@pytest.mark.integration
def test_each_tile_is_baked_and_oiio_reads_the_set_through_udim(tmp_path):
    config = _write(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "bake", str(config), "--json"], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    mesh = json.loads(proc.stdout)["meshes"][0]
    assert mesh["tiles"] == [1001, 1002, 1011]
    names = sorted(Path(o["path"]).name for o in mesh["outputs"])
    tiles = ("1001", "1002", "1011")
    expected = [f"strip_P.{t}.exr" for t in tiles] + [f"strip_albedo.{t}.png" for t in tiles]
    expected += [f"strip_ao.{t}.png" for t in tiles] + ["strip_baked.obj", "strip_baked.usda"]  # (an MTL is not listed)
    expected += ["strip_normal_u1_v1.png", "strip_normal_u1_v2.png", "strip_normal_u2_v1.png"]
    assert names == sorted(expected)

    # OIIO's TextureSystem picks the tile from floor(s), floor(t) and reads t top-down within it: a UV
    # point (u, v) is s = u, t = floor(v) + 1 - frac(v). At every point, the position the bake put there.
    import OpenImageIO as oiio

    ts = oiio.TextureSystem(False)
    opt = oiio.TextureOpt()
    udim = str(tmp_path / "out" / "strip_P.<UDIM>.exr")
    for k, (tu, tv) in enumerate(TILES):
        for a, b in ((0.3, 0.3), (0.5, 0.8), (0.9, 0.2), (0.1, 0.95)):
            u, v = tu + 0.05 + 0.9 * a, tv + 0.05 + 0.9 * b
            got = ts.texture(udim, opt, u, np.floor(v) + 1 - (v - np.floor(v)), 0, 0, 0, 0, 3)
            np.testing.assert_allclose(got, [k + a, b, 0.0], atol=2e-3, err_msg=f"tile {1001 + tu + 10 * tv}")

    # A tile's image holds its own quad only: the covered positions of tile 1002 are x in [1, 2].
    from texbake.io.images import read_image

    p = read_image(tmp_path / "out" / "strip_P.1002.exr")[0]
    inside = np.abs(p).sum(axis=2) > 0
    assert inside.mean() > 0.7 and p[inside][:, 0].min() >= 1.0 - 1e-3 and p[inside][:, 0].max() <= 2.0 + 1e-3

    # The mesh files name the set: the MTL and the USD stage with <UDIM>, which USD resolves to the tiles.
    assert "map_Kd strip_albedo.<UDIM>.png" in (tmp_path / "out" / "strip_baked.mtl").read_text()
    pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
    from pxr import Sdf, UsdUtils

    from texbake.io.usd import checker_report

    assert checker_report(tmp_path / "out" / "strip_baked.usda") == []
    _, assets, unresolved = UsdUtils.ComputeAllDependencies(Sdf.AssetPath(str(tmp_path / "out" / "strip_baked.usda")))
    assert unresolved == []
    # (The <UVTILE> normal map is not a set USD can name: the stage reads no normal map.)
    assert sorted(Path(a).name for a in assets) == sorted(
        [f"strip_albedo.{t}.png" for t in tiles] + [f"strip_ao.{t}.png" for t in tiles]
    )


@pytest.mark.slow
@pytest.mark.integration
def test_tiles_are_cache_units_of_their_own(tmp_path):
    config = _write(tmp_path, extra="  mesh_formats: []")
    run = CliRunner()
    assert run.invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    first = (tmp_path / "out" / "strip_ao.1011.png").read_bytes()
    (tmp_path / "out" / "strip_ao.1011.png").unlink()
    result = run.invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["cache"] | {"path": ""} == {"path": "", "baked": 0, "restored": 1, "current": 11}
    assert (tmp_path / "out" / "strip_ao.1011.png").read_bytes() == first


@pytest.mark.parametrize(
    ("maps", "extra", "message"),
    [
        (
            '    - {type: ao, output: "out/a.<UDIM>.png"}\n    - {type: position, output: "out/p.exr"}',
            "",
            "bake.maps[1].output: bake.maps[0].output names a UDIM tile: this output needs one of",
        ),
        ('    - {type: ao, output: "out/<UDIM>/a.png"}', "", "the UDIM tile goes in the file's name"),
        ('    - {type: ao, output: "out/a.<UDIM>.png"}', "  mesh_formats: [glb]", "glTF has no UDIM tiles"),
        ('    - {type: ao, output: "out/a.<UDIM>.png"}', "  mesh_formats: [usdz]", "holds no UDIM tiles"),
    ],
)
def test_udim_mistakes_are_config_errors(tmp_path, maps, extra, message):
    config = _write(tmp_path, maps, extra)
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2 and message in result.output, result.output


@pytest.mark.parametrize(
    ("uv", "message"),
    [
        ("mode: unwrap", "uv.tiles: bake.maps[0].output names a UDIM tile: give uv.tiles"),
        ("mode: planar", "uv.mode: UDIM tiles (bake.maps[0].output) are the meshes' own UVs or an unwrap's"),
    ],
)
def test_udim_tiles_are_the_meshes_own_uvs_or_an_unwraps(tmp_path, uv, message):
    config = _write(tmp_path, '    - {type: ao, output: "out/a.<UDIM>.png"}')
    config.write_text(config.read_text().replace("mode: existing", uv))
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2 and message in result.output, result.output


def test_uv_tiles_need_tiles_in_the_output_names(tmp_path):
    config = _write(tmp_path, '    - {type: ao, output: "out/a.png"}')
    config.write_text(config.read_text().replace("mode: existing", "mode: unwrap, tiles: 3"))
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2 and "uv.tiles is 3: the outputs need a UDIM tile" in result.output, result.output


@pytest.mark.slow
@pytest.mark.integration
def test_texture_convert_converts_every_tile_of_a_set(tmp_path):
    import OpenImageIO as oiio

    from texbake.io.images import read_image, write_image

    for tile, value in ((1001, 0.25), (1002, 0.5), (1013, 0.75)):
        write_image(tmp_path / f"ao.{tile}.png", np.full((16, 16, 1), value, np.float32), pixel_type="uint8")
    (tmp_path / "ao.notes.png").write_bytes(b"")  # not a tile: left alone
    run = CliRunner()
    result = run.invoke(
        cli, ["texture", "convert", str(tmp_path / "ao.<UDIM>.png"), "-o", str(tmp_path / "ao_<UVTILE>.tx"), "--json"]
    )
    assert result.exit_code == 0, result.output
    assert [Path(r["path"]).name for r in json.loads(result.output)] == ["ao_u1_v1.tx", "ao_u2_v1.tx", "ao_u3_v2.tx"]
    for name, value in (("ao_u1_v1.tx", 0.25), ("ao_u3_v2.tx", 0.75)):
        assert oiio.ImageBuf(str(tmp_path / name)).nmiplevels == 5
        np.testing.assert_allclose(read_image(tmp_path / name)[0], round(value * 255) / 255, atol=1e-6)
    missing = run.invoke(
        cli, ["texture", "convert", str(tmp_path / "none.<UDIM>.png"), "-o", str(tmp_path / "x.<UDIM>.tx")]
    )
    assert missing.exit_code == 2 and "no tile of this UDIM set" in missing.output
    untiled = run.invoke(cli, ["texture", "convert", str(tmp_path / "ao.<UDIM>.png"), "-o", str(tmp_path / "x.tx")])
    assert untiled.exit_code == 2 and "name the tile here too" in untiled.output


@pytest.mark.slow
def test_an_unwrap_spreads_its_charts_over_uv_tiles_at_one_texel_density():
    from conftest import shared_mesh

    from texbake.io.meshes import load_mesh
    from texbake.uv.unwrap import over_tiles, unwrap

    mesh = load_mesh(shared_mesh("spot.obj"))
    layout = over_tiles(mesh, unwrap(mesh, 256, 4), 3, 256, 4, 600.0)
    tiles = face_tiles(layout.uv, layout.faces)
    assert tiles_of(layout.uv, layout.faces) == (1001, 1002, 1003)
    assert straddling(layout.uv, layout.faces) == 0
    # Each face keeps its mesh face: the layout's corners are the mesh's corners.
    np.testing.assert_array_equal(layout.vertex_map[layout.faces], mesh.faces)
    # Texel density (UV area per surface area) is one across the tiles, and the tiles are about as full.
    p = mesh.positions[mesh.faces]
    surface = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    t = layout.uv[layout.faces]
    uv_area = 0.5 * np.abs(
        (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    )
    density = [uv_area[tiles == k].sum() / surface[tiles == k].sum() for k in (1001, 1002, 1003)]
    assert max(density) / min(density) < 1.1, density
    fill = [uv_area[tiles == k].sum() for k in (1001, 1002, 1003)]
    assert min(fill) > 0.3 and max(fill) / min(fill) < 1.2, fill


def test_uvs_outside_the_udim_range_are_an_input_error(tmp_path):
    config = _write(tmp_path, '    - {type: ao, output: "out/a.<UDIM>.png"}')
    text = (tmp_path / "strip.obj").read_text().replace("vt 0.05", "vt -3.05", 1)
    (tmp_path / "strip.obj").write_text(text)
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code != 0 and "outside the UDIM range" in result.output, result.output
    assert "Traceback" not in result.output
