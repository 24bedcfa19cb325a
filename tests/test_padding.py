"""Edge padding: fill outward from charts with the nearest covered texel, up to the margin."""

from __future__ import annotations

import numpy as np

from texbake.bake.padding import dilate


def test_fills_from_nearest_covered_texel_within_margin():
    covered = np.zeros((1, 9), bool)
    covered[0, 2] = covered[0, 6] = True
    image = np.zeros((1, 9, 1), np.float32)
    image[0, 2, 0], image[0, 6, 0] = 1.0, 2.0
    out = dilate(image, covered, margin=2)[0, :, 0]
    # Columns 0..1 and 3 take 1 (nearest is column 2); 5, 7, 8 take 2; 4 is equidistant
    # and is filled by one of them.
    assert out[[0, 1, 3]].tolist() == [1, 1, 1]
    assert out[[5, 7, 8]].tolist() == [2, 2, 2]
    assert out[4] in (1.0, 2.0)
    assert out[2] == 1 and out[6] == 2


def test_margin_limits_the_fill_and_covered_texels_are_untouched():
    covered = np.zeros((7, 7), bool)
    covered[3, 3] = True
    image = np.full((7, 7, 2), -1.0, np.float32)
    image[3, 3] = (5.0, 6.0)
    out = dilate(image, covered, margin=2)
    yy, xx = np.mgrid[0:7, 0:7]
    near = np.hypot(yy - 3, xx - 3) <= 2
    assert (out[near] == (5.0, 6.0)).all()
    assert (out[~near] == -1.0).all()
    assert (image[~covered] == -1).all()  # the input is not modified


def test_zero_margin_and_empty_mask_are_no_ops():
    image = np.random.default_rng(0).random((4, 4, 3)).astype(np.float32)
    covered = np.zeros((4, 4), bool)
    covered[1, 1] = True
    assert np.array_equal(dilate(image, covered, 0), image)
    assert np.array_equal(dilate(image, np.zeros((4, 4), bool), 3), image)
