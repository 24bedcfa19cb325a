"""Texture sampling against OpenImageIO's own interpolation, and the checker."""

from __future__ import annotations

import numpy as np
import pytest

from texbake.textures.image import sample
from texbake.textures.procedural import checker
from texbake.textures.wrap import Wrap

# texbake wrap -> OIIO wrap name (border with a black border color = OIIO's "black").
OIIO_WRAP = {Wrap.REPEAT: "periodic", Wrap.MIRROR: "mirror", Wrap.CLAMP: "clamp", Wrap.BORDER: "black"}


@pytest.fixture(scope="module")
def image():
    return np.random.default_rng(7).random((5, 7, 3)).astype(np.float32)


def oiio_buf(pixels):
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, "float"))
    buf.set_pixels(oiio.ROI(0, w, 0, h), pixels)
    return buf


@pytest.fixture(scope="module")
def coords():
    rng = np.random.default_rng(11)
    return rng.uniform(-2.5, 3.5, size=(300, 2))


@pytest.mark.parametrize("wrap", list(Wrap))
def test_bilinear_equals_oiio_interppixel(image, coords, wrap):
    buf = oiio_buf(image)
    got = sample(image, coords, "bilinear", wrap)
    # OIIO's NDC y runs down the image; our v runs up.
    ref = np.array([buf.interppixel_NDC(u, 1.0 - v, OIIO_WRAP[wrap]) for u, v in coords])
    np.testing.assert_allclose(got, ref, atol=1e-5)


@pytest.mark.parametrize("wrap", list(Wrap))
def test_nearest_equals_oiio_getpixel(image, coords, wrap):
    buf = oiio_buf(image)
    h, w, _ = image.shape
    got = sample(image, coords, "nearest", wrap)
    ref = np.array(
        [buf.getpixel(int(np.floor(u * w)), int(np.floor((1 - v) * h)), 0, OIIO_WRAP[wrap]) for u, v in coords]
    )
    np.testing.assert_allclose(got, ref, atol=1e-6)


def test_bilinear_hits_texel_values_at_texel_centers():
    img = np.arange(12, dtype=np.float32).reshape(3, 4, 1)
    # Texel (i, j) center: u = (i + 0.5) / 4, v = 1 - (j + 0.5) / 3; row 0 is the top (v near 1).
    uv = np.array([[(i + 0.5) / 4, 1 - (j + 0.5) / 3] for j in range(3) for i in range(4)])
    np.testing.assert_allclose(sample(img, uv, "bilinear", Wrap.CLAMP)[:, 0], np.arange(12), atol=1e-5)
    # Halfway between texels 0 and 1 of the top row.
    np.testing.assert_allclose(sample(img, np.array([[0.25, 1 - 0.5 / 3]]), "bilinear", Wrap.CLAMP), [[0.5]], atol=1e-6)


def test_border_color_outside():
    img = np.ones((2, 2, 3), np.float32)
    out = sample(img, np.array([[-1.0, 0.5], [0.5, 0.5]]), "nearest", Wrap.BORDER, np.array([0.2, 0.3, 0.4]))
    np.testing.assert_allclose(out, [[0.2, 0.3, 0.4], [1, 1, 1]])


def test_checker_cells():
    colors = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    uv = np.array([[0.05, 0.05], [0.3, 0.05], [0.3, 0.3], [0.05, 0.3], [0.99, 0.99]])
    out = checker(uv, (4, 4), colors)[:, 0]
    assert out.tolist() == [0, 1, 0, 1, 0]  # colors[0] at UV (0, 0); 4 x 4 cells
