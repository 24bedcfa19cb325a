"""Texture sets: a mesh with several materials bakes a set of maps per material where the materials have
their own UV space (Substance Painter's texture sets); `{material}` names the set; the OBJ, GLB, USD and
MaterialX files carry a material per set, each reading its own maps; `by_material` gives each its look."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import bake_cli, gltf_validator, validate_gltf

from texbake.cli.main import cli
from texbake.io.images import read_image
from texbake.io.meshes import load_mesh
from texbake.texture_sets import Piece, file_name, own_uv_spaces, restricted

# Two unit quads one above the other (z = 0 facing down, z = 1 facing up), both UV-mapped over
# [0.1, 0.9]^2: materials `red top` (a space in its name) and `blue`, over one another in UV.
_OBJ = """mtllib two.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0.1 0.1
vt 0.9 0.1
vt 0.9 0.9
vt 0.1 0.9
vn 0 0 1
vn 0 0 -1
usemtl red top
f 5/1/1 6/2/1 7/3/1
f 5/1/1 7/3/1 8/4/1
usemtl blue
f 1/1/2 3/3/2 2/2/2
f 1/1/2 4/4/2 3/3/2
"""

RED, BLUE = (0.8, 0.1, 0.1), (0.1, 0.2, 0.9)

_JOB = """
version: 1
meshes: [{{path: two.obj}}]
uv: {{mode: {mode}}}
textures:
  look: {{type: by_material, materials: {{red top: [{red}], blue: [{blue}]}}, default: 0.5}}
bake:
  resolution: 32
  margin: 2
{sets}  maps:
    - {{type: albedo, texture: look, output: "out/{{mesh}}_{name}albedo.exr", pixel_type: float}}
    - {{type: position, output: "out/{{mesh}}_{name}P.exr", pixel_type: float}}
  mesh_formats: [{formats}]
"""


def _job(
    folder: Path,
    mode: str = "existing",
    name: str = "{material}_",
    sets: str = "",
    formats: str = "obj, glb",
) -> Path:
    (folder / "two.obj").write_text(_OBJ)
    (folder / "two.mtl").write_text("newmtl red top\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    config = folder / "job.yaml"
    red, blue = (", ".join(map(str, c)) for c in (RED, BLUE))
    config.write_text(_JOB.format(mode=mode, name=name, sets=sets, formats=formats, red=red, blue=blue))
    return config


def _summary(config: Path, *args: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-P", "-m", "texbake", "bake", str(config), "--json", *args], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_a_piece_names_its_set_and_tile():
    assert Piece().suffix() == "" and Piece("wood").suffix() == "@wood" and Piece(None, 1002).suffix() == "@1002"
    assert Piece("wood", 1002).suffix() == "@wood@1002" and Piece("wood", 1002).parts() == ("wood", 1002)
    assert file_name("red top") == "red_top" and file_name("a/b:c") == "a_b_c" and file_name("..") == "_"


def test_materials_over_one_another_have_their_own_uv_spaces_side_by_side_they_share_one():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    faces = np.vstack([quad, quad])
    assert own_uv_spaces(uv, faces, np.array([0, 0, 1, 1]))
    # The same two quads side by side (the second moved right by half its width, scaled to fit).
    side = np.vstack([uv * [0.5, 1], uv * [0.5, 1] + [0.5, 0]])
    assert not own_uv_spaces(side, np.vstack([quad, quad + 4]), np.array([0, 0, 1, 1]))


def test_a_restricted_layout_collapses_the_other_sets_faces_outside_the_square():
    from texbake.uv.layout import UVLayout

    layout = UVLayout(
        np.array([[0.2, 0.2], [0.8, 0.2], [0.5, 0.8]]), np.array([[0, 1, 2], [0, 2, 1]]), np.arange(3), "x"
    )
    only = restricted(layout, np.array([1]))
    assert only.faces.tolist() == [[3, 3, 3], [0, 2, 1]] and only.uv[3].tolist() == [-1.0, -1.0]
    assert len(only.vertex_map) == len(only.uv)


def test_a_multi_material_obj_keeps_its_own_uvs(tmp_path):
    # trimesh merges an OBJ's materials by packing their images into one and moving the UVs into it;
    # texbake keeps the file's UVs (its texture sets, its UDIM tiles).
    _job(tmp_path)
    mesh = load_mesh(tmp_path / "two.obj")
    assert mesh.labels("material").names == ("red top", "blue")
    np.testing.assert_allclose(mesh.uv[mesh.faces].reshape(-1, 2).min(axis=0), [0.1, 0.1])
    np.testing.assert_allclose(mesh.uv[mesh.faces].reshape(-1, 2).max(axis=0), [0.9, 0.9])


@pytest.mark.integration
def test_each_material_bakes_its_own_set_with_its_own_faces_and_look(tmp_path):
    config = _job(tmp_path)
    mesh = _summary(config)["meshes"][0]
    assert mesh["texture_sets"] == ["red top", "blue"] and mesh["tiles"] == []
    out = tmp_path / "out"
    for name, color, z in (("red_top", RED, 1.0), ("blue", BLUE, 0.0)):
        albedo, info = read_image(out / f"two_{name}_albedo.exr")
        position = read_image(out / f"two_{name}_P.exr")[0]
        assert info.metadata["texbake:texture_set"] == ("red top" if name == "red_top" else "blue")
        # Inside the quad's UVs (0.1..0.9, a texel in from the edge): its material's color and its own z.
        inner = albedo[5:-5, 5:-5].reshape(-1, 3)
        np.testing.assert_allclose(inner, np.tile(color, (len(inner), 1)), atol=1e-6)
        np.testing.assert_allclose(position[5:-5, 5:-5, 2], z, atol=1e-6)
    # The other set's faces are not in the image: no texel of the red set sits at z = 0.
    p_red = read_image(out / "two_red_top_P.exr")[0]
    assert (np.abs(p_red).sum(axis=2) > 0).mean() > 0.6 and (p_red[..., 2][np.abs(p_red).sum(axis=2) > 0] > 0.99).all()


@pytest.mark.integration
def test_the_obj_and_glb_carry_a_material_per_set_reading_its_maps(tmp_path):
    config = _job(tmp_path)
    bake_cli(config)
    out = tmp_path / "out"
    mtl = (out / "two_baked.mtl").read_text()
    assert (
        "newmtl red_top\n" in mtl and "map_Kd two_red_top_albedo.exr\n" in mtl and "map_Kd two_blue_albedo.exr\n" in mtl
    )
    obj = (out / "two_baked.obj").read_text()
    assert obj.count("usemtl ") == 2 and "usemtl red_top\n" in obj and "usemtl blue\n" in obj
    # The OBJ read back: the faces of each material are the sets' (in the file's order).
    back = load_mesh(out / "two_baked.obj")
    assert back.labels("material").names == ("red_top", "blue")
    assert back.labels("material").face.tolist() == [0, 0, 1, 1]

    import pygltflib

    glb = pygltflib.GLTF2().load(str(out / "two_baked.glb"))
    assert [m.name for m in glb.materials] == ["red top", "blue"]
    assert [p.material for p in glb.meshes[0].primitives] == [0, 1]
    # Each primitive is its set's two triangles; each material its own base-color image, the set's color.
    from io import BytesIO

    from PIL import Image

    blob = glb.binary_blob()
    for material, color in zip(glb.materials, (RED, BLUE)):
        texture = glb.textures[material.pbrMetallicRoughness.baseColorTexture.index]
        view = glb.bufferViews[glb.images[texture.source].bufferView]
        image = np.asarray(Image.open(BytesIO(blob[view.byteOffset : view.byteOffset + view.byteLength])))
        srgb = np.where(
            np.array(color) <= 0.0031308, 12.92 * np.array(color), 1.055 * np.array(color) ** (1 / 2.4) - 0.055
        )
        np.testing.assert_allclose(image[16, 16, :3], np.round(srgb * 255), atol=1)
    for primitive in glb.meshes[0].primitives:
        assert glb.accessors[primitive.indices].count == 6
    if gltf_validator() is not None:
        report = validate_gltf([out / "two_baked.glb"])[0]
        assert (report["errors"], report["warnings"]) == (0, 0), report


@pytest.mark.integration
def test_usd_binds_a_material_to_a_geom_subset_per_set_and_mtlx_holds_them(tmp_path):
    pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
    pytest.importorskip("MaterialX", reason="the mtlx extra (materialx) is not installed")
    config = _job(tmp_path, formats="usd, mtlx")
    config.write_text(config.read_text().replace('albedo.exr", pixel_type: float', 'albedo.png"'))
    bake_cli(config)
    from pxr import Usd, UsdGeom, UsdShade

    from texbake.io.usd import checker_report

    stage_path = tmp_path / "out" / "two_baked.usda"
    assert checker_report(stage_path) == []
    stage = Usd.Stage.Open(str(stage_path))
    geom = UsdGeom.Imageable(stage.GetPrimAtPath("/two/geom"))
    assert UsdGeom.Subset.ValidateFamily(geom, UsdGeom.Tokens.face, "materialBind")[0]
    found = {}
    for subset in UsdShade.MaterialBindingAPI(geom.GetPrim()).GetMaterialBindSubsets():
        material, _ = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()
        files = [
            (c.GetAttribute("inputs:file").Get().path, c.GetAttribute("inputs:sourceColorSpace").Get())
            for c in material.GetPrim().GetChildren()
            if c.GetAttribute("inputs:file")
        ]
        found[subset.GetPrim().GetName()] = (list(subset.GetIndicesAttr().Get()), files)
    assert found == {
        "red_top": ([0, 1], [("two_red_top_albedo.png", "sRGB")]),
        "blue": ([2, 3], [("two_blue_albedo.png", "sRGB")]),
    }
    import MaterialX as mx

    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(tmp_path / "out" / "two_baked.mtlx"))
    assert sorted(m.getName() for m in doc.getMaterialNodes()) == ["M_two_blue", "M_two_red_top"]
    files = sorted(i.getValueString() for i in doc.traverseTree() if i.isA(mx.Input) and i.getType() == "filename")
    assert files == ["two_blue_albedo.png", "two_red_top_albedo.png"]


def test_sets_need_material_in_every_texture_output(tmp_path):
    config = _job(tmp_path, name="")
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert "bake.maps[0].output: mesh two bakes a texture set per material (2: red top, blue; their UVs overlap)" in (
        result.output
    )
    assert "{material}" in result.output and "texture_sets: atlas" in result.output


@pytest.mark.integration
def test_atlas_bakes_one_set_for_every_material(tmp_path):
    config = _job(tmp_path, name="", sets="  texture_sets: atlas\n")
    mesh = _summary(config)["meshes"][0]
    assert mesh["texture_sets"] == [] and [Path(o["path"]).name for o in mesh["outputs"]][:2] == [
        "two_albedo.exr",
        "two_P.exr",
    ]


def test_by_material_names_a_material_some_mesh_has(tmp_path):
    config = _job(tmp_path)
    config.write_text(config.read_text().replace("blue: [", "bleu: ["))
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert "textures.look.materials.bleu: no mesh has a material 'bleu' (theirs: blue, red top, two)" in result.output
    # bake finds it too, before any work (no file written).
    baked = bake_cli(config, ok=False)
    assert baked.exit_code == 2 and "no mesh has a material 'bleu'" in baked.output
    assert not (tmp_path / "out").exists()


@pytest.mark.integration
def test_an_unwrap_packs_each_set_into_its_own_square(tmp_path):
    config = _job(tmp_path, mode="unwrap", sets="  texture_sets: material\n")
    mesh = _summary(config)["meshes"][0]
    assert mesh["texture_sets"] == ["red top", "blue"]
    for name, z in (("red_top", 1.0), ("blue", 0.0)):
        p = read_image(tmp_path / "out" / f"two_{name}_P.exr")[0]
        covered = np.abs(p).sum(axis=2) > 0
        # Each set's one quad, unwrapped on its own, fills its square, at its own z only.
        assert covered.mean() > 0.5, name
        np.testing.assert_allclose(p[..., 2][covered], z, atol=1e-6)


def test_material_sets_of_an_unwrap_are_not_spread_over_tiles(tmp_path):
    config = _job(tmp_path, mode="unwrap, tiles: 2", name="{material}_<UDIM>_", sets="  texture_sets: material\n")
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert (
        result.exit_code == 2 and "bake.texture_sets: an unwrap lays out each material's texture set" in result.output
    )


@pytest.mark.integration
def test_sets_are_cache_units_and_a_rerun_restores_them_byte_identical(tmp_path):
    config = _job(tmp_path)
    first = _summary(config)
    files = {o["path"]: Path(o["path"]).read_bytes() for o in first["meshes"][0]["outputs"]}
    for path in files:
        Path(path).unlink()
    again = _summary(config)
    assert again["cache"]["baked"] == 0 and again["cache"]["restored"] > 0
    assert {p: Path(p).read_bytes() for p in files} == files


@pytest.mark.integration
def test_a_set_and_a_tile_take_their_own_sizes(tmp_path):
    sizes = "  set_resolution: {blue: 16}\n  tile_resolution: {1001: 24}\n"
    config = _job(tmp_path, name="{material}_<UDIM>_", sets=sizes, formats="obj")
    # A tile's own size comes first: both sets' tile 1001 at 24.
    mesh = _summary(config)["meshes"][0]
    assert {(o["width"], o["height"]) for o in mesh["outputs"] if o["width"]} == {(24, 24)}
    config.write_text(config.read_text().replace("tile_resolution: {1001: 24}", "tile_resolution: {}"))
    mesh = _summary(config)["meshes"][0]
    sizes = {Path(o["path"]).name: (o["width"], o["height"]) for o in mesh["outputs"] if o["width"]}
    assert sizes["two_red_top_1001_albedo.exr"] == (32, 32) and sizes["two_blue_1001_albedo.exr"] == (16, 16)
    # The small set holds its quad at its own size: the same positions, 16 texels across.
    p = read_image(tmp_path / "out" / "two_blue_1001_P.exr")[0]
    assert p.shape == (16, 16, 3) and (np.abs(p).sum(axis=2) > 0).mean() > 0.6
    # Texel (8, 8)'s center, u = 8.5 / 16, v = 1 - 8.5 / 16, on the quad mapped from [0.1, 0.9]^2.
    np.testing.assert_allclose(p[8, 8], [(8.5 / 16 - 0.1) / 0.8, (1 - 8.5 / 16 - 0.1) / 0.8, 0.0], atol=1e-6)


def test_sizes_name_tiles_and_sets_the_job_bakes(tmp_path):
    config = _job(tmp_path, sets="  set_resolution: {bleu: 16}\n")
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert "bake.set_resolution.bleu: no mesh bakes texture set bleu (baked: red top, blue)" in result.output
    config = _job(tmp_path, sets="  tile_resolution: {1002: 16}\n")
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert (
        result.exit_code == 2
        and "bake.tile_resolution[1002]: no mesh bakes UDIM tile 1002 (baked: none)" in result.output
    )


def test_a_set_outside_the_square_is_refused_before_any_work(tmp_path):
    config = _job(tmp_path, sets="  texture_sets: material\n")
    obj = (
        (tmp_path / "two.obj")
        .read_text()
        .replace("vn 0 0 1", "vt 5.1 0.1\nvt 5.9 0.1\nvt 5.9 0.9\nvt 5.1 0.9\nvn 0 0 1")
    )
    (tmp_path / "two.obj").write_text(
        obj.replace("f 1/1/2 3/3/2 2/2/2\nf 1/1/2 4/4/2 3/3/2", "f 1/5/2 3/7/2 2/6/2\nf 1/5/2 4/8/2 3/7/2")
    )
    for command in ("validate", "bake"):
        result = CliRunner().invoke(cli, [command, str(config)])
        assert result.exit_code == 2, result.output
        # (validate reads the UVs; bake finds it as it rasterizes, before a file is written)
        assert "bake.texture_sets: texture set blue of two" in result.output and "[0, 1]^2" in result.output
    assert not (tmp_path / "out").exists()


def test_validate_names_the_sets_it_found(tmp_path):
    result = CliRunner().invoke(cli, ["validate", str(_job(tmp_path))])
    assert result.exit_code == 0 and "valid (1 meshes, 2 maps, 32x32, 2 texture sets)" in result.output


def test_two_materials_that_name_the_same_files_are_refused(tmp_path):
    config = _job(tmp_path)
    (tmp_path / "two.obj").write_text(_OBJ.replace("usemtl blue", "usemtl red_top"))
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert "materials 'red top' and 'red_top' both name their files red_top" in result.output
