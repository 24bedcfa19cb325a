"""Closest-point index (the fallback of high-to-low rays that miss): build seconds and queries per second on
Loop-subdivided stanford-bunny meshes of 1.1M and 4.4M faces, against trimesh's own closest-point query
(an r-tree over the triangles) on the 70k-face original where it finishes in reasonable time.

Target (issue: production scale): building the index costs no more than the rays it stands in for, under
1 s per million faces; the old median-split build took 15 s at 4.4M faces.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny.obj"


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _mesh(tm):
    from texbake.io.meshes import Mesh

    positions, faces = np.asarray(tm.vertices, np.float64), np.asarray(tm.faces, np.int64)
    return Mesh(name="high", positions=positions, faces=faces, normals=np.tile([0.0, 0.0, 1.0], (len(positions), 1)))


def _row(mesh, rng) -> None:
    """One line of the table: the index over `mesh` built and queried at points near its surface."""
    from texbake.raytrace.closest import ClosestPoints

    index, build = _timed(lambda: ClosestPoints(mesh))
    size = float(np.ptp(mesh.positions, axis=0).max())
    near = [
        mesh.positions[rng.integers(0, len(mesh.positions), n)] + rng.normal(0, 0.01 * size, (n, 3))
        for n in (125, 100_000)
    ]
    (_, t_few), (_, t_many) = (_timed(lambda p=points: index.query(p)) for points in near)
    per_million = build / len(mesh.faces) * 1e6
    print(f"{len(mesh.faces):>9} {build:>8.2f} {per_million:>12.2f} {t_few:>14.3f} {1e5 / t_many:>12.0f}")


def main() -> int:
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    import trimesh

    from texbake.raytrace.closest import ClosestPoints

    base = trimesh.load(MESH, process=False, force="mesh")
    rng = np.random.default_rng(0)
    # Compile the kernels first: their cost is paid once per install (numba's cache), not per bake.
    ClosestPoints(_mesh(trimesh.creation.box())).query(np.zeros((1, 3)))
    print(f"{'faces':>9} {'build s':>8} {'s / 1M faces':>12} {'125 queries s':>14} {'queries / s':>12}")
    mesh = base
    for level in range(4):
        mesh = mesh.subdivide() if level else mesh
        if level != 1:
            _row(_mesh(mesh), rng)
    # The peer on the original mesh: trimesh.proximity (r-tree), same points, same answers.
    try:
        import rtree  # noqa: F401
    except ImportError:
        print("peer skipped: trimesh's closest_point needs rtree (pip install rtree)")
        return 0
    points = base.vertices[rng.integers(0, len(base.vertices), 2000)] + rng.normal(0, 0.002, (2000, 3))
    m = _mesh(base)
    ours, t_ours = _timed(lambda: ClosestPoints(m).query(points))
    (_, dist, _), t_peer = _timed(lambda: trimesh.proximity.closest_point(base, points))
    print(
        f"{len(base.faces)} faces, 2000 queries with the build: texbake {t_ours:.2f} s, trimesh {t_peer:.2f} s"
        f" ({t_peer / t_ours:.1f}x); largest distance difference {np.abs(ours.distance - dist).max():.2e}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
