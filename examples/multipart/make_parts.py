"""Make a two-part asset: a chest body and its lid, low (boxes) and high (the boxes with planks cut in).

Run from the project root: `python examples/multipart/make_parts.py`, then
`texbake bake examples/multipart/chest.yaml`. The lid sits on the body, so a body texel near the top
would find the lid's high surface first; paired by name (`body_low` <-> `body_high`, `lid_low` <->
`lid_high`), each part only sees its own.
"""

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def box(extents, z0, high: bool, planks_along: int) -> trimesh.Trimesh:
    """A box standing on z = z0; the high one finely subdivided, with grooves between planks pressed in."""
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0, 0, z0 + extents[2] / 2])
    mesh.unmerge_vertices()  # hard edges: every face its own vertices, so its own flat normal
    if not high:
        return mesh
    vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=0.01)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    # Planks 0.1 wide along one axis: a 4 mm deep groove of smooth profile at every seam between them.
    x = mesh.vertices[:, planks_along]
    groove = np.exp(-((((x / 0.1) - np.round(x / 0.1)) * 0.1 / 0.008) ** 2))
    mesh.vertices -= 0.004 * groove[:, None] * mesh.vertex_normals
    return mesh


def scene(high: bool) -> trimesh.Scene:
    suffix = "high" if high else "low"
    out = trimesh.Scene()
    out.add_geometry(box((1.0, 0.7, 0.6), 0.0, high, 0), node_name=f"body_{suffix}", geom_name=f"body_{suffix}")
    out.add_geometry(box((1.04, 0.74, 0.12), 0.6, high, 1), node_name=f"lid_{suffix}", geom_name=f"lid_{suffix}")
    return out


scene(False).export(HERE / "chest_low.obj")
scene(True).export(HERE / "chest_high.obj")
print(f"{HERE / 'chest_low.obj'}, {HERE / 'chest_high.obj'}")
