"""Light maps (issue 16): time and noise of the Cornell example's light maps.

The Cornell example (7 meshes, 128^2 each, 4 bounces) is baked at a few sample counts; noise is the
RMS of the irradiance over every covered texel against a high-sample reference of the same texels,
relative to the reference's mean. `python bench/bench_lightmap.py [REFERENCE_SAMPLES]` (default 1024;
the issue's 4096 takes about 20 minutes here). Blender's Cycles, the peer the issue names, is not
installed on this machine, so it is not run here.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def bake(folder: Path, samples: int) -> tuple[float, dict[str, np.ndarray]]:
    """(seconds of the light-map stage, {mesh: irradiance (H, W, 3) with NaN outside charts})."""
    from texbake import bake_job
    from texbake.io.images import read_image

    out = folder / f"s{samples}"
    summary = bake_job(folder / "cornell.yaml", out_dir=out, allow_outside=True,
                       overrides={"bake.maps[0].samples": samples, "bake.maps[0].preview": None,
                                  "bake.mesh_output": None})  # fmt: skip
    seconds = sum(m.seconds.get("lightmap", 0.0) for m in summary.meshes)
    maps = {}
    for m in summary.meshes:
        e, _ = read_image(out / "out" / f"{m.name}_irradiance.exr")
        maps[m.name] = e
    return seconds, maps


def main() -> int:
    reference_samples = int(sys.argv[1]) if len(sys.argv) > 1 else 1024
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for f in (ROOT / "examples" / "cornell").iterdir():
            if f.is_file():
                shutil.copy(f, folder / f.name)
        start = time.perf_counter()
        _, reference = bake(folder, reference_samples)
        print(f"reference: {reference_samples} paths per texel ({time.perf_counter() - start:.0f} s)")
        for samples in (32, 128):
            seconds, maps = bake(folder, samples)
            errors = []
            for name, ref in reference.items():
                covered = ref.max(axis=2) > 0
                diff = maps[name][covered] - ref[covered]
                errors.append(np.sqrt((diff**2).mean()) / ref[covered].mean())
            print(
                f"Cornell light maps, {samples} paths per texel: light-map stage {seconds:.1f} s;"
                f" relative RMS against the reference: mean {np.mean(errors):.4f}, worst mesh {np.max(errors):.4f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
