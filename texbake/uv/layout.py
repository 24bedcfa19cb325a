"""The UV layout a mesh is baked into."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from texbake.errors import InputError
from texbake.io.meshes import Mesh


@dataclass(frozen=True)
class UVLayout:
    """UVs of a mesh, with vertices split at UV seams.

    Attributes
    ----------
    uv : (V', 2) float64
        u right, v up; (0, 0) is the bottom-left of the texture.
    faces : (F, 3) int64
        Indices into `uv`; face i is face i of the mesh.
    vertex_map : (V',) int64
        Mesh vertex of each layout vertex.
    method : str
        What made it: `existing`, `xatlas`, or `fallback: box projection + xatlas pack`.
    charts : int or None
        Number of charts, where the method knows it.
    face_valid : (F,) bool or None
        Faces the layout really maps (a projector's: facing it, in its frustum); None: all.
    face_rank : (F,) float or None
        Where faces overlap in UV, the lowest rank owns the texel (a projector's: distance); None: face order.
    """

    uv: np.ndarray
    faces: np.ndarray
    vertex_map: np.ndarray
    method: str
    charts: int | None = None
    face_valid: np.ndarray | None = None
    face_rank: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.uv.ndim != 2 or self.uv.shape[1] != 2:
            raise ValueError(f"uv must be (V, 2), got {self.uv.shape}")
        if self.vertex_map.shape != (len(self.uv),):
            raise ValueError("vertex_map must have one entry per UV vertex")


def existing_layout(mesh: Mesh) -> UVLayout:
    """The mesh's own UVs; an error if it has none."""
    if mesh.uv is None:
        where = mesh.source or mesh.name
        raise InputError(f"{where}: mesh has no UVs; use uv.mode: unwrap")
    if not np.isfinite(mesh.uv).all():
        raise InputError(f"{mesh.source or mesh.name}: mesh has non-finite UVs")
    return UVLayout(
        uv=mesh.uv,
        faces=mesh.faces,
        vertex_map=np.arange(len(mesh.positions), dtype=np.int64),
        method="existing",
    )


def by_sets(mesh: Mesh, face_set: np.ndarray, make: Callable[[Mesh], UVLayout]) -> UVLayout:
    """Each texture set's faces laid out on their own by `make` (the job's layout method), every set in the
    whole unit square: the sets lie over one another, as Substance Painter's texture sets, and no chart
    crosses a set's border.

    Parameters
    ----------
    face_set : (F,) int
        The texture set of each face.
    make : callable
        make(mesh) -> UVLayout of a mesh of one set's faces.
    """
    uv_parts, vmap_parts, methods = [], [], []
    faces = np.empty_like(mesh.faces)
    start, charts = 0, 0
    for k in np.unique(face_set):
        group = np.flatnonzero(face_set == k)
        used, local = np.unique(mesh.faces[group], return_inverse=True)
        own_uv = None if mesh.uv is None else mesh.uv[used]
        part = make(
            Mesh(mesh.name, mesh.positions[used], local.reshape(-1, 3), mesh.normals[used], own_uv, mesh.source)
        )
        uv_parts.append(part.uv)
        vmap_parts.append(used[part.vertex_map])
        faces[group] = part.faces + start
        start += len(part.uv)
        charts += part.charts or 0
        methods.append(part.method)
    return UVLayout(
        uv=np.concatenate(uv_parts),
        faces=faces,
        vertex_map=np.concatenate(vmap_parts),
        method=f"{methods[0]}, a square per texture set",
        charts=charts or None,
    )
