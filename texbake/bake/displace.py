"""Displacement mapping: P' = P + scale h(P) N on a subdivided copy of a mesh (the seed's displacement
beside bump mapping), to be written and used as the high-poly `source` of a bake onto the original.

Vertices are welded by position before they move (a file's vertices are split at its UV seams; each
copy would read the height at its own UVs and crack the surface open), so every copy of a point moves
by the mean of their heights along their mean normal, and the displaced mesh's normals are recomputed
from its faces (area-weighted, welded).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from texbake.io.meshes import Mesh

# Faces a displaced mesh may have (each subdivision level multiplies them by 4).
MAX_FACES = 50_000_000


def too_many_faces(mesh: Mesh, levels: int) -> str | None:
    """Why `levels` subdivisions of `mesh` are refused (more than MAX_FACES faces), or None."""
    faces = len(mesh.faces) * 4**levels
    return f"{faces:,} faces is more than {MAX_FACES:,}" if faces > MAX_FACES else None


def write_displaced(path: str | Path, mesh: Mesh) -> None:
    """Write a displaced mesh with its UVs (zeros where the mesh had none), as OBJ, GLB or PLY."""
    from dataclasses import replace

    from texbake.io.meshes import write_layout_mesh
    from texbake.uv.layout import existing_layout

    if mesh.uv is None:
        mesh = replace(mesh, uv=np.zeros((len(mesh.positions), 2)))
    write_layout_mesh(path, mesh, existing_layout(mesh))


def subdivide(mesh: Mesh, levels: int) -> Mesh:
    """Each triangle split into 4 (edge midpoints), `levels` times; UVs and normals interpolated."""
    import trimesh

    positions, faces = mesh.positions, mesh.faces
    attributes: dict[str, np.ndarray] = {"normals": mesh.normals}
    if mesh.uv is not None:
        attributes["uv"] = mesh.uv
    for _ in range(levels):
        positions, faces, attributes = trimesh.remesh.subdivide(positions, faces, vertex_attributes=attributes)
    normals = attributes["normals"]
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    return Mesh(
        mesh.name,
        np.asarray(positions, np.float64),
        np.asarray(faces, np.int64),
        normals,
        attributes.get("uv"),
        mesh.source,
    )


def vertex_normals(positions: np.ndarray, faces: np.ndarray, weld: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit normals, summed over the vertices that share a position (`weld`)."""
    tri = positions[faces]
    area_normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # length: twice the area
    total = np.zeros((int(weld.max()) + 1, 3))
    for k in range(3):
        np.add.at(total, weld[faces[:, k]], area_normal)
    n = total[weld]
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)


def displace(
    mesh: Mesh, node: Any, scale: float, levels: int, named: dict[str, Any] | None = None, base_dir: Path = Path(".")
) -> Mesh:
    """The mesh subdivided `levels` times with every vertex moved by scale * h along its normal.

    Parameters
    ----------
    node : texture node (a config model)
        The height h, read at the vertices' UVs, positions and normals (its first channel).
    named : dict, optional
        Named nodes `node` refers to.
    """
    from texbake.textures.graph import Samples, evaluate
    from texbake.textures.nodes import record

    fine = subdivide(mesh, levels)
    _, weld = np.unique(fine.positions, axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    samples = Samples(
        uv=fine.uv, position=fine.positions, normal=fine.normals, base_dir=base_dir, named=record(dict(named or {}))
    )
    height = evaluate(record(node), samples)[:, 0]
    # One height and one normal per position, so that copies of a point split at a seam stay together.
    count = np.bincount(weld).astype(np.float64)
    mean_height = (np.bincount(weld, height) / count)[weld]
    normal = np.zeros((len(count), 3))
    np.add.at(normal, weld, fine.normals)
    normal = normal[weld] / np.maximum(np.linalg.norm(normal[weld], axis=1, keepdims=True), 1e-30)
    moved = fine.positions + (scale * mean_height)[:, None] * normal
    return Mesh(mesh.name, moved, fine.faces, vertex_normals(moved, fine.faces, weld), fine.uv, mesh.source)
