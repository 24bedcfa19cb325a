"""Batches and cold starts (figures on the 2-core machine), whole processes.

- Cold start: a fresh numba cache (NUMBA_CACHE_DIR set to an empty folder, as in a new container)
  against the warm second run, for the Quickstart (target: within 3x of warm) and for the bunny-uv AO
  job, 1024^2 and 64 samples (target: within 1.5x); and `texbake warmup` once, then the Quickstart.
- A batch of 20 small configs (the shared meshes x map sets, 256^2) with an empty cache: one after the
  other, `--jobs 2` (each job in its own process with one core) and on a Dask LocalCluster of 2 worker
  processes; then, with the cache, a re-run with nothing changed (target: well under a second) and a
  re-run after one texture file changed (only the 4 maps that read it are baked).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"

_MAP_SETS = {
    "albedo_normal": '[{type: albedo, texture: marble, output: "out/{mesh}_{config}_albedo.png"},'
    ' {type: normal, space: tangent, output: "out/{mesh}_{config}_normal.png"}]',
    "ao": '[{type: ao, samples: 16, output: "out/{mesh}_{config}_ao.png"}]',
    "curvature_mask": '[{type: curvature, output: "out/{mesh}_{config}_curv.png"},'
    ' {type: uv_mask, output: "out/{mesh}_{config}_mask.png"}]',
    "position_id": '[{type: position, output: "out/{mesh}_{config}_pos.exr"}, {type: id, output: "out/{mesh}_{config}_id.png"}]',
    "wood": '[{type: albedo, texture: grain, output: "out/{mesh}_{config}_wood.png"}]',
}


def _timed(args: list[str], env: dict[str, str] | None = None) -> float:
    return _run(args, env)[0]


def _run(args: list[str], env: dict[str, str] | None = None) -> tuple[float, str]:
    """(seconds, stdout) of a whole process."""
    start = time.perf_counter()
    done = subprocess.run(args, check=True, capture_output=True, text=True, env={**os.environ, **(env or {})})
    return time.perf_counter() - start, done.stdout


def _baked(batch_json: str) -> int:
    """Cache units baked (not put back or left) over a batch's jobs."""
    doc = json.loads(batch_json)
    return sum(j["summary"]["cache"]["baked"] for j in doc["jobs"] if j.get("summary"))


def _cold_warm(label: str, config: Path, target: float) -> bool:
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        cmd = [sys.executable, "-P", "-m", "texbake", "bake", str(config), "-q", "--allow-outside", "--no-cache"]
        cold = _timed(cmd, env)
        warm = min(_timed(cmd, env) for _ in range(2))
    ratio = cold / warm
    print(f"{label}: cold {cold:.1f} s, warm {warm:.1f} s ({ratio:.1f}x; target <= {target}x)")
    return ratio <= target


def main() -> int:
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        quick = folder / "quickstart"
        shutil.copytree(ROOT / "examples" / "quickstart", quick, ignore=shutil.ignore_patterns("out"))
        ok &= _cold_warm("Quickstart", quick / "quickstart.yaml", 3.0)
        bunny = SHARED / "stanford-bunny-uv.obj"
        if bunny.is_file():
            ao = folder / "bunny_ao.yaml"
            ao.write_text(
                f"version: 1\nmeshes: [{{path: {bunny}, name: bunny}}]\nuv: {{mode: existing}}\n"
                "bake: {resolution: 1024, maps: [{type: ao, samples: 64, output: out/bunny_ao.png}],"
                " mesh_output: null}\n"
            )
            ok &= _cold_warm("bunny-uv AO 1024^2 64 spp", ao, 1.5)
        with tempfile.TemporaryDirectory() as cache:
            env = {"NUMBA_CACHE_DIR": cache}
            warmup = _timed([sys.executable, "-P", "-m", "texbake", "warmup", "-q"], env)
            after = _timed(
                [sys.executable, "-P", "-m", "texbake", "bake", str(quick / "quickstart.yaml"), "-q", "--no-cache"], env
            )
        print(f"texbake warmup on a fresh cache: {warmup:.1f} s; the Quickstart after it: {after:.1f} s")
        # A batch of 20 configs: 4 shared meshes x 5 map sets; the wood set reads one image, grain.png.
        meshes = [m for m in ("spot.obj", "suzanne.obj", "cow.obj", "teapot.obj") if (SHARED / m).is_file()]
        jobs = folder / "jobs"
        jobs.mkdir()
        shutil.copy(ROOT / "examples" / "quickstart" / "wood.png", jobs / "grain.png")
        for mesh in meshes:
            for name, maps in _MAP_SETS.items():
                (jobs / f"{Path(mesh).stem}_{name}.yaml").write_text(
                    f"version: 1\nmeshes: [{{path: {SHARED / mesh}}}]\nuv: {{mode: unwrap}}\n"
                    "textures: {marble: {type: marble}, grain: {type: image, path: grain.png}}\n"
                    f"bake: {{resolution: 256, maps: {maps}, mesh_output: null}}\n"
                )
        count = len(list(jobs.glob("*.yaml")))
        base = [sys.executable, "-P", "-m", "texbake", "bake", str(jobs), "-q", "--allow-outside"]
        sequential = _timed([*base, "--no-cache"])
        shutil.rmtree(jobs / "out")
        parallel = _timed([*base, "--jobs", "2", "--no-cache"])
        shutil.rmtree(jobs / "out")
        dask = _timed([*base, "--scheduler", "local", "--jobs", "2", "--no-cache"])
        print(
            f"batch of {count} configs: one after the other {sequential:.1f} s, --jobs 2 {parallel:.1f} s,"
            f" Dask LocalCluster of 2 workers {dask:.1f} s (start-up included)"
        )
        cache = ["--cache", str(folder / "cache"), "--json"]
        filled, _ = _run([*base, *cache])
        unchanged, out = _run([*base, *cache])
        ok &= unchanged < 1.0 and _baked(out) == 0
        from PIL import Image

        with Image.open(jobs / "grain.png") as image:
            image.rotate(90).save(jobs / "grain.png")
        changed, out = _run([*base, *cache])
        print(
            f"with the cache: filling it {filled:.1f} s; a re-run with nothing changed {unchanged:.2f} s"
            f" (whole process, target < 1 s); after one texture changed {changed:.1f} s, {_baked(out)} maps baked"
            " (the 4 that read it)"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
