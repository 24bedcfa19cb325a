"""The memory a job needs, estimated before any work, against what the machine (or its cgroup) has."""

from __future__ import annotations

import os
from pathlib import Path

from texbake.config.loader import LoadedJob
from texbake.errors import ConfigError

# Bytes of memory per texel of the target, peak, for the estimate made before work.
BYTES_PER_TEXEL = 120


def available_memory() -> int:
    """Bytes this process may use: the least of physical memory, its address-space limit (RLIMIT_AS)
    and its cgroup's memory.max (containers)."""
    import resource

    limits = []
    try:
        limits.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limits.append(soft)
    limits += _cgroup_limits()
    return min(limits, default=1 << 40)


def _cgroup_limits() -> list[int]:
    """memory.max (cgroup v2) or memory.limit_in_bytes (v1) of this process's cgroup, if set."""
    found: list[int] = []
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return found
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        rel = parts[2].lstrip("/")
        for name in ("memory.max", "memory.limit_in_bytes"):
            for base in (Path("/sys/fs/cgroup") / rel, Path("/sys/fs/cgroup/memory") / rel):
                try:
                    text = (base / name).read_text().strip()
                except OSError:
                    continue
                if text.isdigit() and int(text) < 1 << 60:
                    found.append(int(text))
    return found


def check_budget(job: LoadedJob) -> None:
    """Refuse, before any work, a job whose estimated memory exceeds this machine's."""
    # One piece's images at a time: the largest of bake.resolution and the tiles' and sets' own sizes.
    bake = job.spec.bake
    sizes = [bake.resolution, *bake.tile_resolution.values(), *bake.set_resolution.values()]
    width, height = max(sizes, key=lambda size: size[0] * size[1])
    estimate = width * height * job.spec.bake.supersample**2 * BYTES_PER_TEXEL
    available = available_memory()
    if estimate > available:
        raise ConfigError(
            f"{job.where(('bake', 'resolution'))}: bake.resolution: {width}x{height}"
            f" (supersample {job.spec.bake.supersample}) needs about {estimate / 2**30:.1f} GiB,"
            f" this process may use {available / 2**30:.1f} GiB"
        )
    if job.spec.bake.envmaps or job.spec.bake.probes:
        from texbake.envmap.tasks import check_memory
        from texbake.pipeline.environments import env_output, steps

        for loc, step in steps(job):
            check_memory(
                env_output(step, job.base_dir, job.spec.target),
                f"{job.where((*loc, 'size'))}: {'.'.join(map(str, loc[:2]))}[{loc[2]}].size",
                available,
            )
