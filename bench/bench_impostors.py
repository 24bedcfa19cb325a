"""Impostors and preview renders (targets on the 2-core machine).

- A 12 x 12 octahedral impostor of the 69k-face Stanford bunny, 256^2 per frame (a 3072^2 atlas), albedo and
  normal + depth, 2x2 supersampling: <= 5 s.
- A preview sheet of 4 views after the bake (the highpoly example's low bunny with its maps, beside the
  69k-face source): <= 2 s for 256^2 renders (a 3 x 4 sheet of 800 x 1150); 512^2 renders reported.

In-process times, best of 3 after a warm-up (compiled kernels cached); the preview is timed from the
job's files (loading the meshes and maps) to the finished sheet.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
from _timing import best_of

from texbake.bake.impostors import bake_impostor
from texbake.io.meshes import load_mesh
from texbake.raytrace.scene import RayScene

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT.parent / "shared" / "meshes" / "stanford-bunny.obj"


def main() -> int:
    print(f"threads: {numba.get_num_threads()}")
    if not BUNNY.is_file():
        print(f"{BUNNY} not present: skipped")
        return 0
    ok = True
    bunny = load_mesh(BUNNY)
    with RayScene([bunny], threads=numba.get_num_threads()) as scene:

        def impostor() -> object:
            return bake_impostor(
                scene,
                None,
                [bunny],
                layout="octahedral",
                frames=12,
                frame_size=256,
                supersample=2,
                maps=["albedo", "normal", "depth"],
            )

        t = best_of(3, impostor, warmup=True)
    print(
        f"octahedral impostor 12x12 x 256^2 of {len(bunny.faces)} faces, albedo + normal/depth, 2x2 ss: {t:.2f} s "
        "(target <= 5 s)"
    )
    ok &= t <= 5.0
    with tempfile.TemporaryDirectory() as tmp:
        # The highpoly example, baked at 512 (its low mesh made as make_low.py does), then previewed.
        folder = Path(tmp) / "highpoly"
        shutil.copytree(ROOT / "examples" / "highpoly", folder, ignore=shutil.ignore_patterns("out"))
        import trimesh
        import yaml

        low = trimesh.load(BUNNY, process=False, force="mesh").simplify_quadric_decimation(face_count=5000)
        low.export(folder / "bunny_low.obj")
        data = yaml.safe_load((folder / "highpoly.yaml").read_text())
        data["meshes"][0]["source"] = str(BUNNY)
        data["bake"]["resolution"] = 512
        (folder / "highpoly.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        subprocess.run([sys.executable, "-P", "-m", "texbake", "bake", str(folder / "highpoly.yaml"), "-q"], check=True)
        from texbake.config.loader import load_job
        from texbake.pipeline.preview import preview

        job = load_job(folder / "highpoly.yaml")
        for size in (256, 512):
            t = best_of(3, lambda size=size: preview(job, size=size), warmup=True)
            target = " (target <= 2 s)" if size == 256 else ""
            print(f"preview sheet, 4 views x (source, plain, maps) at {size}^2: {t:.2f} s{target}")
            ok &= t <= 2.0 or size != 256
        result = preview(job, size=256)
        for r in result.rms:
            print(
                f"  {r['view']}: RMS from the source render: plain {r['plain_rms']:.4f}, "
                f"normal-mapped {r['normal_mapped_rms']:.4f}"
            )
        start = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-P",
                "-m",
                "texbake",
                "preview",
                str(folder / "highpoly.yaml"),
                "-o",
                str(folder / "p.png"),
                "--size",
                "256",
                "-q",
            ],
            check=True,
        )
        print(f"  texbake preview --size 256, whole process: {time.perf_counter() - start:.2f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
