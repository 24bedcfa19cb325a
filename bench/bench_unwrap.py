"""Unwrap time, utilization and stretch for every mesh in ../shared/meshes.

texbake's unwrap (meshes of 20k faces or more are charted in parallel pieces
and packed once) against xatlas with default chart options in one process,
in the same run, at the same resolution (1024) and padding (4); for the
bunny also both at padding 0 (xatlas's own default). Target: <= 10 s for
stanford-bunny.obj with utilization and stretch no worse than xatlas's.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

from texbake.io.meshes import load_mesh
from texbake.uv.metrics import layout_metrics

MESHES = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"
RESOLUTION, PADDING = 1024, 4
# The module (texbake.uv's `unwrap` attribute is the function of the same name).
unwrap_module = importlib.import_module("texbake.uv.unwrap")


def timed(mesh, native: bool, resolution: int = RESOLUTION, padding: int = PADDING):
    start = time.perf_counter()
    if native:
        layout = unwrap_module.xatlas_native(mesh, resolution, padding)
    else:
        layout = unwrap_module.unwrap(mesh, resolution, padding)
    return time.perf_counter() - start, layout_metrics(mesh, layout, RESOLUTION), layout.method


def main() -> int:
    if not MESHES.is_dir():
        print(f"skipped: {MESHES} not present")
        return 0
    print(
        f"{'mesh':24s} {'faces':>6s}  {'method':34s} {'seconds':>7s} {'util':>6s} {'L2':>6s} {'angle':>6s} {'charts':>6s}"
    )
    ok = True
    for path in sorted(MESHES.glob("*.obj")):
        mesh = load_mesh(path)
        rows = [("xatlas, same settings", *timed(mesh, native=True)), ("texbake", *timed(mesh, native=False))]
        if path.name == "stanford-bunny.obj":
            # xatlas's own defaults (padding 0, its own resolution), against texbake at padding 0.
            rows += [
                ("xatlas defaults (pad 0)", *timed(mesh, True, 0, 0)),
                ("texbake (pad 0)", *timed(mesh, False, RESOLUTION, 0)),
            ]
        for label, sec, m, method in rows:
            name = f"{label}: {method}"
            print(
                f"{path.name:24s} {len(mesh.faces):6d}  {name:34s} {sec:7.2f} {m.utilization:6.1%} {m.stretch_l2:6.3f} "
                f"{m.angle_distortion:6.3f} {m.charts:6d}"
            )
        if path.name == "stanford-bunny.obj":
            (_, t0, m0, _), (_, t1, m1, _), (_, t2, m2, _), (_, t3, m3, _) = rows
            met = t1 <= 10 and m1.utilization >= m0.utilization - 0.005 and m1.stretch_l2 <= m0.stretch_l2 + 1e-3
            ok &= met
            print(
                f"bunny, same settings: {t0 / t1:.1f}x faster; <= 10 s with utilization and stretch no worse: {'met' if met else 'MISSED'}"
            )
            print(
                f"bunny, padding 0: {t2 / t3:.1f}x faster; utilization {m3.utilization:.1%} vs {m2.utilization:.1%},"
                f" stretch {m3.stretch_l2:.3f} vs {m2.stretch_l2:.3f}"
            )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
