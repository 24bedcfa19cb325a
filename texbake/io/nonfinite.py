"""Non-finite texels (NaN, +-Inf) in input images: refused, repaired or kept, by one policy for a run.

`refuse` (the default) stops at the first image holding any, naming how many and where the first is;
`repair` replaces each by the mean of its finite 3 x 3 neighbours (maketx's `--fixnan box3`), repeated
outward for clusters, 0 where a whole channel is non-finite, and records what it repaired; `keep` reads
them as they are (and lets them into outputs). Outputs never get non-finite texels otherwise
(texbake.io.images.write_image refuses them).

The policy is process-wide for the length of a job (`policy(...)`): image reads happen deep in the
texture, environment and light code, and a job runs in its own process in batches.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from texbake.errors import InputError

POLICIES = ("refuse", "repair", "keep")


@dataclass
class _State:
    mode: str = "refuse"
    repairs: list[tuple[str, str]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)


_STATE = _State()


@contextmanager
def policy(mode: str) -> Iterator[list[tuple[str, str]]]:
    """Run a block under `mode` (POLICIES); yields the list of (file, what was repaired) it fills."""
    previous = _STATE.mode, _STATE.repairs
    repairs = list[tuple[str, str]]()
    _STATE.mode, _STATE.repairs = mode, repairs
    try:
        yield repairs
    finally:
        _STATE.mode, _STATE.repairs = previous


def current() -> str:
    """The policy in force."""
    return _STATE.mode


def first_nonfinite(pixels: np.ndarray) -> tuple[int, tuple[int, int]] | None:
    """(count of non-finite texels, (x, y) of the first, row 0 at the top) of (H, W, C) pixels, or None."""
    bad = ~np.isfinite(pixels).all(axis=-1) if pixels.ndim == 3 else ~np.isfinite(pixels)
    count = int(bad.sum())
    if count == 0:
        return None
    y, x = np.unravel_index(int(np.argmax(bad.ravel())), bad.shape[:2])
    return count, (int(x), int(y))


def checked(pixels: np.ndarray, path: str | Path) -> np.ndarray:
    """An input image's (H, W, C) pixels under the policy: refused (InputError), repaired, or kept."""
    found = first_nonfinite(pixels) if pixels.dtype.kind == "f" else None
    if found is None or _STATE.mode == "keep":
        return pixels
    count, (x, y) = found
    if _STATE.mode == "refuse":
        raise InputError(
            f"{path}: {count} non-finite texel(s) (NaN or Inf), the first at x={x}, y={y}; "
            "to repair them from their neighbours set `nonfinite: repair` (or --fixnan)"
        )
    note(path, f"{count} non-finite texel(s) repaired from their neighbours")
    return repaired(pixels)


def note(path: str | Path, what: str) -> None:
    """Record a repair of an input (reported as a warning by whoever runs the block)."""
    with _STATE.lock:
        _STATE.repairs.append((str(path), what))


def repaired(pixels: np.ndarray) -> np.ndarray:
    """(H, W, C) pixels with every non-finite value replaced by the mean of the finite values among its
    3 x 3 neighbours (per channel), repeated until none is left; 0 where a channel has no finite value."""
    out = np.array(pixels, np.float32, copy=True)
    image = out if out.ndim == 3 else out[..., None]
    for c in range(image.shape[2]):
        plane = image[..., c]
        while not np.isfinite(plane).all():
            good = np.isfinite(plane)
            if not good.any():
                plane[...] = 0.0
                break
            values = np.where(good, plane, 0.0).astype(np.float64)
            total = np.zeros_like(values)
            count = np.zeros_like(values)
            padded_v = np.pad(values, 1)
            padded_g = np.pad(good.astype(np.float64), 1)
            h, w = plane.shape
            for dy in range(3):
                for dx in range(3):
                    total += padded_v[dy : dy + h, dx : dx + w]
                    count += padded_g[dy : dy + h, dx : dx + w]
            fill = ~good & (count > 0)
            plane[fill] = (total[fill] / count[fill]).astype(np.float32)
    return out
