"""Running a sequential compiled kernel on every core: one contiguous range of the work per thread.

texbake's kernels are numba functions compiled `nogil`, run by Python threads over ranges of their rows
(faces, columns, image rows) instead of numba `parallel=True` loops: they compile in a fraction of the
time, which a fresh install's first bake pays for, and run as fast. Each range writes its own rows
only, so results do not depend on the thread count.
"""

from __future__ import annotations

from typing import Any


def workers() -> int:
    """Threads the kernels use: numba's thread count (what `--threads` set)."""
    import numba

    return int(numba.get_num_threads())


def in_threads(kernel: Any, n: int, *args: Any, grain: int = 256) -> None:
    """Call `kernel(*args, start, stop)` over 0..n-1, one contiguous range per worker thread.

    Ranges are at least `grain` items long (less work runs on the calling thread alone).
    """
    threads = min(workers(), max(1, n // grain))
    if threads <= 1:
        kernel(*args, 0, n)
        return
    from concurrent.futures import ThreadPoolExecutor

    bounds = [n * t // threads for t in range(threads + 1)]
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda t: kernel(*args, bounds[t], bounds[t + 1]), range(threads)))
