"""Edge padding: grow every chart outward so filtering and mips never see the background.

Each uncovered texel within `margin` texels (Euclidean) of a chart takes the
value of its nearest covered texel. The nearest texel comes from an exact,
separable Euclidean nearest-neighbour transform (Felzenszwalb & Huttenlocher,
"Distance Transforms of Sampled Functions", 2012): per column the nearest
covered row, then per row the lower envelope of parabolas. O(W H), two
parallel passes, one int32 array of scratch.
"""

from __future__ import annotations

import numba
import numpy as np

from texbake.threads import in_threads


@numba.njit(cache=True, nogil=True)
def _nearest_rows(covered, margin, near, start, stop):
    """near[:, x] = the nearest covered row in column x within `margin`, else -1, for x in start..stop-1."""
    h = covered.shape[0]
    for x in range(start, stop):
        last = -1
        for y in range(h):
            if covered[y, x]:
                last = y
            if last >= 0 and y - last <= margin:
                near[y, x] = last
        last = -1
        for y in range(h - 1, -1, -1):
            if covered[y, x]:
                last = y
            if last >= 0 and last - y <= margin:
                if near[y, x] < 0 or (last - y) < (y - near[y, x]):
                    near[y, x] = last


@numba.njit(cache=True, nogil=True)
def _fill_rows(image, covered, near, margin, start, stop):
    """Rows start..stop-1: lower envelope of parabolas (x - x')^2 + dy(x')^2, then copy from the argmin."""
    h, w, c = image.shape
    limit = margin * margin
    for y in range(start, stop):
        # Sites: columns with a covered texel within `margin` rows; f = dy^2.
        v = np.empty(w, dtype=np.int64)  # envelope's site columns
        z = np.empty(w + 1, dtype=np.float64)  # boundaries between parabolas
        f = np.empty(w, dtype=np.float64)
        k = -1
        for x in range(w):
            r = near[y, x]
            if r < 0:
                continue
            f[x] = float((y - r) * (y - r))
            if k < 0:
                k = 0
                v[0] = x
                z[0] = -np.inf
                z[1] = np.inf
                continue
            # Pop parabolas the new one hides (z[0] = -inf stops the loop at the first).
            s = ((f[x] + x * x) - (f[v[k]] + v[k] * v[k])) / (2.0 * (x - v[k]))
            while s <= z[k]:
                k -= 1
                s = ((f[x] + x * x) - (f[v[k]] + v[k] * v[k])) / (2.0 * (x - v[k]))
            k += 1
            v[k] = x
            z[k] = s
            z[k + 1] = np.inf
        if k < 0:
            continue
        j = 0
        for x in range(w):
            if covered[y, x]:
                continue
            while z[j + 1] < x:
                j += 1
            q = v[j]
            d = (x - q) * (x - q) + f[q]
            if d <= limit:
                src_y = near[y, q]
                for ch in range(c):
                    image[y, x, ch] = image[src_y, q, ch]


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
    (H, W, C) float32, a new image; texels farther than `margin` keep their value.
    """
    out = np.array(image, dtype=np.float32, copy=True, order="C")
    if margin <= 0 or covered.all() or not covered.any():
        return out
    mask = np.ascontiguousarray(covered, dtype=np.bool_)
    near = np.full(mask.shape, -1, dtype=np.int32)
    in_threads(_nearest_rows, mask.shape[1], mask, int(margin), near, grain=64)
    # Sources are covered texels only, which the fill never writes: safe to fill in place (rows in threads).
    in_threads(_fill_rows, mask.shape[0], out, mask, near, int(margin), grain=64)
    return out
