"""Channel packing, opacity and the complete glTF material (occlusion, metallic-roughness, emission,
light map, KHR_texture_basisu), read back from the files a bake writes."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.io.images import read_image


def _glb_json(path) -> dict:
    data = path.read_bytes()
    return json.loads(data[20 : 20 + struct.unpack_from("<I", data, 12)[0]])


def _bake(tmp_path, text: str, *args: str):
    (tmp_path / "job.yaml").write_text(text)
    trimesh.creation.box().export(tmp_path / "box.obj")
    return CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", *args])


_JOB = """
version: 1
meshes: [{{path: box.obj}}]
uv: {{mode: unwrap}}
textures:
  half: {{type: mix, a: [0.25, 0.5, 0.75], b: [0.25, 0.5, 0.75]}}
  holes: {{type: checker, scale: [4, 4], colors: [0.0, 1.0]}}
  wood: {{type: wood}}
bake:
  resolution: 64
  maps:
{maps}
  pack:
{pack}
  mesh_formats: [glb]
"""


def test_gltf_orm_pack_holds_ao_roughness_and_metallic(tmp_path):
    maps = "    - {type: ao, samples: 8, output: ao.png}"
    pack = (
        "    - {preset: gltf_orm, output: orm.png, roughness: {texture: half, channel: 1}, metallic: 0.25}\n"
        "    - {preset: unity_mask, output: mask.png, roughness: 0.2}\n"
        "    - {output: two.png, r: {texture: half, channel: 2, invert: true}, g: ao}"
    )
    result = _bake(tmp_path, _JOB.format(maps=maps, pack=pack))
    assert result.exit_code == 0, result.output
    ao = read_image(tmp_path / "ao.png")[0][..., 0]
    orm = read_image(tmp_path / "orm.png")[0]
    assert orm.shape[2] == 3
    np.testing.assert_allclose(orm[..., 0], ao, atol=0.5 / 255)  # R: the AO map as stored (padded alike)
    covered = ao < 1.0  # texels the AO darkened are inside charts
    np.testing.assert_allclose(orm[..., 1][covered], 0.5, atol=0.5 / 255)
    np.testing.assert_allclose(orm[..., 2][covered], 0.25, atol=0.5 / 255)
    mask = read_image(tmp_path / "mask.png", straight_alpha=True)[0]
    assert mask.shape[2] == 4
    np.testing.assert_allclose(mask[..., 1], ao, atol=0.5 / 255)  # G occlusion
    np.testing.assert_allclose(mask[..., 0][covered], 0.0, atol=0.5 / 255)  # R metallic (default 0)
    np.testing.assert_allclose(mask[..., 2][covered], 1.0, atol=0.5 / 255)  # B detail (default 1)
    np.testing.assert_allclose(mask[..., 3][covered], 0.8, atol=0.5 / 255)  # A smoothness = 1 - 0.2
    two = read_image(tmp_path / "two.png", straight_alpha=True)[0]
    assert two.shape[2] == 2
    np.testing.assert_allclose(two[..., 0][covered], 0.25, atol=0.5 / 255)  # 1 - 0.75
    # The GLB's material reads occlusion and metallic-roughness from the one ORM image.
    material = _glb_json(tmp_path / "box_baked.glb")["materials"][0]
    pbr = material["pbrMetallicRoughness"]
    assert material["occlusionTexture"]["index"] == pbr["metallicRoughnessTexture"]["index"]
    assert pbr["metallicFactor"] == 1.0 and pbr["roughnessFactor"] == 1.0


def test_ao_alone_is_the_occlusion_texture(tmp_path):
    result = _bake(tmp_path, _JOB.format(maps="    - {type: ao, samples: 4, output: ao.png}", pack="    []"))
    assert result.exit_code == 0, result.output
    doc = _glb_json(tmp_path / "box_baked.glb")
    material = doc["materials"][0]
    assert "occlusionTexture" in material and "metallicRoughnessTexture" not in material["pbrMetallicRoughness"]
    assert material["pbrMetallicRoughness"]["metallicFactor"] == 0.0


def test_opacity_makes_an_rgba_cutout_with_a_masked_material(tmp_path):
    maps = (
        "    - {type: albedo, texture: wood, opacity: holes, output: a.png}\n"
        "    - {type: albedo, texture: wood, opacity: holes, output: a.dds}\n"
        "    - {type: albedo, texture: half, material: emissive, output: glow.png}"
    )
    result = _bake(tmp_path, _JOB.format(maps=maps, pack="    []"))
    assert result.exit_code == 0, result.output
    rgba = read_image(tmp_path / "a.png", straight_alpha=True)[0]
    assert rgba.shape[2] == 4 and set(np.unique(rgba[..., 3])) <= {0.0, 1.0}
    assert 0.3 < rgba[..., 3].mean() < 0.7
    # The colors are not darkened by the alpha (straight alpha): where alpha is 0 they are still wood.
    assert rgba[..., :3][rgba[..., 3] == 0].mean() > 0.2
    import OpenImageIO as oiio

    shares = []
    for level in range(4):
        alpha = oiio.ImageBuf(str(tmp_path / "a.dds"), 0, level).get_pixels(oiio.FLOAT)[..., 3]
        shares.append(float((alpha > 0.5).mean()))
    assert max(shares) - min(shares) < 0.06, shares  # alpha-test coverage kept through the MIP chain
    material = _glb_json(tmp_path / "box_baked.glb")["materials"][0]
    assert (material["alphaMode"], material["alphaCutoff"]) == ("MASK", 0.5)
    assert material["emissiveFactor"] == [1.0, 1.0, 1.0] and "emissiveTexture" in material


def test_lightmap_is_named_in_the_material_extras(tmp_path):
    text = """
version: 1
meshes: [{primitive: plane, albedo: [0.5, 0.5, 0.5]}]
lights: [{type: sun, direction: [0, 0, -1], irradiance: 2}]
bake:
  resolution: 16
  maps: [{type: lightmap, samples: 2, bounces: 0, exposure: -1, output: "{mesh}_light.exr"}]
  mesh_formats: [glb]
"""
    (tmp_path / "job.yaml").write_text(text)
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q"])
    assert result.exit_code == 0, result.output
    doc = _glb_json(next(tmp_path.glob("*_baked.glb")))
    extra = doc["materials"][0]["extras"]["texbake_lightmap"]
    assert extra["exposure"] == -1.0 and extra["texCoord"] == 0
    assert doc["images"][doc["textures"][extra["index"]]["source"]]["mimeType"] == "image/png"


@pytest.mark.slow
def test_glb_basisu_embeds_the_ktx2_beside_the_png(tmp_path):
    maps = "    - {type: albedo, texture: wood, output: a.ktx2}\n    - {type: albedo, texture: wood, output: a.dds}"
    result = _bake(tmp_path, _JOB.format(maps=maps, pack="    []") + "  glb_basisu: true\n")
    assert result.exit_code == 0, result.output
    doc = _glb_json(tmp_path / "box_baked.glb")
    texture = doc["textures"][doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"]]
    source = texture["extensions"]["KHR_texture_basisu"]["source"]
    assert doc["images"][source]["mimeType"] == "image/ktx2"
    assert doc["images"][texture["source"]]["mimeType"] == "image/png"  # the fallback
    assert doc["extensionsUsed"] == ["KHR_texture_basisu"]
    view = doc["bufferViews"][doc["images"][source]["bufferView"]]
    data = (tmp_path / "box_baked.glb").read_bytes()
    bin_start = 20 + struct.unpack_from("<I", data, 12)[0] + 8
    embedded = data[bin_start + view["byteOffset"] : bin_start + view["byteOffset"] + view["byteLength"]]
    assert embedded == (tmp_path / "a.ktx2").read_bytes()


@pytest.mark.parametrize(
    "pack, message",
    [
        (
            "    - {preset: gltf_orm, output: o.png, occlusion: aoo}",
            "no map of type 'aoo' in bake.maps; did you mean 'ao'?",
        ),
        ("    - {preset: gltf_orm, output: o.png, roughness: {texture: nope}}", "no texture named 'nope'"),
        ("    - {output: o.png}", "name a preset or at least one of r, g, b, a"),
        ("    - {preset: gltf_orm, output: o.bmp}", "unsupported image format '.bmp'"),
        ("    - {preset: gltf_orm, output: ao.png}", "writes the same file"),
    ],
)
def test_validate_refuses_bad_packs(tmp_path, pack, message):
    (tmp_path / "job.yaml").write_text(_JOB.format(maps="    - {type: ao, samples: 4, output: ao.png}", pack=pack))
    trimesh.creation.box().export(tmp_path / "box.obj")
    result = CliRunner().invoke(cli, ["validate", str(tmp_path / "job.yaml")])
    assert result.exit_code == 2, result.output
    assert message in result.output


@pytest.mark.slow
def test_obj_mtl_names_the_maps_it_has_statements_for(tmp_path):
    maps = (
        "    - {type: albedo, texture: wood, opacity: holes, output: a.ktx2}\n"
        "    - {type: albedo, texture: wood, opacity: holes, output: a.png}\n"
        "    - {type: normal, space: tangent, output: n.png}\n"
        "    - {type: albedo, texture: half, material: emissive, output: glow.png}"
    )
    text = _JOB.format(maps=maps, pack="    []").replace("mesh_formats: [glb]", "mesh_formats: [obj]")
    result = _bake(tmp_path, text)
    assert result.exit_code == 0, result.output
    lines = (tmp_path / "box_baked.mtl").read_text().splitlines()
    # The KTX2 comes first, but OBJ viewers read PNG: the MTL names the PNG.
    assert {"map_Kd a.png", "map_d a.png", "map_Bump -bm 1 n.png", "map_Ke glow.png", "Ke 1 1 1"} <= set(lines)
    loaded = trimesh.load(tmp_path / "box_baked.obj", force="mesh")
    assert loaded.visual.material.image is not None


@pytest.mark.slow
@pytest.mark.external
def test_glb_basisu_takes_a_slots_ktx2_after_its_png_and_embeds_an_orm_once(tmp_path):
    maps = (
        "    - {type: normal, space: tangent, bump: wood, strength: 0.1, output: n.png}\n"
        "    - {type: normal, space: tangent, bump: wood, strength: 0.1, output: n.ktx2}\n"
        "    - {type: ao, samples: 4, output: ao.png}"
    )
    pack = "    - {preset: gltf_orm, roughness: 0.5, metallic: 0.0, output: orm.ktx2}"
    result = _bake(tmp_path, _JOB.format(maps=maps, pack=pack) + "  glb_basisu: true\n")
    assert result.exit_code == 0, result.output
    glb = tmp_path / "box_baked.glb"
    doc = _glb_json(glb)
    material = doc["materials"][0]
    normal = doc["textures"][material["normalTexture"]["index"]]
    assert doc["images"][normal["extensions"]["KHR_texture_basisu"]["source"]]["mimeType"] == "image/ktx2"
    ktx2 = [i for i, image in enumerate(doc["images"]) if image["mimeType"] == "image/ktx2"]
    assert len(ktx2) == 2  # the normal map's and the ORM's, once for both of the ORM's slots
    slots = (material["pbrMetallicRoughness"]["metallicRoughnessTexture"], material["occlusionTexture"])
    sources = {doc["textures"][s["index"]]["extensions"]["KHR_texture_basisu"]["source"] for s in slots}
    assert len(sources) == 1
    from conftest import validate_gltf

    assert validate_gltf([glb])[0]["errors"] == 0


@pytest.mark.parametrize("statement, line", [(None, "map_Bump -bm 1 n.png"), ("norm", "norm n.png")])
def test_obj_mtl_names_a_normal_map_without_a_base_color(tmp_path, statement, line):
    """A job with a normal map but no albedo still gets an MTL, naming the map as Blender's importer reads
    it (map_Bump) or, with `obj_normal_map: norm`, as three.js's MTLLoader does."""
    option = f"  obj_normal_map: {statement}\n" if statement else ""
    text = (
        "version: 1\nmeshes: [{path: box.obj}]\nuv: {mode: unwrap}\nbake:\n  resolution: 32\n"
        "  maps:\n    - {type: normal, space: tangent, output: n.png}\n  mesh_formats: [obj]\n" + option
    )
    result = _bake(tmp_path, text)
    assert result.exit_code == 0, result.output
    obj = (tmp_path / "box_baked.obj").read_text()
    assert "mtllib box_baked.mtl" in obj and "usemtl baked" in obj
    mtl = (tmp_path / "box_baked.mtl").read_text().splitlines()
    assert line in mtl and not any(s.startswith("map_Kd") for s in mtl)


@pytest.mark.slow
@pytest.mark.external
def test_emission_above_one_keeps_its_hue_with_khr_materials_emissive_strength(tmp_path):
    """An emissive albedo of (4, 2, 1) goes into the GLB as the texture (1, 0.5, 0.25) times
    KHR_materials_emissive_strength 4, not clipped per channel to white; the glTF-Validator accepts it."""
    from conftest import validate_gltf
    from PIL import Image

    text = _JOB.replace(
        "  half: {{type: mix", "  hot: {{type: mix, a: [4.0, 2.0, 1.0], b: [4.0, 2.0, 1.0]}}\n  half: {{type: mix"
    )
    maps = "    - {type: albedo, texture: hot, material: emissive, output: glow.exr}"
    result = _bake(tmp_path, text.format(maps=maps, pack="    []"))
    assert result.exit_code == 0, result.output
    glb = tmp_path / "box_baked.glb"
    doc = _glb_json(glb)
    material = doc["materials"][0]
    assert material["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] == pytest.approx(4.0)
    assert "KHR_materials_emissive_strength" in doc["extensionsUsed"]
    image = doc["images"][doc["textures"][material["emissiveTexture"]["index"]]["source"]]
    view = doc["bufferViews"][image["bufferView"]]
    data = glb.read_bytes()
    start = 20 + struct.unpack_from("<I", data, 12)[0] + 8 + view.get("byteOffset", 0)
    import io

    png = np.asarray(Image.open(io.BytesIO(data[start : start + view["byteLength"]])).convert("RGB"), float) / 255
    srgb = np.array([1.0, 0.5, 0.25]) ** (1 / 2.4) * 1.055 - 0.055  # the linear values, sRGB-encoded
    np.testing.assert_allclose(np.median(png.reshape(-1, 3), axis=0), srgb, atol=2 / 255)
    assert validate_gltf([glb])[0]["errors"] == 0
