"""Peak memory of an 8192^2 AO bake at 64 samples of stanford-bunny-uv.obj (target: < 4 GB).

Runs `texbake bake` as a child process and reads its peak resident set size.
About 2.5 billion rays: several minutes on 2 cores. `--samples N` runs a
shorter bake (memory does not depend on the sample count: rays go in
bounded batches).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny-uv.obj"
LIMIT_GIB = 4.0


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=64)
    args = parser.parse_args()
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp, "ao8k.yaml")
        config.write_text(
            f"version: 1\nmeshes: [{{path: {MESH}, name: bunny}}]\nuv: {{mode: existing}}\n"
            f"bake:\n  resolution: 8192\n  margin: 8\n  maps: [{{type: ao, samples: {args.samples}, output: ao.exr}}]\n"
            "  mesh_output: null\n"
        )
        start = time.perf_counter()
        subprocess.run([sys.executable, "-P", "-m", "texbake", "bake", str(config), "-q"], check=True)
        seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20  # KiB -> GiB
    print(f"8192^2 AO, {args.samples} samples: {seconds:.1f} s, peak memory {peak:.2f} GiB (limit {LIMIT_GIB} GiB)")
    return 0 if peak < LIMIT_GIB else 1


if __name__ == "__main__":
    sys.exit(main())
