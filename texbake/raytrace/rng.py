"""Counter-based random numbers: a value per (key, dimension), independent of batching and threads.

A path's key hashes (seed, texel, sample); each random decision along the
path asks for its own dimension, so no state is carried between batches.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix(x: Any) -> Any:
    """The splitmix64 finalizer, on uint64 arrays or scalars (wrapping arithmetic)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


hash64: Any = numba.njit(cache=True, inline="always")(_mix)
"""The same finalizer compiled, for one uint64 inside kernels."""


def path_keys(seed: int, texels: np.ndarray, samples: int) -> np.ndarray:
    """(T * S,) uint64 keys of `samples` paths per texel, texel-major."""
    t = np.repeat(np.asarray(texels, dtype=np.uint64), samples)
    s = np.tile(np.arange(samples, dtype=np.uint64), len(texels))
    with np.errstate(over="ignore"):
        return _mix(_mix(t * _GOLDEN + np.uint64(seed)) ^ (s * np.uint64(0xD1B54A32D192ED03)))


def uniform(keys: np.ndarray, dimension: int, count: int = 1) -> np.ndarray:
    """(N, count) float64 in [0, 1): dimensions `dimension .. dimension + count - 1` of each key."""
    with np.errstate(over="ignore"):
        out = np.empty((len(keys), count))
        for c in range(count):
            h = _mix(keys ^ (np.uint64(dimension + c + 1) * _GOLDEN))
            out[:, c] = (h >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
    return out
