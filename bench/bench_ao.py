"""AO of stanford-bunny-uv.obj (69k faces, its UVs), 1024^2, 64 samples per texel.

Targets on the 2-core machine: the whole `texbake bake` process <= 6.5 s
(Blender 4.5's Cycles CPU baker: 25 s for the bake, 26 s as a process), and
the ray phase at >= 85% of the raw embreex occlusion rate for the same rays,
measured here in the same run. Also prints the noise: RMS difference
between the 64-sample bake and a 1024-sample one.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np

from texbake.bake.ao import bake_ao, geometric_normals, offset_normals
from texbake.bake.rasterize import rasterize
from texbake.io.images import read_image
from texbake.io.meshes import load_mesh
from texbake.raytrace.sampling import base_pattern, hemisphere_rays
from texbake.raytrace.scene import RayScene
from texbake.uv.layout import existing_layout

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny-uv.obj"
SIZE, SAMPLES = 1024, 64
CONFIG = f"""
version: 1
meshes: [{{path: {MESH}, name: bunny}}]
uv: {{mode: existing}}
bake:
  resolution: {SIZE}
  margin: 4
  maps: [{{type: ao, samples: {SAMPLES}, output: ao.exr, pixel_type: float}}]
  mesh_output: null
"""


def raw_embreex_rate(scene: RayScene, origins: np.ndarray, directions: np.ndarray) -> float:
    """Rays per second of embreex's OCCLUDED query alone on the same rays, both cores, same chunks."""
    emb = scene._scene
    step = 1 << 17
    spans = [(a, min(a + step, len(origins))) for a in range(0, len(origins), step)]
    start = time.perf_counter()
    with ThreadPoolExecutor(scene.threads) as pool:
        list(
            pool.map(
                lambda ab: emb.run(
                    origins[ab[0] : ab[1]], directions[ab[0] : ab[1]], dists=scene.diagonal, query="OCCLUDED"
                ),
                spans,
            )
        )
    return len(origins) / (time.perf_counter() - start)


def main() -> int:
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp, "ao.yaml")
        config.write_text(CONFIG)
        subprocess.run([sys.executable, "-P", "-m", "texbake", "bake", str(config), "-q"], check=True)  # warm caches
        start = time.perf_counter()
        subprocess.run([sys.executable, "-P", "-m", "texbake", "bake", str(config), "-q"], check=True)
        process = time.perf_counter() - start
        baked, _ = read_image(Path(tmp, "ao.exr"))

    mesh = load_mesh(MESH)
    surface, _ = rasterize(mesh, existing_layout(mesh), SIZE, SIZE)
    face_normals = geometric_normals(mesh.positions, mesh.faces)
    with RayScene([mesh], threads=numba.get_num_threads()) as scene:
        rays = len(surface) * SAMPLES
        # Every ray of the bake, generated once, for embreex alone.
        origins = np.empty((rays, 3), np.float32)
        directions = np.empty_like(origins)
        hemisphere_rays(
            surface.position,
            surface.normal,
            offset_normals(surface, face_normals),
            surface.linear_index,
            base_pattern(SAMPLES),
            np.uint64(0),
            np.float32(scene.epsilon),
            origins,
            directions,
        )
        # Alternate the two, best of 3 each: the machine's speed drifts between runs.
        bake_times, raw_rates = [], []
        for _ in range(3):
            t = time.perf_counter()
            ao64 = bake_ao(surface, scene, face_normals, samples=SAMPLES).ao
            bake_times.append(time.perf_counter() - t)
            raw_rates.append(raw_embreex_rate(scene, origins, directions))
        bake_seconds, raw = min(bake_times), max(raw_rates)
        del origins, directions
        ao1024 = bake_ao(surface, scene, face_normals, samples=1024).ao

    ours = rays / bake_seconds
    print(
        f"mesh: {MESH.name}, {len(mesh.faces)} faces; {SIZE}^2, {len(surface)} texels x {SAMPLES} = {rays / 1e6:.1f} M rays; threads {numba.get_num_threads()}"
    )
    print(f"whole process (texbake bake):   {process:6.2f} s   (target <= 6.5 s; Cycles: 26 s)")
    print(f"AO bake (rays + sampling):      {bake_seconds:6.2f} s   {ours / 1e6:.2f} M rays/s")
    print(f"raw embreex OCCLUDED, same rays:          {raw / 1e6:.2f} M rays/s")
    print(f"ray phase vs raw:               {ours / raw:6.1%}   (target >= 85%)")
    print(f"noise: RMS(64 spp - 1024 spp) = {np.sqrt(np.mean((ao64 - ao1024) ** 2)):.4f}; mean AO {ao64.mean():.4f}")
    file_values = baked[surface.pixel[:, 1], surface.pixel[:, 0], 0]
    print(f"determinism: |CLI bake - library bake| max = {np.abs(file_values - ao64).max():.2e}")
    return 0 if process <= 6.5 and ours / raw >= 0.85 else 1


if __name__ == "__main__":
    sys.exit(main())
