"""Normal + AO transfer from stanford-bunny.obj (69k faces) onto a 5000-face decimated copy, 2048^2,
16 AO samples: seconds, peak memory, and AO rays per second against raw embreex on the same rays.

Needs the decimation of the `examples` extra (fast-simplification) and ../shared/meshes.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

MESH = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "stanford-bunny.obj"
SIZE, SAMPLES = 2048, 16


def main() -> int:
    if not MESH.is_file():
        print(f"skipped: {MESH} not present")
        return 0
    try:
        import fast_simplification  # noqa: F401
    except ImportError:
        print("skipped: pip install '.[examples]' for the decimation")
        return 0
    import trimesh

    from texbake.io.meshes import load_mesh

    with tempfile.TemporaryDirectory() as tmp:
        high = trimesh.load(MESH, process=False, force="mesh")
        high.simplify_quadric_decimation(face_count=5000).export(Path(tmp, "low.obj"))
        low = load_mesh(Path(tmp, "low.obj"))  # the same low mesh for the same-rays comparison below
        Path(tmp, "t.yaml").write_text(
            f"version: 1\nmeshes: [{{path: low.obj}}]\nbake:\n  resolution: {SIZE}\n  maps:\n"
            f"    - {{type: normal, space: tangent, source: {MESH}, output: n.png}}\n"
            f"    - {{type: ao, samples: {SAMPLES}, source: {MESH}, output: ao.png}}\n  mesh_output: null\n"
        )
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-P", "-m", "texbake", "bake", str(Path(tmp, "t.yaml")), "--json"],
            check=True,
            capture_output=True,
            text=True,
        )
        seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    mesh = json.loads(proc.stdout)["meshes"][0]
    texels, ao_seconds = mesh["covered_texels"], mesh["seconds"]["ao"]
    ao_rays = texels * SAMPLES  # the match is shared with the normal map
    print(f"{SIZE}^2, {texels} texels: whole process {seconds:.1f} s, peak memory {peak:.2f} GiB")
    print(f"stages: {', '.join(f'{k} {v:.2f}s' for k, v in mesh['seconds'].items())}")
    print(
        f"AO stage in the process: {ao_rays / ao_seconds / 1e6:.2f} M rays/s ({SAMPLES} hemisphere rays a texel; the normal map found the matches)"
    )

    # Same rays, same run: texbake's AO of the high mesh at the matched points against raw embreex
    # OCCLUDED on exactly the rays it traces (its own generator, pattern and seed), both on 2 threads.
    from dataclasses import replace

    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    from texbake.bake.ao import bake_ao, geometric_normals, offset_normals
    from texbake.bake.rasterize import rasterize
    from texbake.bake.transfer import high_part, match
    from texbake.config.schema import UVSpec
    from texbake.raytrace.sampling import base_pattern, hemisphere_rays
    from texbake.uv import make_layout

    layout = make_layout(low, UVSpec(mode="unwrap"), SIZE)
    surface, _ = rasterize(low, layout, SIZE, SIZE)
    whole = high_part(MESH)
    t = time.perf_counter()
    m = match(surface, low, MESH, None, None, corners=layout.vertex_map[layout.faces])
    match_seconds = time.perf_counter() - t
    face_normals = geometric_normals(whole.mesh.positions, whole.mesh.faces)
    at = replace(
        surface,
        position=m.position.astype(np.float32),
        normal=m.normal.astype(np.float32),
        face=m.face.astype(np.int32),
    )
    origins = np.empty((len(at) * SAMPLES, 3), np.float32)
    directions = np.empty_like(origins)
    hemisphere_rays(
        at.position,
        at.normal,
        offset_normals(at, face_normals),
        at.linear_index,
        base_pattern(SAMPLES, "sobol", 0),
        np.uint64(0),
        np.float32(whole.scene.epsilon),
        origins,
        directions,
    )
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, whole.mesh.positions.astype(np.float32), whole.mesh.faces.astype(np.int32))
    reach = float(whole.scene.diagonal)
    spans = [(a, min(a + (1 << 17), len(origins))) for a in range(0, len(origins), 1 << 17)]
    # Alternate the two, best of 3 each: the machine's speed drifts between runs.
    ours_times, raw_times = [], []
    for _ in range(3):
        t = time.perf_counter()
        bake_ao(at, whole.scene, face_normals, samples=SAMPLES)
        ours_times.append(time.perf_counter() - t)
        t = time.perf_counter()
        with ThreadPoolExecutor(2) as pool:
            list(
                pool.map(
                    lambda s: scene.run(origins[s[0] : s[1]], directions[s[0] : s[1]], dists=reach, query="OCCLUDED"),
                    spans,
                )
            )
        raw_times.append(time.perf_counter() - t)
    ours, raw = len(origins) / min(ours_times), len(origins) / min(raw_times)
    print(
        f"match: {len(at)} rays in {match_seconds:.2f} s ({100 * (1 - m.hit.mean()):.2f}% fall back to the closest point)"
    )
    print(
        f"AO of the high mesh at the matches: texbake {ours / 1e6:.2f} M rays/s, raw embreex OCCLUDED on the same "
        f"{len(origins) / 1e6:.1f} M rays {raw / 1e6:.2f} M rays/s ({100 * ours / raw:.0f}%)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
