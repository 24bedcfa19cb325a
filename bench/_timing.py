"""Timing helper shared by the benchmarks."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def best_of(runs: int, fn: Callable[[], object], warmup: bool = False) -> float:
    """Fewest seconds `fn` took over `runs` calls (after one untimed call when `warmup`)."""
    if warmup:
        fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bake_in_child(config: Path) -> tuple[float, float, dict[str, Any]]:
    """Seconds, peak GiB and the --json summary of `texbake bake CONFIG --no-cache` in a child process
    (measured by a launcher of its own, which prints the summary, then the child's peak resident set in KiB)."""
    launcher = (
        "import resource, subprocess, sys; "
        "out = subprocess.run([sys.executable, '-P', '-m', 'texbake', 'bake', sys.argv[1], '--json', '--no-cache'],"
        " check=True, capture_output=True, text=True).stdout; "
        "print(out); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", launcher, str(config)], capture_output=True, text=True, check=True)
    seconds = time.perf_counter() - start
    summary, peak = proc.stdout.rsplit("\n", 2)[0], proc.stdout.split()[-1]
    return seconds, int(peak) / 2**20, json.loads(summary)
