"""Multi-layer EXRs (`bake.layers`), read back with OpenEXR's own reader (channels by name) and OIIO's
ImageInput channel ranges, against the maps' own files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import box_job

from texbake.cli.main import cli
from texbake.io.images import read_image

OpenEXR = pytest.importorskip("OpenEXR", reason="OpenEXR's Python reader (the test extra's openexr)")

pytestmark = pytest.mark.integration

_BAKE = """\
  resolution: 48
  maps:
    - {{type: albedo, texture: wood, output: albedo.exr, pixel_type: float}}
    - {{type: normal, space: object, output: normal.exr, pixel_type: float, float_encoding: raw}}
    - {{type: ao, samples: 8, output: ao.exr, pixel_type: float}}
    - {{type: position, output: position.exr, pixel_type: float}}
  layers:
{layers}
  mesh_formats: []"""


def _bake(tmp_path, layers: str, command: str = "bake"):
    config = box_job(tmp_path, _BAKE.format(layers=layers))
    return CliRunner().invoke(cli, [command, str(config), *(["-q"] if command == "bake" else [])])


def _channels(path) -> tuple[dict[str, np.ndarray], dict]:
    """Every channel of an EXR by name, as OpenEXR reads it, and its header."""
    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: c.pixels for name, c in f.channels().items()}, dict(f.header())


@pytest.mark.slow
def test_layers_hold_each_map_under_houdini_and_nuke_names_as_its_own_file_holds_it(tmp_path):
    layers = "    - {output: '{mesh}_layers.exr', maps: [albedo, normal, ao, {map: position, pixel_type: float}]}"
    result = _bake(tmp_path, layers)
    assert result.exit_code == 0, result.output
    channels, header = _channels(tmp_path / "box_layers.exr")
    assert sorted(channels) == sorted(
        ["albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z", "ao.Y", "P.X", "P.Y", "P.Z"]
    )
    # Half layers but the position, asked float.
    assert {n: str(c.dtype) for n, c in channels.items() if n.startswith("P.")} == dict.fromkeys(
        ("P.X", "P.Y", "P.Z"), "float32"
    )
    assert {str(c.dtype) for n, c in channels.items() if not n.startswith("P.")} == {"float16"}

    def layer(prefix, names):
        return np.stack([channels[f"{prefix}.{c}"].astype(np.float32) for c in names], axis=-1)

    # Each layer is its map's file (float, linear albedo, raw normals): exact for float, half's step for half.
    np.testing.assert_array_equal(layer("P", "XYZ"), read_image(tmp_path / "position.exr")[0])
    for prefix, names, file in (("albedo", "RGB", "albedo.exr"), ("N", "XYZ", "normal.exr"), ("ao", "Y", "ao.exr")):
        own = read_image(tmp_path / file)[0][..., : len(names)]  # the normal file adds a coverage alpha
        np.testing.assert_allclose(layer(prefix, names), own, atol=1e-3, rtol=1e-3, err_msg=prefix)
    normals = layer("N", "XYZ")
    covered = np.linalg.norm(normals, axis=2) > 0.5
    assert covered.mean() > 0.3 and normals.min() < -0.9  # raw [-1, 1] vectors, not n * 0.5 + 0.5
    described = json.loads(header["texbake:layers"])
    assert [(d["name"], d["map"], d["domain"]) for d in described] == [
        ("albedo", "albedo", "color"),
        ("N", "normal", "vector"),
        ("ao", "ao", "unit"),
        ("P", "position", "signed"),
    ]
    assert described[0]["colorspace"] == "lin_rec709"

    # OIIO reads the same values through channel ranges of its first subimage.
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(tmp_path / "box_layers.exr"))
    names = list(inp.spec().channelnames)
    start = names.index("N.X")
    np.testing.assert_array_equal(inp.read_image(0, 0, start, start + 3, "float"), normals)
    inp.close()


@pytest.mark.slow
def test_layer_names_and_a_second_set_and_a_rebake_from_the_cache(tmp_path):
    layers = (
        "    - {output: a.exr, maps: [{map: 2, name: occlusion}, {map: ao, name: ao2, pixel_type: float}]}\n"
        "    - {output: b.exr, maps: [normal]}"
    )
    result = _bake(tmp_path, layers)
    assert result.exit_code == 0, result.output
    a, _ = _channels(tmp_path / "a.exr")
    assert sorted(a) == ["ao2.Y", "occlusion.Y"]
    np.testing.assert_allclose(a["occlusion.Y"], a["ao2.Y"], atol=1e-3)
    first = (tmp_path / "b.exr").read_bytes()
    (tmp_path / "b.exr").unlink()
    assert _bake(tmp_path, layers).exit_code == 0  # put back from the cache
    assert (tmp_path / "b.exr").read_bytes() == first


@pytest.mark.parametrize(
    ("layers", "message"),
    [
        ("    - {output: l.exr, maps: [curvature]}", "bake.layers[0].maps[0].map: no map 'curvature' in bake.maps"),
        ("    - {output: l.exr, maps: [7]}", "bake.layers[0].maps[0].map: no map 7 in bake.maps"),
        ("    - {output: l.png, maps: [ao]}", "bake.layers[0].output: unsupported image format '.png'"),
        ("    - {output: l.exr, maps: [ao, {map: 2}]}", "bake.layers[0].maps[1].name: layer 'ao' is also maps[0]'s"),
        ("    - {output: ao.exr, maps: [ao]}", "bake.layers[0].output: bake.maps[2] writes the same file"),
        ("    - {output: l.exr, maps: [{map: ao, name: '1x'}]}", "bake.layers[0].maps[0].name"),
    ],
)
def test_layer_mistakes_are_config_errors_before_any_work(tmp_path, layers, message):
    result = _bake(tmp_path, layers, "validate")
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not list(tmp_path.glob("*.exr"))
