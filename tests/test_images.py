"""Image I/O through OIIO and color conversion through OCIO."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from texbake.errors import InputError, JobError
from texbake.io.atomic import OutputSet
from texbake.io.color import convert
from texbake.io.images import read_image, read_info, write_image


def srgb_encode(x):
    """The sRGB OETF (IEC 61966-2-1), for an independent check of OCIO."""
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


@pytest.fixture
def ramp():
    rng = np.random.default_rng(3)
    return rng.random((5, 7, 3)).astype(np.float32)


@pytest.mark.parametrize("pixel_type, step", [("uint8", 255), ("uint16", 65535)])
def test_png_round_trip_quantizes_to_nearest_step(tmp_path, ramp, pixel_type, step):
    path = tmp_path / "a.png"
    write_image(path, ramp, pixel_type=pixel_type)
    back, info = read_image(path)
    assert info.pixel_type == pixel_type and (info.width, info.height, info.channels) == (7, 5, 3)
    np.testing.assert_allclose(back, np.round(ramp * step) / step, atol=1e-6)


@pytest.mark.parametrize("compression", ["zip", "piz", "dwaa", "none"])
@pytest.mark.parametrize("pixel_type", ["half", "float"])
def test_exr_round_trip(tmp_path, pixel_type, compression):
    data = np.random.default_rng(1).normal(size=(16, 16, 3)).astype(np.float32) * 10
    path = tmp_path / "a.exr"
    write_image(path, data, pixel_type=pixel_type, compression=compression)
    back, info = read_image(path)
    assert info.pixel_type == pixel_type and info.metadata["compression"] == compression
    if compression == "dwaa":  # lossy
        assert np.abs(back - data).max() < 0.1 * np.abs(data).max()
    elif pixel_type == "float":
        assert np.array_equal(back, data)
    else:
        assert np.array_equal(back, data.astype(np.float16).astype(np.float32))


def test_metadata_and_colorspace_are_recorded(tmp_path, ramp):
    path = tmp_path / "a.png"
    write_image(path, ramp, pixel_type="uint8", colorspace="srgb_texture", metadata={"texbake:config_hash": "abc"})
    info = read_info(path)
    assert info.metadata["texbake:config_hash"] == "abc"
    assert info.colorspace is not None and "srgb" in info.colorspace.lower()


def test_writes_are_deterministic(tmp_path, ramp):
    digests = set()
    for name in ("a.exr", "b.exr"):
        write_image(tmp_path / name, ramp, pixel_type="half", compression="zip", metadata={"Software": "texbake"})
        digests.add(hashlib.sha256((tmp_path / name).read_bytes()).hexdigest())
    assert len(digests) == 1


def test_ocio_srgb_matches_the_standard_curve():
    x = np.linspace(0, 1, 1001, dtype=np.float32)[:, None].repeat(3, axis=1)
    encoded = convert(x, "lin_rec709", "srgb_texture")
    np.testing.assert_allclose(encoded, srgb_encode(x), atol=2e-5)
    np.testing.assert_allclose(convert(encoded, "srgb_texture", "lin_rec709"), x, atol=5e-5)


def test_gray_and_alpha_channels(tmp_path):
    ga = np.array([[[0.5, 0.25]]], np.float32)
    out = convert(ga, "lin_rec709", "srgb_texture")
    assert out[0, 0, 1] == 0.25  # alpha untouched
    np.testing.assert_allclose(out[0, 0, 0], srgb_encode(0.5), atol=2e-5)


def test_unreadable_image_names_the_file(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(InputError, match="bad.png"):
        read_image(bad)


def test_failed_write_leaves_nothing(tmp_path, ramp):
    with pytest.raises(JobError, match="a.xyz"):
        write_image(tmp_path / "a.xyz", ramp, pixel_type="uint8")
    assert list(tmp_path.iterdir()) == []


def test_output_set_is_all_or_nothing(tmp_path):
    existing = tmp_path / "keep.txt"
    existing.write_text("old")
    with pytest.raises(RuntimeError):
        with OutputSet() as out:
            out.path(existing).write_text("new")
            out.path(tmp_path / "new.txt").write_text("x")
            raise RuntimeError("job failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    assert existing.read_text() == "old"
    with OutputSet() as out:
        out.path(existing).write_text("new")
    assert existing.read_text() == "new"
    assert oct(existing.stat().st_mode & 0o777) != oct(0o600)


@pytest.mark.parametrize(
    "name, encoded, linear",
    [
        ("linear", 0.5, 0.5),
        ("Linear", 0.5, 0.5),
        ("sRGB", 0.5, ((0.5 + 0.055) / 1.055) ** 2.4),
        ("raw", 0.5, 0.5),
        ("Rec709", 0.5, ((0.5 + 0.099) / 1.099) ** (1 / 0.45)),
        ("Rec709", 0.9, ((0.9 + 0.099) / 1.099) ** (1 / 0.45)),
    ],
)
def test_oiio_color_space_names_are_accepted(name, encoded, linear):
    """OIIO's everyday names work with OCIO's built-in config: aliases of its spaces, and Rec709 (the camera
    OETF) added as an OCIO space; the values are the published transfer functions."""
    from texbake.io.color import LINEAR, colorspace_problem, convert

    assert colorspace_problem(name) is None
    got = convert(np.full((1, 3), encoded, np.float32), name, LINEAR)[0, 0]
    assert got == pytest.approx(linear, rel=1e-4)
    back = convert(np.full((1, 3), linear, np.float32), LINEAR, name)[0, 0]
    assert back == pytest.approx(encoded, rel=1e-4)


def test_unknown_color_space_lists_the_real_names_and_the_aliases():
    from texbake.io.color import colorspace_problem

    problem = colorspace_problem("srgbb")
    assert "did you mean" in problem and "lin_rec709" not in problem.split("known:")[0]
    assert "Linear Rec.709 (sRGB)" in problem and "sRGB" in problem.split("OIIO's")[1]
