"""Wrap modes: how integer texel indices outside an image map back into it."""

from __future__ import annotations

from enum import Enum

import numpy as np


class Wrap(str, Enum):
    """What lies outside the image along one axis."""

    REPEAT = "repeat"
    MIRROR = "mirror"
    CLAMP = "clamp"
    BORDER = "border"


def wrap_index(i: np.ndarray, n: int, mode: Wrap) -> tuple[np.ndarray, np.ndarray | None]:
    """Map texel indices into [0, n).

    Parameters
    ----------
    i : (...) int64
    n : int
        Image size along this axis.

    Returns
    -------
    index : (...) int64 in [0, n)
    outside : (...) bool or None
        For BORDER, which samples lie outside (they take the border color).
    """
    if mode is Wrap.REPEAT:
        return np.mod(i, n), None
    if mode is Wrap.MIRROR:
        # Period 2n: 0 1 .. n-1 n-1 .. 1 0 | 0 1 ..
        m = np.mod(i, 2 * n)
        return np.where(m >= n, 2 * n - 1 - m, m), None
    if mode is Wrap.CLAMP:
        return np.clip(i, 0, n - 1), None
    outside = (i < 0) | (i >= n)
    return np.clip(i, 0, n - 1), outside
