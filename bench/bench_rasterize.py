"""Rasterize stanford-bunny-uv.obj (69k faces, its own UVs) into a 4096^2 Surface.

Target: the rasterization itself under 1 s on the 2-core machine.
Prints the kernel alone (texel coverage + barycentrics) and the whole Surface
(plus overlap resolution and position/normal interpolation), best of 5 runs
after one warm-up that compiles or loads the cached kernels.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numba
from _timing import best_of

from texbake.bake.rasterize import rasterize
from texbake.io.meshes import load_mesh
from texbake.texel_cover import rasterize_texels
from texbake.uv.layout import existing_layout

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny-uv.obj"
SIZE = 4096
TARGET_SECONDS = 1.0


def main() -> int:
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    mesh = load_mesh(MESH)
    layout = existing_layout(mesh)
    rasterize(mesh, layout, 64, 64)  # warm-up: compile or load cached kernels

    pixel, _, _ = rasterize_texels(layout.uv, layout.faces, SIZE, SIZE)
    texels = len(pixel)
    kernel = best_of(5, lambda: rasterize_texels(layout.uv, layout.faces, SIZE, SIZE))
    whole = best_of(5, lambda: rasterize(mesh, layout, SIZE, SIZE))
    print(f"mesh: {MESH.name}, {len(mesh.faces)} faces; target {SIZE}x{SIZE}; threads: {numba.get_num_threads()}")
    print(f"covered texels: {texels} ({texels / SIZE**2:.1%})")
    print(f"rasterize kernel: {kernel:.3f} s  ({texels / kernel / 1e6:.1f} M texels/s)")
    print(f"whole Surface:    {whole:.3f} s  ({texels / whole / 1e6:.1f} M texels/s)")
    ok = kernel < TARGET_SECONDS
    print(f"target < {TARGET_SECONDS:.1f} s for the rasterization: {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
