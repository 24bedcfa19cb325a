"""Normal + AO transfer from stanford-bunny.obj (69k faces) onto a 5000-face decimated copy, 2048^2,
16 AO samples (issue 6): seconds, peak memory, and AO rays per second against raw embreex.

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

    with tempfile.TemporaryDirectory() as tmp:
        high = trimesh.load(MESH, process=False, force="mesh")
        high.simplify_quadric_decimation(face_count=5000).export(Path(tmp, "low.obj"))
        Path(tmp, "t.yaml").write_text(
            f"version: 1\nmeshes: [{{path: low.obj}}]\nbake:\n  resolution: {SIZE}\n  maps:\n"
            f"    - {{type: normal, space: tangent, source: {MESH}, output: n.png}}\n"
            f"    - {{type: ao, samples: {SAMPLES}, source: {MESH}, output: ao.png}}\n  mesh_output: null\n"
        )
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "texbake", "bake", str(Path(tmp, "t.yaml")), "--json"],
                              check=True, capture_output=True, text=True)  # fmt: skip
        seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    mesh = json.loads(proc.stdout)["meshes"][0]
    texels, ao_seconds = mesh["covered_texels"], mesh["seconds"]["ao"]
    ao_rays = texels * (SAMPLES + 1)  # the match ray and the hemisphere
    print(f"{SIZE}^2, {texels} texels: whole process {seconds:.1f} s, peak memory {peak:.2f} GiB")
    print(f"stages: {', '.join(f'{k} {v:.2f}s' for k, v in mesh['seconds'].items())}")

    # Raw embreex: the same number of cosine rays from random points of the high mesh, both cores.
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.asarray(high.vertices, np.float32), np.asarray(high.faces, np.int32))
    rng = np.random.default_rng(0)
    face = rng.integers(0, len(high.faces), ao_rays)
    tri = np.asarray(high.vertices)[np.asarray(high.faces)[face]]
    b = rng.dirichlet([1, 1, 1], ao_rays)[:, :, None]
    n = np.asarray(high.face_normals)[face]
    d = rng.normal(size=(ao_rays, 3))
    d = np.where((d * n).sum(1, keepdims=True) < 0, -d, d)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = ((b * tri).sum(axis=1) + 1e-5 * n).astype(np.float32)
    d = d.astype(np.float32)
    spans = [(a, min(a + (1 << 17), ao_rays)) for a in range(0, ao_rays, 1 << 17)]
    t = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda s: scene.run(o[s[0]:s[1]], d[s[0]:s[1]], query="OCCLUDED"), spans))
    raw = ao_rays / (time.perf_counter() - t)
    print(f"AO stage {ao_rays / ao_seconds / 1e6:.2f} M rays/s (match + hemisphere, with shading); "
          f"raw embreex OCCLUDED {raw / 1e6:.2f} M rays/s on as many incoherent rays")
    return 0


if __name__ == "__main__":
    sys.exit(main())
