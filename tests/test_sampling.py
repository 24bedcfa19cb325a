"""Image sampling: exact small cases for every filter, wrap and center convention; OIIO as reference."""

from __future__ import annotations

import numpy as np
import pytest

from texbake.textures.sampling import Centers, MipChain, build_mip_chain, sample_image
from texbake.textures.wrap import Wrap

# 4 x 4 image, one channel: texel (i, j) (column, row from the top) holds 4 j + i.
RAMP = (4 * np.arange(4)[:, None] + np.arange(4)[None, :]).astype(np.float32)[..., None]
CHAIN = MipChain.single(RAMP)


def at(u, v, **kw):
    return float(sample_image(CHAIN, np.array([[u, v]]), **kw)[0, 0])


# Interior point: cell centers put it at x = 4u - 0.5 = 1.1, y = 4(1 - v) - 0.5 = 1.3;
# node centers at x = 3u = 1.2, y = 3(1 - v) = 1.35. The image is linear in (x, y), and
# bilinear, Catmull-Rom and the B-spline all reproduce linear functions exactly: 4y + x.
@pytest.mark.parametrize(
    "filter, centers, expect",
    [
        ("nearest", Centers.CELL, 5.0),  # rounds to texel (1, 1)
        ("bilinear", Centers.CELL, 4 * 1.3 + 1.1),
        ("bicubic", Centers.CELL, 4 * 1.3 + 1.1),
        ("bspline", Centers.CELL, 4 * 1.3 + 1.1),
        ("nearest", Centers.NODE, 5.0),
        ("bilinear", Centers.NODE, 4 * 1.35 + 1.2),
        ("bicubic", Centers.NODE, 4 * 1.35 + 1.2),
        ("bspline", Centers.NODE, 4 * 1.35 + 1.2),
    ],
)
@pytest.mark.parametrize("wrap", list(Wrap))
def test_interior_values(filter, centers, expect, wrap):
    assert at(0.4, 0.55, filter=filter, centers=centers, wrap=(wrap, wrap)) == pytest.approx(expect, abs=1e-5)


# Outside the image, at the centers of texels -1, -2 and 8 of row 1 (cell centers:
# u = (i + 0.5) / 4, v = 1 - 1.5 / 4). Repeat: i mod 4; mirror: period 8 (0 1 2 3 3 2 1 0);
# clamp: the edge texel; border: the border color. Catmull-Rom interpolates, so at a texel
# center it gives the texel too.
BORDER = 100.0
OUTSIDE = {
    # i:       repeat  mirror  clamp   border
    -1: {Wrap.REPEAT: 7, Wrap.MIRROR: 4, Wrap.CLAMP: 4, Wrap.BORDER: BORDER},
    -2: {Wrap.REPEAT: 6, Wrap.MIRROR: 5, Wrap.CLAMP: 4, Wrap.BORDER: BORDER},
    8: {Wrap.REPEAT: 4, Wrap.MIRROR: 4, Wrap.CLAMP: 7, Wrap.BORDER: BORDER},
}


@pytest.mark.parametrize("filter", ["nearest", "bilinear", "bicubic"])
@pytest.mark.parametrize("wrap", list(Wrap))
@pytest.mark.parametrize("i", sorted(OUTSIDE))
def test_wrap_modes_at_texel_centers(filter, wrap, i):
    got = at((i + 0.5) / 4, 1 - 1.5 / 4, filter=filter, wrap=(wrap, wrap), border_color=np.array([BORDER]))
    # Catmull-Rom reads the neighbours too: with border they pull toward the border color
    # only at the border itself, where all four taps of the row are outside.
    assert got == pytest.approx(OUTSIDE[i][wrap], abs=1e-4)


def test_wrap_per_axis():
    # u outside (repeat), v outside (clamp): texel (3, 0) of row "−1" clamped to row 0.
    got = at(-0.125, 1.125, filter="nearest", wrap=(Wrap.REPEAT, Wrap.CLAMP))
    assert got == 3.0


def catmull_rom_kernel(x):
    """Catmull-Rom (a = -0.5) cubic convolution kernel, written as the piecewise polynomial."""
    x = np.abs(x)
    return np.where(x < 1, 1.5 * x**3 - 2.5 * x**2 + 1, np.where(x < 2, -0.5 * x**3 + 2.5 * x**2 - 4 * x + 2, 0.0))


def test_bicubic_is_catmull_rom():
    img = np.random.default_rng(5).random((9, 11, 1)).astype(np.float32)
    chain = MipChain.single(img)
    rng = np.random.default_rng(6)
    uv = np.column_stack([rng.uniform(0.2, 0.8, 200), rng.uniform(0.2, 0.8, 200)])
    got = sample_image(chain, uv, filter="bicubic", wrap=(Wrap.CLAMP, Wrap.CLAMP))[:, 0]
    x, y = uv[:, 0] * 11 - 0.5, (1 - uv[:, 1]) * 9 - 0.5
    expect = np.zeros(len(uv))
    for dj in range(-2, 4):
        for di in range(-2, 4):
            j, i = np.floor(y).astype(int) + dj, np.floor(x).astype(int) + di
            w = catmull_rom_kernel(x - i) * catmull_rom_kernel(y - j)
            expect += w * img[np.clip(j, 0, 8), np.clip(i, 0, 10), 0]
    np.testing.assert_allclose(got, expect, atol=1e-5)


def test_bicubic_overshoots_and_clamp_stops_it():
    step = np.zeros((1, 8, 1), np.float32)
    step[:, 4:] = 1.0
    chain = MipChain.single(step)
    u = (np.linspace(2.5, 5.5, 61) + 0.5) / 8
    uv = np.column_stack([u, np.full_like(u, 0.5)])
    free = sample_image(chain, uv, filter="bicubic", wrap=(Wrap.CLAMP, Wrap.CLAMP))[:, 0]
    clamped = sample_image(chain, uv, filter="bicubic", wrap=(Wrap.CLAMP, Wrap.CLAMP), clamp_overshoot=True)[:, 0]
    assert free.min() < -0.01 and free.max() > 1.01
    assert clamped.min() >= 0 and clamped.max() <= 1


OIIO_WRAP = {Wrap.REPEAT: "periodic", Wrap.MIRROR: "mirror", Wrap.CLAMP: "clamp", Wrap.BORDER: "black"}


@pytest.fixture(scope="module")
def rgba():
    return np.random.default_rng(7).random((5, 7, 4)).astype(np.float32)


@pytest.fixture(scope="module")
def far_coords():
    return np.random.default_rng(11).uniform(-2.5, 3.5, size=(400, 2))


def oiio_buf(pixels):
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, "float"))
    buf.set_pixels(oiio.ROI(0, w, 0, h), pixels)
    return buf


@pytest.mark.parametrize("wrap", list(Wrap))
@pytest.mark.parametrize("filter, method", [("bilinear", "interppixel_NDC"), ("bspline", "interppixel_bicubic_NDC")])
def test_equals_oiio_interpolation(rgba, far_coords, wrap, filter, method):
    buf = oiio_buf(rgba)
    got = sample_image(MipChain.single(rgba), far_coords, filter=filter, wrap=(wrap, wrap))
    # OIIO's NDC y runs down the image; texbake's v runs up.
    ref = np.array([getattr(buf, method)(u, 1.0 - v, OIIO_WRAP[wrap]) for u, v in far_coords])
    np.testing.assert_allclose(got, ref, atol=1e-5)


@pytest.mark.parametrize("wrap", list(Wrap))
def test_nearest_equals_oiio_getpixel(rgba, far_coords, wrap):
    buf = oiio_buf(rgba)
    got = sample_image(MipChain.single(rgba), far_coords, filter="nearest", wrap=(wrap, wrap))
    ref = np.array(
        [buf.getpixel(int(np.floor(u * 7)), int(np.floor((1 - v) * 5)), 0, OIIO_WRAP[wrap]) for u, v in far_coords]
    )
    np.testing.assert_allclose(got, ref, atol=1e-6)


# Minification ------------------------------------------------------------------------


def stripes(n, axis):
    """n x n image of 1-texel stripes (0/1) varying along `axis` (1: along u, 0: along v)."""
    idx = np.arange(n)
    s = (idx % 2).astype(np.float32)
    img = np.broadcast_to(s[None, :] if axis == 1 else s[:, None], (n, n))
    return np.ascontiguousarray(img)[..., None]


def footprint(n, texels_u, texels_v, count):
    return np.tile([texels_u / n, 0.0, 0.0, -texels_v / n], (count, 1))


def test_mip_chain_halves_down_to_one_texel():
    chain = build_mip_chain(np.ones((256, 128, 2), np.float32))
    assert chain.levels == 9
    assert list(zip(chain.widths, chain.heights))[-2:] == [(1, 2), (1, 1)]
    np.testing.assert_allclose(chain.data, 1.0, atol=1e-6)


@pytest.mark.parametrize("mode", ["trilinear", "anisotropic"])
def test_minification_does_not_alias(mode):
    n = 256
    texel_checker = (np.indices((n, n)).sum(axis=0) % 2).astype(np.float32)[..., None]
    chain = build_mip_chain(texel_checker)
    rng = np.random.default_rng(2)
    uv = rng.random((2000, 2))
    plain = sample_image(chain, uv, filter="nearest")
    filtered = sample_image(chain, uv, filter="bilinear", mipmap=mode, duv=footprint(n, 8, 8, len(uv)))
    assert plain.std() > 0.3  # point sampling a 1-texel checker: noise of 0s and 1s
    assert abs(filtered.mean() - 0.5) < 0.01 and filtered.std() < 0.02


def test_anisotropic_keeps_detail_across_a_long_footprint():
    n = 256
    chain = build_mip_chain(stripes(n, axis=0))  # stripes vary along v
    rows = (np.arange(64) * 2 + 0.5) / n  # centers of the 0-valued rows
    uv = np.column_stack([np.full(64, 0.37), 1 - rows])
    duv = footprint(n, 8, 1, len(uv))  # 8 texels along u (where nothing varies), 1 along v
    tri = sample_image(chain, uv, filter="bilinear", mipmap="trilinear", duv=duv)
    aniso = sample_image(chain, uv, filter="bilinear", mipmap="anisotropic", duv=duv)
    assert abs(tri.mean() - 0.5) < 0.05  # trilinear takes the long axis and blurs the stripes away
    assert aniso.max() < 0.05  # anisotropic probes along u and keeps the 0-rows dark


def test_magnification_ignores_the_mip_chain():
    chain = build_mip_chain(RAMP)
    uv = np.array([[0.4, 0.55]])
    assert sample_image(chain, uv, mipmap="trilinear", duv=footprint(4, 0.1, 0.1, 1))[0, 0] == pytest.approx(
        6.3, abs=1e-5
    )


def test_v_up_row_zero_is_the_top():
    # v close to 1 reads row 0 (values 0..3); v close to 0 reads row 3 (12..15).
    assert at(0.125, 0.99, filter="nearest") == 0.0
    assert at(0.125, 0.01, filter="nearest") == 12.0
