"""Procedural patterns and graph nodes: exact values, composition, and YAML to image."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.config import load_job
from texbake.errors import ConfigError, TexbakeError
from texbake.io.color import convert
from texbake.io.images import read_image
from texbake.textures import evaluate_texture, parse_node
from texbake.textures.graph import Samples, coordinates

ROOT = Path(__file__).resolve().parents[1]
BLACK, WHITE = [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]


def ev(spec, uv=None, **kw):
    return evaluate_texture(spec, uv=None if uv is None else np.asarray(uv, float), **kw)


def test_checker_cells():
    uv = [[0.05, 0.05], [0.3, 0.05], [0.3, 0.3], [0.05, 0.3], [0.99, 0.99]]
    out = ev({"type": "checker", "scale": [4, 4], "colors": [BLACK, WHITE]}, uv)
    assert out[:, 0].tolist() == [0, 1, 0, 1, 0]  # colors[0] at UV (0, 0)


def test_checker3d_parity():
    p = np.array([[0.1, 0.1, 0.1], [0.6, 0.1, 0.1], [0.6, 0.6, 0.1], [0.6, 0.6, 0.6], [-0.1, 0.1, 0.1]])
    out = evaluate_texture({"type": "checker3d", "scale": 2, "colors": [BLACK, WHITE]}, position=p)
    assert out[:, 0].tolist() == [0, 1, 0, 1, 1]


def test_tiles_mortar():
    spec = {
        "type": "tiles",
        "scale": [2, 2],
        "mortar": 0.1,
        "tile_color": WHITE,
        "mortar_color": BLACK,
        "color_variation": 0,
    }
    # Tile cells are 0.5 wide; mortar is 0.05 of a tile at each side (0.025 in UV).
    out = ev(spec, [[0.25, 0.25], [0.51, 0.25], [0.25, 0.49], [0.1, 0.1], [0.024, 0.3]])
    assert out[:, 0].tolist() == [1, 0, 0, 1, 0]


def test_bricks_odd_rows_shift_by_half():
    spec = {
        "type": "bricks",
        "scale": [2, 4],
        "mortar": 0.2,
        "brick_color": WHITE,
        "mortar_color": BLACK,
        "color_variation": 0,
    }
    # Row 0 (v in [0, .25)) has a joint at u = 0.5; row 1 is shifted by half a brick: joints at 0.25, 0.75.
    row0 = ev(spec, [[0.5, 0.125], [0.25, 0.125]])[:, 0]
    row1 = ev(spec, [[0.5, 0.375], [0.25, 0.375], [0.75, 0.375]])[:, 0]
    assert row0.tolist() == [0, 1] and row1.tolist() == [1, 0, 0]
    # Horizontal mortar between rows.
    assert ev(spec, [[0.3, 0.25]])[0, 0] == 0


def test_circular_tiles():
    spec = {"type": "circular_tiles", "scale": [1, 1], "radius": 0.3, "tile_color": WHITE, "mortar_color": BLACK}
    assert ev(spec, [[0.5, 0.5], [0.5, 0.79], [0.5, 0.81], [0.05, 0.05]])[:, 0].tolist() == [1, 1, 0, 0]


def test_octagonal_tiles():
    spec = {
        "type": "octagonal_tiles",
        "scale": [1, 1],
        "corner": 0.3,
        "mortar": 0.04,
        "tile_color": [1, 0, 0],
        "square_color": [0, 1, 0],
        "mortar_color": [0, 0, 1],
    }
    out = ev(spec, [[0.5, 0.5], [0.02, 0.02], [0.5, 0.005]])
    assert out.tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1]]  # octagon, corner square, edge mortar


@pytest.mark.parametrize(
    "interpolation, expect",
    [
        ("linear", [0.0, 0.125, 0.5, 1.0, 1.0]),
        ("constant", [0.0, 0.0, 0.5, 1.0, 1.0]),
        ("smooth", [0.0, 0.5 * 0.15625, 0.5, 1.0, 1.0]),  # smoothstep(0.25) = 0.15625
    ],
)
def test_ramp(interpolation, expect):
    stops = [[0.0, BLACK], [0.5, [0.5] * 3], [1.0, WHITE]]
    got = [
        ev({"type": "ramp", "input": x, "stops": stops, "interpolation": interpolation}, [[0.0, 0.0]])[0, 0]
        for x in (-1.0, 0.125, 0.5, 1.0, 1.5)
    ]
    np.testing.assert_allclose(got, expect, atol=1e-12)


def test_mix_multiply_add_remap():
    uv = [[0.1, 0.1]]
    assert ev({"type": "mix", "a": [1, 0, 0], "b": [0, 0, 1], "factor": 0.25}, uv).tolist() == [[0.75, 0, 0.25]]
    assert ev({"type": "multiply", "a": [0.5, 1, 2], "b": 0.5}, uv).tolist() == [[0.25, 0.5, 1.0]]
    assert ev({"type": "add", "a": [0.5, 1, 2], "b": [1, 1, 1]}, uv).tolist() == [[1.5, 2, 3]]
    assert ev({"type": "remap", "input": 0.0, "from_range": [-1, 1], "to_range": [10, 20]}, uv).tolist() == [[15.0]]
    assert ev({"type": "remap", "input": 5.0, "from_range": [-1, 1]}, uv).tolist() == [[1.0]]
    assert ev({"type": "remap", "input": 5.0, "from_range": [-1, 1], "clamp": False}, uv).tolist() == [[3.0]]


def test_mix_by_a_mask_texture():
    spec = {
        "type": "mix",
        "a": BLACK,
        "b": WHITE,
        "factor": {"type": "checker", "scale": [2, 1], "colors": [BLACK, WHITE]},
    }
    assert ev(spec, [[0.25, 0.5], [0.75, 0.5]])[:, 0].tolist() == [0, 1]


def test_slope_blends_by_n_dot_omega():
    normals = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0.6, 0.8], [0, 0, -1.0]])
    spec = {"type": "slope", "flat": WHITE, "slope": BLACK, "direction": [0, 0, 2]}
    out = evaluate_texture(spec, uv=np.zeros((4, 2)), normal=normals)[:, 0]
    np.testing.assert_allclose(out, [1.0, 0.0, 0.8, 0.0])
    out = evaluate_texture({**spec, "exponent": 2}, uv=np.zeros((4, 2)), normal=normals)[:, 0]
    np.testing.assert_allclose(out, [1.0, 0.0, 0.64, 0.0])


def test_transform_is_scale_then_rotate_then_offset():
    node = parse_node({"type": "checker", "transform": {"scale": [2, 3], "rotate": 90, "offset": [0.5, 0]}})
    pts, deriv = coordinates(node, Samples(uv=np.array([[1.0, 1.0]]), duv=np.array([[0.1, 0, 0, -0.1]])))
    np.testing.assert_allclose(pts, [[0.5 - 3.0, 2.0]], atol=1e-12)  # (2, 3) rotated by 90 degrees: (-3, 2)
    np.testing.assert_allclose(deriv, [[[0.0, 0.2], [0.3, 0.0]]], atol=1e-12)
    node3 = parse_node({"type": "checker3d", "transform": {"rotate": [90, 0, 0]}})
    pts, _ = coordinates(node3, Samples(position=np.array([[0.0, 1.0, 0.0]])))
    np.testing.assert_allclose(pts, [[0, 0, 1]], atol=1e-12)


def test_named_references_and_broadcast():
    uv = np.random.default_rng(0).random((10, 2))
    named = {"n": {"type": "fbm", "octaves": 3}, "c": {"type": "checker"}}
    out = evaluate_texture({"type": "multiply", "a": "c", "b": "n"}, uv=uv, textures=named)
    assert out.shape == (10, 3)
    np.testing.assert_allclose(out, evaluate_texture(named["c"], uv=uv) * evaluate_texture(named["n"], uv=uv))


def test_invalid_node_is_a_config_error():
    with pytest.raises(ConfigError, match="scael"):
        evaluate_texture({"type": "checker", "scael": 2}, uv=np.zeros((1, 2)))


def test_missing_coordinates_are_reported():
    with pytest.raises(
        TexbakeError, match=r"^checker3d texture reads 'position' coordinates, which are not available here$"
    ):
        evaluate_texture({"type": "checker3d"}, uv=np.zeros((1, 2)))


# Through configs ---------------------------------------------------------------------


def job_with(textures: str, tmp_path, write_config) -> Path:
    (tmp_path / "plane.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    return write_config(
        f"""
        version: 1
        meshes: [{{path: plane.obj}}]
        uv: {{mode: existing}}
        textures:
        {textures}
        bake:
          resolution: 256
          margin: 0
          maps: [{{type: albedo, texture: t, output: t.exr, pixel_type: float}}]
          mesh_output: null
        """
    )


def test_cycle_in_texture_graph_is_an_error(tmp_path, write_config):
    config = job_with(
        "  t: {type: mix, a: u, b: 0.0}\n          u: {type: multiply, a: t, b: 1.0}", tmp_path, write_config
    )
    with pytest.raises(ConfigError, match=r"texture graph has a cycle: t -> u -> t"):
        load_job(config)


def test_unknown_reference_and_nested_typo(tmp_path, write_config):
    config = job_with("  t: {type: mix, a: grid, b: 0.0}\n          grid2: {type: checker}", tmp_path, write_config)
    with pytest.raises(ConfigError, match=r"textures\.t\.a: no texture named 'grid'; did you mean 'grid2'\?"):
        load_job(config)
    config = job_with("  t: {type: mix, a: {type: checker, scael: 2}, b: 0.0}", tmp_path, write_config)
    with pytest.raises(ConfigError, match=r"textures\.t\.a\.scael: unknown key 'scael'; did you mean 'scale'\?"):
        load_job(config)


def test_baked_noise_keeps_no_octave_above_nyquist(tmp_path, write_config):
    # 64 noise cells over 256 texels: octave 0 is at 0.25 cycles per texel, octave 1 at Nyquist.
    config = job_with("  t: {type: fbm, octaves: 10, transform: {scale: 64}}", tmp_path, write_config)
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    baked, _ = read_image(tmp_path / "t.exr")
    u = (np.arange(256) + 0.5) / 256
    uu, vv = np.meshgrid(u, 1 - u)
    one_octave = evaluate_texture(
        {"type": "perlin", "transform": {"scale": 64}}, uv=np.column_stack([uu.ravel(), vv.ravel()])
    )
    np.testing.assert_allclose(baked[..., 0].ravel(), one_octave[:, 0], atol=1e-6)


def test_texture_render_yaml_to_image(tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text("type: checker\nscale: [2, 2]\ncolors: [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]\n")
    out = tmp_path / "c.png"
    result = CliRunner().invoke(cli, ["texture", "render", str(spec), "-o", str(out), "--size", "8x4"])
    assert result.exit_code == 0, result.output
    img, info = read_image(out)
    assert (info.width, info.height) == (8, 4)
    gray = round(float(convert(np.array([[0.5, 0.5, 0.5]], np.float32), "lin_rec709", "srgb_texture")[0, 0]) * 255)
    # Row 0 is the top (v in the upper cell row): cell (0, 1) has parity 1 -> gray.
    expect = np.array([[1, 1, 1, 1, 0, 0, 0, 0]] * 2 + [[0, 0, 0, 0, 1, 1, 1, 1]] * 2) * gray
    np.testing.assert_array_equal(np.round(img[..., 0] * 255), expect)


def test_texture_render_frames(tmp_path):
    spec = tmp_path / "n.yaml"
    spec.write_text("type: remap\ninput: {type: perlin, transform: {scale: 4}}\n")
    result = CliRunner().invoke(
        cli,
        [
            "texture",
            "render",
            str(spec),
            "-o",
            str(tmp_path / "n_{frame:02d}.exr"),
            "--size",
            "16",
            "--frames",
            "1-3",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    frames = json.loads(result.output)
    assert [f["frame"] for f in frames] == [1, 2, 3]
    images = [read_image(tmp_path / f"n_{k:02d}.exr")[0] for k in (1, 2, 3)]
    assert images[0].shape == (16, 16, 1) and not np.allclose(images[0], images[1])


def test_texture_render_errors(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text("type: checkr\n")
    result = CliRunner().invoke(cli, ["texture", "render", str(spec), "-o", str(tmp_path / "x.png")])
    assert result.exit_code == 2
    assert "bad.yaml:1:7: type: unknown type 'checkr'; did you mean 'checker'?" in result.output.replace(
        str(tmp_path) + "/", ""
    )
    assert not (tmp_path / "x.png").exists()


def test_contact_sheet_of_the_examples(tmp_path):
    specs = sorted(str(p) for p in (ROOT / "examples" / "textures").glob("*.yaml"))
    assert len(specs) >= 20
    out = tmp_path / "sheet.png"
    result = CliRunner().invoke(cli, ["texture", "sheet", *specs, "-o", str(out), "--size", "32", "--columns", "6"])
    assert result.exit_code == 0, result.output
    img, _ = read_image(out)
    rows = -(-len(specs) // 6)
    assert img.shape == (8 + rows * (32 + 24 + 8), 8 + 6 * (32 + 8), 3)


@pytest.mark.parametrize(
    "name, pixel_type, channels, colorspace, expect_linear",
    [
        ("a.png", "uint8", 3, None, True),  # 8-bit: sRGB by default
        ("a16.png", "uint16", 1, None, True),  # 16-bit gray: sRGB by default
        ("a.exr", "half", 4, None, False),  # float: linear by default
        ("a.tif", "uint8", 3, "lin_rec709", False),  # declared linear
    ],
)
def test_image_formats_and_default_colorspaces(tmp_path, name, pixel_type, channels, colorspace, expect_linear):
    from texbake.io.images import write_image

    value = 0.5
    write_image(tmp_path / name, np.full((4, 4, channels), value, np.float32), pixel_type=pixel_type)
    spec = {"type": "image", "path": name, "filter": "nearest", "mipmap": "none"}
    if colorspace:
        spec["colorspace"] = colorspace
    out = evaluate_texture(spec, uv=np.array([[0.5, 0.5]]), base_dir=tmp_path)
    assert out.shape == (1, channels)
    stored = np.round(value * (255 if pixel_type == "uint8" else 65535)) / (255 if pixel_type == "uint8" else 65535)
    if pixel_type == "half":
        stored = value
    expect = (
        convert(np.array([[stored] * 3], np.float32), "srgb_texture", "lin_rec709")[0, 0] if expect_linear else stored
    )
    np.testing.assert_allclose(out[0, :3] if channels >= 3 else out[0, :1], expect, atol=2e-5)
    if channels == 4:
        assert out[0, 3] == pytest.approx(value, abs=1e-3)  # alpha is never color-converted


def test_large_texture_baked_small_does_not_alias(tmp_path, write_config):
    from texbake.io.images import write_image

    checker = (np.indices((1024, 1024)).sum(axis=0) % 2).astype(np.float32)[..., None].repeat(3, axis=2)
    write_image(tmp_path / "fine.exr", checker, pixel_type="half")
    means = {}
    for mipmap in ("none", "trilinear"):
        config = job_with(
            f"  t: {{type: image, path: fine.exr, filter: nearest, mipmap: {mipmap}}}", tmp_path, write_config
        )
        config = config.rename(tmp_path / f"{mipmap}.yaml")
        text = (
            config.read_text()
            .replace("resolution: 256", "resolution: 64")
            .replace("output: t.exr", f"output: {mipmap}.exr")
        )
        config.write_text(text)
        assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
        img, _ = read_image(tmp_path / f"{mipmap}.exr")
        means[mipmap] = (img.mean(), img.std())
    # 16 x 16 texels of the texture per bake texel: mipmapping averages them to 0.5.
    assert abs(means["trilinear"][0] - 0.5) < 0.01 and means["trilinear"][1] < 0.01
    # Point sampling lands on texels of one parity only: the whole map aliases to black or white.
    assert abs(means["none"][0] - 0.5) > 0.4


def test_top_level_api():
    import texbake

    out = texbake.evaluate_texture({"type": "perlin", "coords": "position"}, position=np.array([[3.14, 42, 7]]))
    assert out[0, 0] == pytest.approx(0.13691995878400012, abs=1e-12)


def test_triplanar_blends_three_planar_lookups():
    spec = {
        "type": "checker",
        "coords": "triplanar",
        "scale": [2, 2],
        "colors": [BLACK, WHITE],
        "triplanar_sharpness": 1,
    }
    p = np.array([[0.3, 0.1, 0.7]] * 3)
    n = np.array([[1.0, 0, 0], [0, 0, 1.0], [0.6, 0.8, 0]])
    out = evaluate_texture(spec, position=p, normal=n)[:, 0]
    # yz = (0.1, 0.7): cell (0, 1) -> 1; xy = (0.3, 0.1): cell (0, 0) -> 0; zx = (0.7, 0.3): cell (1, 0) -> 1.
    np.testing.assert_allclose(out, [1.0, 0.0, (0.6 * 1 + 0.8 * 1) / 1.4])


@pytest.mark.slow
def test_texture_transfer_to_a_new_layout_looks_the_same(tmp_path, write_config):
    from conftest import shared_mesh

    from texbake.io.meshes import load_mesh

    spot, texture = shared_mesh("spot.obj"), shared_mesh("spot_texture.png")
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: {spot}}}]
        uv: {{mode: unwrap}}
        textures:
          photo: {{type: image, path: {texture}, uv_set: input}}
        bake:
          resolution: 1024
          maps: [{{type: albedo, texture: photo, output: t.exr, pixel_type: float}}]
          mesh_formats: [obj]
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    src, out = load_mesh(spot), load_mesh(tmp_path / "spot_baked.obj")  # face i of one is face i of the other
    rng = np.random.default_rng(0)
    faces = rng.integers(0, len(src.faces), 3000)
    b = rng.dirichlet([1, 1, 1], len(faces))
    uv_in = (b[:, :, None] * src.uv[src.faces[faces]]).sum(axis=1)
    uv_new = (b[:, :, None] * out.uv[out.faces[faces]]).sum(axis=1)
    original = evaluate_texture({"type": "image", "path": str(texture), "mipmap": "none"}, uv=uv_in)
    baked = evaluate_texture({"type": "image", "path": str(tmp_path / "t.exr"), "mipmap": "none"}, uv=uv_new)
    err = np.abs(original - baked).max(axis=1)
    assert np.median(err) < 0.01 and np.mean(err < 0.05) > 0.95


def test_triplanar_reads_a_named_input_on_each_plane():
    """A named checker inside a triplanar node is evaluated per plane (not plane 0's values three times)."""
    named = {"cells": {"type": "checker", "scale": [2, 2], "colors": [BLACK, WHITE]}}
    spec = {"type": "mix", "coords": "triplanar", "a": "cells", "b": "cells", "factor": 0.0, "triplanar_sharpness": 1}
    p = np.array([[0.3, 0.1, 0.7]] * 3)
    n = np.array([[1.0, 0, 0], [0, 0, 1.0], [0.6, 0.8, 0]])
    out = evaluate_texture(spec, position=p, normal=n, textures=named)[:, 0]
    np.testing.assert_allclose(out, [1.0, 0.0, 1.0])


def test_texture_render_of_a_triplanar_node(tmp_path):
    """The render's flat square (position (u, v, 0), normal +z) gives the xy plane's lookup."""
    (tmp_path / "t.yaml").write_text("type: checker\ncoords: triplanar\nscale: [2, 2]\ncolors: [0, 1]\n")
    result = CliRunner().invoke(
        cli,
        [
            "texture",
            "render",
            str(tmp_path / "t.yaml"),
            "-o",
            str(tmp_path / "t.exr"),
            "--size",
            "4",
            "--pixel-type",
            "float",
        ],
    )
    assert result.exit_code == 0, result.output
    pixels, _ = read_image(tmp_path / "t.exr")
    expect = np.array([[1, 1, 0, 0], [1, 1, 0, 0], [0, 0, 1, 1], [0, 0, 1, 1]], np.float32)  # v up, row 0 on top
    np.testing.assert_array_equal(pixels[..., 0], expect)


def test_per_axis_wrap_from_yaml(tmp_path, write_config):
    from texbake.io.images import write_image

    write_image(tmp_path / "t.png", np.zeros((2, 2, 3), np.float32), pixel_type="uint8")
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        uv: {mode: planar}
        textures:
          t: {type: image, path: t.png, wrap: [repeat, clamp]}
        bake:
          resolution: 8
          maps: [{type: albedo, texture: t, output: a.png}]
        """
    )
    assert load_job(config).spec.textures["t"].wrap == ("repeat", "clamp")
