"""Edge padding: grow every chart outward so filtering and mips never see the background."""

from __future__ import annotations

import numpy as np


def dilate(image: np.ndarray, covered: np.ndarray, margin: int) -> np.ndarray:
    """Fill uncovered texels within `margin` texels of a chart from the nearest covered texel.

    Parameters
    ----------
    image : (H, W, C) float
    covered : (H, W) bool
    margin : int
        Euclidean distance in texels; 0 returns the image unchanged.

    Returns
    -------
    (H, W, C) array, a new image; texels farther than `margin` keep their value.
    """
    from scipy.ndimage import distance_transform_edt

    out = image.copy()
    if margin <= 0 or covered.all() or not covered.any():
        return out
    # Work only on the box around the charts, grown by the margin.
    rows, cols = np.flatnonzero(covered.any(axis=1)), np.flatnonzero(covered.any(axis=0))
    r0, r1 = max(rows[0] - margin, 0), min(rows[-1] + margin + 1, covered.shape[0])
    c0, c1 = max(cols[0] - margin, 0), min(cols[-1] + margin + 1, covered.shape[1])
    box = covered[r0:r1, c0:c1]
    distance, (near_r, near_c) = distance_transform_edt(~box, return_indices=True)
    fill = (distance > 0) & (distance <= margin)
    sub = out[r0:r1, c0:c1]
    sub[fill] = sub[near_r[fill], near_c[fill]]
    return out
