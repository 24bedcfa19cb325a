"""Texture sets: seconds, peak memory and texel density of albedo, tangent-space normal (bumped) and AO
on a 69k-face mesh (stanford-bunny) of three materials (bands along y: `base`, `body`, `head`, as an
artist splits a character into sets), unwrapped by xatlas:

- `texture_sets: material`: each material's charts packed into its own 2048^2 square (three sets);
- `texture_sets: atlas`: one 2048^2 atlas for all three (the peer: the same maps of the same mesh);

and, per layout, the covered texels per unit of surface area (the density a set gains over its share
of one atlas) and the texels covered twice (a layout whose charts overlap is not a result). Each bake runs in a child process; its peak resident set size is the child's own.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from _timing import bake_in_child

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny.obj"
BANDS = ("base", "body", "head")


def _mesh(folder: Path) -> tuple[Path, float]:
    """The three-material OBJ (no UVs: the bake unwraps it), and its surface area."""
    import trimesh

    base = trimesh.load(MESH, process=False, force="mesh")
    vertices, faces = np.asarray(base.vertices), np.asarray(base.faces)
    y = vertices[faces].mean(axis=1)[:, 1]
    band = np.searchsorted(np.quantile(y, [0.3, 0.7]), y)
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in vertices]
    order = np.argsort(band, kind="stable")
    for k, name in enumerate(BANDS):
        lines.append(f"usemtl {name}")
        lines += [f"f {a} {b} {c}" for a, b, c in faces[order[band[order] == k]] + 1]
    path = folder / "bunny3.obj"
    path.write_text("\n".join(lines) + "\n")
    p = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    return path, float(area)


def _config(folder: Path, mesh: Path, sets: str, samples: int) -> Path:
    name = "_{material}" if sets == "material" else ""
    config = folder / f"{sets}.yaml"
    config.write_text(
        f"""version: 1
meshes: [{{path: {mesh}, name: bunny}}]
uv: {{mode: unwrap, padding: 4}}
textures:
  wood: {{type: wood, coords: position, transform: {{scale: 8}}}}
  grain: {{type: fbm, octaves: 4, coords: position, transform: {{scale: 40}}}}
bake:
  resolution: 2048
  margin: 4
  texture_sets: {sets}
  maps:
    - {{type: albedo, texture: wood, output: "out/{{mesh}}{name}_albedo.png"}}
    - {{type: normal, space: tangent, bump: grain, strength: 0.3, output: "out/{{mesh}}{name}_normal.png"}}
    - {{type: ao, samples: {samples}, output: "out/{{mesh}}{name}_ao.png"}}
  mesh_formats: [obj]
"""
    )
    return config


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=16, help="AO samples per texel")
    args = parser.parse_args()
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mesh, area = _mesh(folder)
        print(
            f"{'layout':<34} {'images':>6} {'covered':>8} {'twice':>7} {'texels / area':>13} {'uv s':>6}"
            f" {'seconds':>8} {'peak GiB':>9}"
        )
        for label, sets in (("a 2048^2 set per material (3)", "material"), ("one 2048^2 atlas", "atlas")):
            seconds, peak, summary = bake_in_child(_config(folder, mesh, sets, args.samples))
            m = summary["meshes"][0]
            images = max(1, len(m["texture_sets"]))
            covered, twice = m["covered_texels"], m["overlap_texels"]
            uv = m["seconds"].get("uv", 0.0)
            print(
                f"{label:<34} {images:>6} {covered / 1e6:>7.2f}M {twice / 1e6:>6.3f}M {covered / area:>13.0f}"
                f" {uv:>6.1f} {seconds:>8.1f} {peak:>9.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
