"""UDIM bakes: seconds and peak memory of albedo, tangent-space normal (bumped) and AO at 2048^2 per tile
over a 10-tile layout of a 277k-face mesh (stanford-bunny, Loop-subdivided once; its faces split into
ten slabs along x, each unwrapped by xatlas into its own tile), against the same maps of the same charts
in one 0-1 layout of 6144^2 (the ten tiles as cells of a 4 x 3 grid); and peak memory at 2, 5 and 10
tiles.

Target (issue: VFX interchange): memory does not grow with the tile count beyond one tile's buffers plus
the scene. Each bake runs in a child process; its peak resident set size is the child's own.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from _timing import bake_in_child

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny.obj"
TILES = 10


def _layouts(folder: Path) -> tuple[Path, Path]:
    """The 10-tile OBJ and the one-square OBJ of the same charts."""
    import trimesh
    import xatlas

    base = trimesh.load(MESH, process=False, force="mesh")
    vertices, faces = trimesh.remesh.subdivide_loop(base.vertices, base.faces, iterations=1)
    x = vertices[faces].mean(axis=1)[:, 0]
    edges = np.quantile(x, np.linspace(0, 1, TILES + 1)[1:-1])
    slab = np.searchsorted(edges, x)
    pieces = []
    for k in range(TILES):
        own = faces[slab == k]
        used, local = np.unique(own, return_inverse=True)
        vmap, indices, uvs = xatlas.parametrize(vertices[used], local.reshape(-1, 3))
        pieces.append((vertices[used][vmap], indices, uvs))
    tiled, grid = folder / "tiles.obj", folder / "square.obj"
    for path, place in ((tiled, lambda k, uv: uv + [k, 0]), (grid, lambda k, uv: (uv + [k % 4, k // 4]) / 4)):
        lines, offset = [], 1
        for k, (v, f, uv) in enumerate(pieces):
            lines += [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in v]
            lines += [f"vt {a:.6f} {b:.6f}" for a, b in place(k, uv)]
            lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in f + offset]
            offset += len(v)
        path.write_text("\n".join(lines) + "\n")
    return tiled, grid


def _config(folder: Path, mesh: Path, resolution: int, tiles: bool, samples: int) -> Path:
    name = ".<UDIM>" if tiles else ""
    config = folder / f"{mesh.stem}_{resolution}.yaml"
    config.write_text(
        f"""version: 1
meshes: [{{path: {mesh}, name: bunny}}]
uv: {{mode: existing}}
textures:
  wood: {{type: wood, coords: position, transform: {{scale: 8}}}}
  grain: {{type: fbm, octaves: 4, coords: position, transform: {{scale: 40}}}}
bake:
  resolution: {resolution}
  margin: 4
  maps:
    - {{type: albedo, texture: wood, output: "out/{{mesh}}_albedo{name}.png"}}
    - {{type: normal, space: tangent, bump: grain, strength: 0.3, output: "out/{{mesh}}_normal{name}.png"}}
    - {{type: ao, samples: {samples}, output: "out/{{mesh}}_ao{name}.png"}}
  mesh_output: null
"""
    )
    return config


def _bake(config: Path) -> tuple[float, float, int]:
    """Seconds, peak GiB and covered texels of `texbake bake` in a child process."""
    seconds, peak, summary = bake_in_child(config)
    return seconds, peak, sum(m["covered_texels"] for m in summary["meshes"])


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=16, help="AO samples per texel")
    args = parser.parse_args()
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        tiled, square = _layouts(folder)
        # (The square's cells are 1536^2: its charts get 0.56 of the tiles' covered texels.)
        print(f"{'layout':<28} {'texels':>7} {'covered':>8} {'seconds':>8} {'s / M covered':>13} {'peak GiB':>9}")
        for label, mesh, resolution, tiles in (
            (f"{TILES} UDIM tiles of 2048^2", tiled, 2048, True),
            ("one 0-1 square of 6144^2", square, 6144, False),
        ):
            seconds, peak, covered = _bake(_config(folder, mesh, resolution, tiles, args.samples))
            texels = (TILES if tiles else 1) * resolution**2 / 1e6
            rate = seconds / (covered / 1e6)
            print(f"{label:<28} {texels:>6.1f}M {covered / 1e6:>7.1f}M {seconds:>8.1f} {rate:>13.2f} {peak:>9.2f}")
        # Peak memory against the tile count: the first 2 and 5 slabs' tiles (the others' faces dropped).
        print(f"{'tiles':>5} {'peak GiB':>9}")
        text = tiled.read_text().splitlines()
        for count in (2, 5, TILES):
            kept = [line for line in text if not line.startswith("f ") or _tile_of(line, text) < count]
            few = folder / f"tiles_{count}.obj"
            few.write_text("\n".join(kept) + "\n")
            _, peak, _ = _bake(_config(folder, few, 2048, True, args.samples))
            print(f"{count:>5} {peak:>9.2f}")
    return 0


_UVS: dict[int, list[float]] = {}


def _tile_of(face: str, text: list[str]) -> int:
    """The u tile of a face line's first corner (the slabs lie along u)."""
    if not _UVS:
        _UVS.update(enumerate((float(line.split()[1]) for line in text if line.startswith("vt ")), start=1))
    return int(_UVS[int(face.split()[1].split("/")[1])])


if __name__ == "__main__":
    sys.exit(main())
