"""Engine-ready textures: MIP rules, GPU codecs decoded by independent readers, `texbake texture convert`."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texbake.cli import texture as cli_texture
from texbake.cli.main import cli
from texbake.io.blocks import BLOCK_CODECS, QUALITY
from texbake.io.images import RESIZE_FILTERS, read_image
from texbake.io.ktx2 import read_header
from texbake.outputs.containers import CODECS, TextureImage, TextureSettings, write_texture
from texbake.outputs.mips import MIP_RULES, WRAPS, level_sizes, mip_chain, toksvig_roughness

TOOLS = Path(__file__).resolve().parents[1] / "tools"
NODE = shutil.which("node") if (TOOLS / "node_modules").is_dir() else None
needs_node = pytest.mark.skipif(NODE is None, reason="needs Node.js and `npm ci --prefix tools`")


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((np.asarray(a, np.float64) - b) ** 2).mean())
    return 10 * np.log10(1.0 / max(mse, 1e-12))


def _picture(size: int = 256) -> np.ndarray:
    """A smooth RGB picture with some detail, values in [0, 1] (stored sRGB)."""
    y, x = np.mgrid[0:size, 0:size] / size
    return np.stack([x, y, 0.5 + 0.4 * np.sin(20 * x) * np.cos(13 * y)], -1).astype(np.float32)


def _levels(path: Path) -> list[np.ndarray]:
    """Every MIP level as OIIO reads it (its DDS reader decodes BCn with bcdec)."""
    buf = oiio.ImageBuf(str(path))
    return [oiio.ImageBuf(str(path), 0, m).get_pixels(oiio.FLOAT) for m in range(buf.nmiplevels)]


def test_cli_choices_are_the_library_tables():
    assert cli_texture.MIP_RULE_CHOICES == MIP_RULES
    assert cli_texture.CODEC_CHOICES == CODECS
    assert cli_texture.QUALITY_CHOICES == QUALITY
    assert cli_texture.FILTER_CHOICES == RESIZE_FILTERS
    assert cli_texture.WRAP_CHOICES == tuple(WRAPS)


def test_level_sizes_halve_rounding_down():
    assert level_sizes(5, 3) == [(5, 3), (2, 1), (1, 1)]
    assert len(level_sizes(4096, 4096)) == 13


def test_color_is_filtered_in_linear_light(tmp_path):
    # A black/white checker: its 1x1 level is half the light, sRGB 0.735, not the 0.5 of filtering sRGB codes.
    checker = (np.indices((8, 8)).sum(axis=0) % 2).astype(np.float32)[..., None].repeat(3, axis=2)
    path = tmp_path / "c.exr"
    write_texture(path, TextureImage(checker, "srgb_texture", "color"), TextureSettings(filtername="box"))
    last = _levels(path)[-1]
    assert last.shape == (1, 1, 3)
    np.testing.assert_allclose(last[0, 0], 0.5, atol=2e-3)  # the EXR stores linear light
    tx = tmp_path / "c.tx"
    write_texture(tx, TextureImage(checker, "srgb_texture", "color"), TextureSettings(filtername="box"))
    np.testing.assert_allclose(_levels(tx)[-1][0, 0], 0.7353, atol=3 / 255)  # 8-bit TX: sRGB of it


def test_normals_are_renormalized_and_toksvig_widens_roughness():
    # Columns alternate between two normals 2*theta apart: level 1 averages them to length cos(theta).
    theta = 0.5
    n = np.zeros((4, 4, 3), np.float32)
    n[..., 0] = np.where(np.arange(4) % 2 == 0, np.sin(theta), -np.sin(theta))
    n[..., 2] = np.cos(theta)
    levels, lengths = mip_chain(n, "normal", filtername="box")
    np.testing.assert_allclose(np.linalg.norm(levels[1], axis=-1), 1.0, atol=1e-6)
    np.testing.assert_allclose(levels[1][..., 2], 1.0, atol=1e-6)
    np.testing.assert_allclose(lengths[1], np.cos(theta), atol=1e-6)
    rough = toksvig_roughness(lengths, 0.3)
    s2 = (1 - np.cos(theta)) / np.cos(theta)
    np.testing.assert_allclose(rough[0], 0.3, atol=1e-6)
    np.testing.assert_allclose(rough[1], (0.3**4 + 2 * s2) ** 0.25, atol=1e-5)


def test_ids_are_never_blended():
    rng = np.random.default_rng(1)
    ids = rng.integers(0, 5, (64, 64, 1)).astype(np.float32) / 4
    levels, _ = mip_chain(ids, "nearest")
    for level in levels:
        assert set(np.unique(level)) <= set(np.unique(ids))


def test_alpha_test_coverage_is_kept_per_level():
    rng = np.random.default_rng(2)
    alpha = (rng.random((256, 256)) < 0.3).astype(np.float32)  # sparse leaves: 30% pass at 0.5
    image = np.dstack([np.ones((256, 256, 3), np.float32), alpha])
    kept, _ = mip_chain(image, "color", alpha_cutoff=0.5)
    plain, _ = mip_chain(image, "color")
    for level_kept in kept[1:6]:
        assert abs((level_kept[..., 3] > 0.5).mean() - 0.3) < 0.03
    assert (plain[3][..., 3] > 0.5).mean() < 0.1  # without it the leaves vanish


@pytest.mark.parametrize("codec, min_psnr", [("bc1", 30), ("bc3", 30), ("bc7", 40), ("bc4", 45), ("bc5", 45)])
def test_dds_blocks_decode_with_two_independent_decoders(tmp_path, codec, min_psnr):
    import texture2ddecoder

    picture = _picture()
    channels = BLOCK_CODECS[codec].channels
    source = picture[..., :channels] if channels < 3 else picture
    path = tmp_path / "t.dds"
    info = write_texture(path, TextureImage(source, "Raw", "data"), TextureSettings(codec=codec))
    assert info["codec"] == codec and info["levels"] == "9"
    levels = _levels(path)
    assert len(levels) == 9 and levels[-1].shape[:2] == (1, 1)
    n = min(levels[0].shape[2], source.shape[2])
    psnr = _psnr(levels[0][..., :n], source[..., :n])
    assert psnr > min_psnr, psnr
    # texture2ddecoder (Perfare's decoders, BGRA out) reads the same blocks from the file's first level.
    data = path.read_bytes()[148 : 148 + 64 * 64 * BLOCK_CODECS[codec].block_bytes]
    decoded = np.frombuffer(getattr(texture2ddecoder, f"decode_{codec}")(data, 256, 256), np.uint8)
    bgra = decoded.reshape(256, 256, 4).astype(np.float32) / 255
    rgba = bgra[..., [2, 1, 0, 3]]
    # BC1/BC3 interpolation may round either way (both decoders are within the format's tolerance).
    np.testing.assert_allclose(rgba[..., :n], levels[0][..., :n], atol=2.5 / 255)


def test_bc6h_keeps_hdr_values(tmp_path):
    hdr = _picture() * np.float32(20.0)
    path = tmp_path / "h.dds"
    info = write_texture(path, TextureImage(hdr, "lin_rec709", "color"), TextureSettings())
    assert info["codec"] == "bc6h"
    decoded = _levels(path)[0]
    assert decoded.max() > 15
    rel = np.abs(decoded - hdr) / np.maximum(hdr, 0.5)
    assert np.median(rel) < 0.02


def test_srgb_formats_follow_the_color_space(tmp_path):
    color, data = tmp_path / "c.dds", tmp_path / "d.dds"
    write_texture(color, TextureImage(_picture(64), "srgb_texture", "color"), TextureSettings())
    write_texture(data, TextureImage(_picture(64), "Raw", "data"), TextureSettings(codec="bc7"))
    dxgi = [struct.unpack_from("<I", p.read_bytes(), 128)[0] for p in (color, data)]
    assert dxgi == [99, 98]  # BC7_UNORM_SRGB, BC7_UNORM
    ktx = tmp_path / "c.ktx2"
    write_texture(ktx, TextureImage(_picture(64), "srgb_texture", "color"), TextureSettings(codec="bc7"))
    header = read_header(ktx.read_bytes())
    assert (header.vk_format, header.transfer, header.levels) == (146, 2, 7)


@pytest.mark.external
@needs_node
@pytest.mark.parametrize("codec, min_psnr", [("uastc", 48), ("etc1s", 35)])
def test_basis_ktx2_decodes_with_the_reference_transcoder(tmp_path, codec, min_psnr):
    picture = _picture()
    path = tmp_path / "t.ktx2"
    write_texture(path, TextureImage(picture, "Raw", "data"), TextureSettings(codec=codec))
    out = tmp_path / "t.rgba"
    run = subprocess.run(
        [NODE, str(TOOLS / "ktx2.mjs"), str(path), str(out)], capture_output=True, text=True, check=True
    )
    facts = json.loads(run.stdout)
    assert facts["levels"] == 9 and facts["transfer"] == 1  # linear: data
    assert facts["supercompression"] == (2 if codec == "uastc" else 1)  # Zstandard / BasisLZ
    rgba = np.frombuffer(out.read_bytes(), np.uint8).reshape(256, 256, 4).astype(np.float32) / 255
    psnr = _psnr(rgba[..., :3], picture)
    assert psnr > min_psnr, psnr


@pytest.mark.external
@needs_node
def test_bcn_ktx2_container_reads_with_ktx_parse(tmp_path):
    path = tmp_path / "n.ktx2"
    write_texture(path, TextureImage(_picture(128), "Raw", "normal"), TextureSettings(codec="bc5"))
    run = subprocess.run([NODE, str(TOOLS / "ktx2.mjs"), str(path)], capture_output=True, text=True, check=True)
    facts = json.loads(run.stdout)
    assert facts["vkFormat"] == 141 and facts["colorModel"] == 132 and facts["transfer"] == 1
    assert facts["levelBytes"][:3] == [32 * 32 * 16, 16 * 16 * 16, 8 * 8 * 16]


def test_tx_opens_in_the_texture_system_with_its_mips(tmp_path):
    picture = _picture(128)
    path = tmp_path / "t.tx"
    write_texture(path, TextureImage(picture, "srgb_texture", "color"), TextureSettings())
    ts = oiio.TextureSystem(shared=False)
    spec = ts.imagespec(str(path), 0)
    assert (spec.tile_width, spec.getattribute("textureformat")) == (64, "Plain Texture")
    levels = _levels(path)
    assert len(levels) == 8 and levels[-1].shape[:2] == (1, 1)
    opt = oiio.TextureOpt()
    # A lookup whose footprint covers the whole texture reads its 1x1 level (the mean in linear light).
    coarse = ts.texture(str(path), opt, 0.5, 0.5, 1.0, 0.0, 0.0, 1.0, 3)
    np.testing.assert_allclose(coarse, levels[-1][0, 0], atol=2e-3)
    fine = ts.texture(str(path), opt, 0.5 / 128, 0.5 / 128, 1e-4, 0.0, 0.0, 1e-4, 3)
    np.testing.assert_allclose(fine, levels[0][0, 0], atol=0.02)  # bicubic at a texel centre


@pytest.mark.parametrize("rule, colorspace", [("color", "lin_rec709"), ("normal", "Raw")])
def test_tx_records_what_maketx_records(tmp_path, rule, colorspace):
    """oiio:SHA-1 (duplicates load once), oiio:AverageColor and a Software naming OpenImageIO first (the
    ImageCache ignores the hints otherwise), from both writers: make_texture (scene-linear color) and
    texbake's own levels (normals)."""
    picture = _picture(64)
    path = tmp_path / "t.tx"
    write_texture(path, TextureImage(picture, colorspace, rule, normal_encoded=True), TextureSettings())
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    top = inp.read_image("float")
    inp.close()
    assert spec.getattribute("Software").startswith("OpenImageIO")
    average = np.array(spec.getattribute("oiio:AverageColor").split(","), float)
    np.testing.assert_allclose(average, top.reshape(-1, 3).mean(axis=0), atol=2e-3)
    assert len(spec.getattribute("oiio:SHA-1")) == 40


def test_outputs_are_deterministic(tmp_path):
    image = TextureImage(_picture(128), "srgb_texture", "color")
    for ext in ("tx", "exr", "dds", "ktx2"):
        a, b = tmp_path / f"a.{ext}", tmp_path / f"b.{ext}"
        write_texture(a, image, TextureSettings())
        write_texture(b, image, TextureSettings())
        assert a.read_bytes() == b.read_bytes(), ext


def test_convert_cli_end_to_end(tmp_path):
    src = tmp_path / "albedo.png"
    oiio.ImageBuf(_picture()).write(str(src), "uint8")
    before = src.read_bytes()
    result = CliRunner().invoke(cli, ["texture", "convert", str(src), "-o", str(tmp_path / "a.dds"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)[0]
    assert (report["codec"], report["levels"], report["transfer"]) == ("bc7", "9", "sRGB")
    decoded = _levels(tmp_path / "a.dds")[0][..., :3]
    assert _psnr(decoded, read_image(src)[0]) > 40
    assert src.read_bytes() == before


def test_convert_normal_map_with_toksvig(tmp_path):
    y, x = np.mgrid[0:128, 0:128]
    n = np.dstack([0.6 * np.sin(x / 1.5), np.zeros_like(x), np.ones_like(x)]).astype(np.float32)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    src = tmp_path / "n.png"
    oiio.ImageBuf(n * 0.5 + 0.5).write(str(src), "uint8")
    args = [
        "texture",
        "convert",
        str(src),
        "--kind",
        "normal",
        "-o",
        str(tmp_path / "n.exr"),
        "--toksvig",
        str(tmp_path / "r.exr"),
        "--roughness",
        "0.25",
        "--filter",
        "box",
    ]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    for level in _levels(tmp_path / "n.exr")[1:]:
        decoded = level[..., :3] * 2 - 1
        np.testing.assert_allclose(np.linalg.norm(decoded, axis=-1), 1.0, atol=0.02)
    rough = [level.mean() for level in _levels(tmp_path / "r.exr")]
    assert abs(rough[0] - 0.25) < 2e-3 and rough[-1] > rough[2] > rough[0] + 0.1


@pytest.mark.parametrize(
    "args, message",
    [
        (["-o", "{tmp}/x.png", "--codec", "bc7"], "'.png' files take no codec"),
        (["-o", "{tmp}/x.dds", "--codec", "uastc"], "'dds' files take bc1"),
        (["-o", "{tmp}/x.dds", "--alpha-cutoff", "0.5"], "alpha_cutoff needs an alpha channel"),
        (["-o", "{tmp}/x.exr", "--toksvig", "{tmp}/r.exr"], "is not a normal map"),
        (["-o", "{tmp}/x.bmp"], "unsupported format '.bmp'"),
        (["-o", "{tmp}/x.dds", "--colorspace", "nope"], "unknown color space 'nope'"),
    ],
)
def test_convert_refuses_bad_options_with_exit_2(tmp_path, args, message):
    src = tmp_path / "a.png"
    oiio.ImageBuf(_picture(32)).write(str(src), "uint8")
    full = ["texture", "convert", str(src), *[a.format(tmp=tmp_path) for a in args]]
    result = CliRunner().invoke(cli, full)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]


def test_convert_missing_source_is_exit_2(tmp_path):
    result = CliRunner().invoke(cli, ["texture", "convert", str(tmp_path / "no.png"), "-o", str(tmp_path / "x.dds")])
    assert result.exit_code == 2 and "does not exist" in result.output


def test_job_writes_engine_textures(tmp_path, write_config, box_obj):
    config = write_config(
        """
        version: 1
        meshes: [{path: box.obj}]
        uv: {mode: unwrap}
        textures:
          wood: {type: wood}
        bake:
          resolution: 128
          maps:
            - {type: albedo, texture: wood, output: "{mesh}_albedo.ktx2"}
            - {type: albedo, texture: wood, output: "{mesh}_albedo.dds"}
            - {type: albedo, texture: wood, output: "{mesh}_albedo.png", encoding: {mips: false}}
            - {type: normal, space: tangent, output: "{mesh}_normal.dds"}
            - {type: id, output: "{mesh}_id.tx"}
            - {type: position, output: "{mesh}_position.exr", encoding: {filter: box}}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--quiet"])
    assert result.exit_code == 0, result.output
    header = read_header((tmp_path / "box_albedo.ktx2").read_bytes())
    assert (header.vk_format, header.levels, header.transfer) == (0, 8, 2)  # Basis, 128 -> 1, sRGB
    albedo = _levels(tmp_path / "box_albedo.dds")
    png = read_image(tmp_path / "box_albedo.png")[0]
    assert len(albedo) == 8 and _psnr(albedo[0][..., :3], png) > 38  # BC7 of the same stored texels
    normal = _levels(tmp_path / "box_normal.dds")
    assert normal[0].shape[2] == 2  # BC5: X and Y
    ids = _levels(tmp_path / "box_id.tx")
    assert len(ids) == 8 and set(np.unique(ids[3])) <= set(np.unique(ids[0]))  # point-sampled
    assert len(_levels(tmp_path / "box_position.exr")) == 8


def test_validate_refuses_a_codec_the_format_cannot_hold(write_config, box_obj):
    config = write_config(
        """
        version: 1
        meshes: [{path: box.obj}]
        bake:
          maps: [{type: ao, output: ao.png, encoding: {codec: bc4}}]
        """
    )
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2
    assert "encoding.codec 'bc4' cannot be written to ao.png: '.png' files take no codec" in result.output


def test_format_codec_tables_agree():
    from texbake.io.formats import TEXTURE_CODECS
    from texbake.outputs.containers import TEXTURE_FORMATS

    assert TEXTURE_CODECS == {f".{name}": TEXTURE_FORMATS[name].codecs for name in ("dds", "ktx2")}


def test_color_conversion_in_parallel_blocks_equals_one_call():
    from texbake.io.color import _processor, config_source, convert

    pixels = np.random.default_rng(3).random((700, 1000, 3)).astype(np.float32)  # > one block
    reference = pixels.reshape(-1, 3).copy()
    _processor(config_source(None), "srgb_texture", "lin_rec709").applyRGB(reference)
    assert np.array_equal(convert(pixels, "srgb_texture", "lin_rec709").reshape(-1, 3), reference)


def test_convert_resize_follows_the_rule(tmp_path):
    ids = np.repeat(np.repeat(np.arange(16, dtype=np.float32).reshape(4, 4) / 15, 32, 0), 32, 1)[..., None]
    src = tmp_path / "ids.png"
    oiio.ImageBuf(np.ascontiguousarray(ids)).write(str(src), "uint8")
    for kind, name in (("nearest", "n.exr"), ("data", "d.exr")):
        args = ["texture", "convert", str(src), "-o", str(tmp_path / name), "--kind", kind, "--resize", "50x30"]
        result = CliRunner().invoke(cli, args)
        assert result.exit_code == 0, result.output
    point, filtered = _levels(tmp_path / "n.exr"), _levels(tmp_path / "d.exr")
    assert point[0].shape[:2] == (30, 50) and len(point) == 6  # 50x30 -> 25x15 -> ... -> 1x1

    def off_grid(values: np.ndarray) -> np.ndarray:  # distance from the nearest of the 16 IDs (8-bit steps)
        return np.abs(values * 15 - np.round(values * 15))

    assert off_grid(point[0]).max() < 0.01  # IDs stay IDs
    assert off_grid(filtered[0]).max() > 0.2  # data is blended
    bad = CliRunner().invoke(cli, ["texture", "convert", str(src), "-o", str(tmp_path / "x.exr"), "--resize", "0"])
    assert bad.exit_code == 2 and "--resize" in bad.output


@pytest.mark.parametrize("content", [b"garbage", b""])
def test_convert_unreadable_source_is_exit_2(tmp_path, content):
    src = tmp_path / "bad.png"
    src.write_bytes(content)
    result = CliRunner().invoke(cli, ["texture", "convert", str(src), "-o", str(tmp_path / "x.dds")])
    assert result.exit_code == 2 and "bad.png: cannot open image" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.png"]
