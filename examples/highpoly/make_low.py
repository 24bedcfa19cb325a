"""Make bunny_low.obj: a 5000-face decimated copy of ../shared/meshes/stanford-bunny.obj.

Run from the project root: `python examples/highpoly/make_low.py` (needs
`pip install ".[examples]"` for the quadric decimation). Then bake:
`texbake bake examples/highpoly/highpoly.yaml`.
"""

from pathlib import Path

import trimesh

HERE = Path(__file__).resolve().parent
HIGH = HERE.parents[2] / "shared" / "meshes" / "stanford-bunny.obj"

high = trimesh.load(HIGH, process=False, force="mesh")
low = high.simplify_quadric_decimation(face_count=5000)
low.export(HERE / "bunny_low.obj")
print(f"{HERE / 'bunny_low.obj'}: {len(low.faces)} faces from {len(high.faces)}")
