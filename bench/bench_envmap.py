"""Environment maps (targets on the 2-core machine).

- 4096 x 2048 lat-long -> 6 x 1024^2 cube: <= 1 s; the reverse: <= 1 s. OIIO's ImageBufAlgo.resample of
  the same lat-long to 4096 x 2048 (a plain 2D bilinear pass over as many texels) is timed in the same run.
- SH9 of a 4096 x 2048 map: <= 0.3 s.
- A full GGX chain from a 6 x 512^2 cube, 1024 samples per texel at each level: <= 15 s.
- A 6 x 256^2 probe of the Cornell box, 2 bounces, 256 samples per texel (no target: reported).
- The first `texbake envmap convert` in a fresh process with an empty compiled-kernel cache
  (compile time is the user's time), beside the same command warm.

Figures are the best of 3 runs after a warm-up, except the GGX chain and the probe (one run each).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from _timing import best_of

from texbake.envmap import filters
from texbake.envmap.image import from_function
from texbake.io.images import resample_to, write_image

ROOT = Path(__file__).resolve().parents[1]


def sky(d: np.ndarray) -> np.ndarray:
    """A smooth sky with a small bright sun (as examples/envmap/make_sky.py, without the ground checker)."""
    sun = np.array([0.55, 0.45, 0.70]) / np.linalg.norm([0.55, 0.45, 0.70])
    base = 0.2 + 0.8 * np.clip(d[:, 1:2], 0, 1) * np.array([0.3, 0.5, 1.0])
    return base + 2000.0 * ((d @ sun) > 0.99995)[:, None]


def _cornell_probe() -> float | None:
    """Seconds of a 6 x 256^2, 2-bounce, 256-sample probe of examples/cornell's scene."""
    from texbake.bake.lightmap import SceneShading, ShadedMesh
    from texbake.bake.probes import bake_probe
    from texbake.config.envmaps import ProbeSpec
    from texbake.config.loader import load_job
    from texbake.pipeline.units import load_placed
    from texbake.raytrace.scene import RayScene

    folder = ROOT / "examples" / "cornell"
    config = folder / "cornell.yaml"
    if not config.is_file():
        return None
    job = load_job(config)
    meshes = [load_placed(m, job) for m in job.spec.meshes]
    scene = RayScene(meshes, threads=numba.get_num_threads())
    shaded = [ShadedMesh(m, s.albedo, s.emission, s.emission_strength) for m, s in zip(meshes, job.spec.meshes)]
    shading = SceneShading(shaded, scene, dict(job.spec.textures), job.base_dir, "lin_rec709", None)
    spec = ProbeSpec(
        at=(278.0, 400.0, 200.0),
        projection="cube",
        layout="hcross",
        size=256,
        samples=256,
        bounces=2,
        output="probe.exr",
    )
    start = time.perf_counter()
    probe = bake_probe(spec, scene, shading, list(job.spec.lights), job.base_dir)
    seconds = time.perf_counter() - start
    out = ROOT / "bench" / "out"
    out.mkdir(parents=True, exist_ok=True)
    from texbake.envmap.files import pack_cube

    preview = np.clip(pack_cube(probe.faces, "hcross") / max(float(np.percentile(probe.faces, 99)), 1e-6), 0, 1)
    write_image(out / "cornell_probe.png", preview, pixel_type="uint8")
    return seconds


def _cold_and_warm(path: Path) -> tuple[float, float]:
    """Wall seconds of `texbake envmap convert` in a fresh process: empty kernel cache, then warm."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        cmd = [
            sys.executable,
            "-P",
            "-m",
            "texbake",
            "envmap",
            "convert",
            str(path),
            "--to",
            "cube",
            "--size",
            "256",
            "--layout",
            "hcross",
            "-o",
            str(Path(tmp) / "c.exr"),
            "-q",
        ]
        times = []
        for _ in range(2):
            start = time.perf_counter()
            subprocess.run(cmd, env=env, check=True)
            times.append(time.perf_counter() - start)
    return times[0], times[1]


def main() -> int:
    print(f"threads: {numba.get_num_threads()}")
    ok = True
    latlong = from_function("latlong", 2048, sky)
    cube = latlong.convert("cube", 1024)
    t = best_of(3, lambda: latlong.convert("cube", 1024), warmup=True)
    print(f"lat-long 4096x2048 -> cube 6x1024^2: {t:.2f} s (target <= 1 s)")
    ok &= t <= 1.0
    t = best_of(3, lambda: cube.convert("latlong", 2048), warmup=True)
    print(f"cube 6x1024^2 -> lat-long 4096x2048: {t:.2f} s (target <= 1 s)")
    ok &= t <= 1.0
    image = latlong.faces[0]
    t = best_of(3, lambda: resample_to(image, 4096, 2048), warmup=True)
    print(f"  peer: OIIO ImageBufAlgo.resample 4096x2048 -> 4096x2048 (bilinear, no projection): {t:.2f} s")
    t = best_of(3, lambda: filters.sh9(latlong), warmup=True)
    print(f"SH9 of 4096x2048: {t:.3f} s (target <= 0.3 s)")
    ok &= t <= 0.3
    small = from_function("cube", 512, sky)
    filters.ggx_chain(from_function("cube", 16, sky), 16, 1024)  # compile
    start = time.perf_counter()
    chain = filters.ggx_chain(small, 512, 1024)
    t = time.perf_counter() - start
    print(f"GGX chain 6x512^2, {len(chain)} levels, 1024 samples/texel: {t:.1f} s (target <= 15 s)")
    ok &= t <= 15.0
    t_probe = _cornell_probe()
    if t_probe is not None:
        print(f"Cornell probe 6x256^2, 2 bounces, 256 samples: {t_probe:.1f} s (bench/out/cornell_probe.png)")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sky.exr"
        write_image(path, from_function("latlong", 512, sky).faces[0], pixel_type="half")
        cold, warm = _cold_and_warm(path)
    print(
        f"texbake envmap convert 1024x512 -> 6x256^2, whole process: first run {cold:.1f} s "
        f"(empty kernel cache), warm {warm:.1f} s"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
