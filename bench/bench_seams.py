"""Seams: how far apart the two sides of every UV seam read, at MIP levels 0-4 of a baked map,
with the margin extended from the nearest texel (`extend`) and continued across the seam
(`adjacent_faces`).

spot and the bunny are unwrapped with xatlas and baked to AO at 1024^2 with a 16-texel margin. For every
mesh edge whose two faces have different UVs, points at 20/50/80% along it are read on both sides
(bilinear) in each MIP level (2x2 box means of the map); the figure is the mean |difference|.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
LEVELS = 5


def _bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    h, w = image.shape
    x = np.clip(uv[:, 0] * w - 0.5, 0, w - 1)
    y = np.clip((1 - uv[:, 1]) * h - 0.5, 0, h - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    top = image[y0, x0] * (1 - fx) + image[y0, x1] * fx
    bottom = image[y1, x0] * (1 - fx) + image[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def seam_points(obj: Path) -> tuple[np.ndarray, np.ndarray]:
    """(S, 2) UVs on each side of the seams of a baked OBJ (its faces carry the bake's UVs)."""
    from texbake.io.meshes import load_mesh

    mesh = load_mesh(obj)
    # Vertices with one position are one 3D vertex; faces that share a 3D edge but not its UVs meet at a seam.
    _, vid = np.unique(np.round(mesh.positions, 6), axis=0, return_inverse=True)
    vid = vid.reshape(-1)
    corners = vid[mesh.faces]
    edges: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
    for f in range(len(corners)):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            key = (min(corners[f, i], corners[f, j]), max(corners[f, i], corners[f, j]))
            edges.setdefault(key, []).append((f, i, j))
    side_a, side_b = [], []
    assert mesh.uv is not None
    for users in edges.values():
        if len(users) != 2:
            continue
        (f, i, j), (g, k, m) = users
        uf = mesh.uv[mesh.faces[f, [i, j]]]
        ug = mesh.uv[mesh.faces[g, [k, m]]]
        if corners[f, i] != corners[g, k]:
            ug = ug[::-1]
        if np.abs(uf - ug).max() < 1e-6:
            continue  # not a seam
        for t in (0.2, 0.5, 0.8):
            side_a.append(uf[0] * (1 - t) + uf[1] * t)
            side_b.append(ug[0] * (1 - t) + ug[1] * t)
    return np.array(side_a), np.array(side_b)


def measure(mesh: Path, mode: str, folder: Path) -> tuple[list[float], float, int]:
    from texbake import bake_job
    from texbake.io.images import read_image

    config = {
        "version": 1,
        "meshes": [{"path": str(mesh), "name": "m"}],
        "uv": {"mode": "unwrap"},
        "bake": {
            "resolution": 1024,
            "margin": 16,
            "margin_mode": mode,
            "mesh_formats": ["obj"],
            "mesh_output": "{mesh}_" + mode,
            "maps": [{"type": "ao", "samples": 64, "output": "m_ao_" + mode + ".png"}],
        },
    }
    start = time.perf_counter()
    bake_job(config, out_dir=folder, base_dir=folder, allow_outside=True)
    seconds = time.perf_counter() - start
    image = read_image(folder / f"m_ao_{mode}.png")[0][..., 0].astype(np.float64)
    a, b = seam_points(folder / f"m_{mode}.obj")
    diffs = []
    level = image
    for _ in range(LEVELS):
        diffs.append(float(np.abs(_bilinear(level, a) - _bilinear(level, b)).mean()))
        h, w = level.shape
        level = level[: h // 2 * 2, : w // 2 * 2].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))
    return diffs, seconds, len(a)


def main() -> int:
    for name in ("spot.obj", "stanford-bunny.obj"):
        mesh = SHARED / name
        if not mesh.is_file():
            print(f"{mesh}: not present, skipped")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            results = {mode: measure(mesh, mode, Path(tmp)) for mode in ("extend", "adjacent_faces")}
        for mode, (diffs, seconds, count) in results.items():
            levels = ", ".join(f"L{i} {d:.4f}" for i, d in enumerate(diffs))
            print(
                f"{name} AO 1024^2, margin 16 {mode:14}: mean |side A - side B| over {count} seam points: {levels}"
                f"  (bake {seconds:.1f} s)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
