"""Rotations as texbake's configs state them: XYZ Euler angles in degrees, applied X, then Y, then Z."""

from __future__ import annotations

import numpy as np


def euler_xyz(degrees: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """(3, 3) matrix Rz @ Ry @ Rx (column vectors): rotate about X, then Y, then Z."""
    rx, ry, rz = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    mx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    my = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    mz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return mz @ my @ mx
