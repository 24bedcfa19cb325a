"""Baking into vertices (`target: vertices`): light in a mesh instead of a texture.

Each face carries four samples (its centroid and a point toward each corner); the bakers see them as a
Surface (its texels those of the bake layout the samples fall in: textures read in UV space, such as a
radiosity's albedo, are read where a texture bake reads them; samples sharing a texel share its random
numbers). A vertex's value is the mean of the samples of the faces around it, each weighted by its face's
area and its barycentric weight toward the vertex, summed over every copy of the vertex's position (a
file splits vertices at UV seams and hard edges: their colors agree).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from texbake.bake.surface import FaceData, Surface
from texbake.io.meshes import Mesh

# Barycentric sample points per face: a point toward each corner, and the centroid.
_PATTERN = np.array([[4.0, 1.0, 1.0], [1.0, 4.0, 1.0], [1.0, 1.0, 4.0], [1.0, 1.0, 1.0]])
_PATTERN /= _PATTERN.sum(axis=1, keepdims=True)


def vertex_surface(mesh: Mesh, layout: Any, width: int, height: int) -> Surface:
    """The samples of every face of `mesh` as a Surface (one row per sample). Each sample's `pixel` is
    the texel of the `width` x `height` bake its layout UV falls in, so that textures read in UV space
    (a radiosity's albedo) are read where the texture bake would read them."""
    f = len(mesh.faces)
    k = len(_PATTERN)
    face = np.repeat(np.arange(f, dtype=np.int32), k)
    bary = np.tile(_PATTERN, (f, 1)).astype(np.float32)

    def at_samples(corner_values: np.ndarray) -> np.ndarray:
        return np.einsum("sk,skc->sc", bary.astype(np.float64), np.repeat(corner_values, k, axis=0))

    position = at_samples(mesh.positions[mesh.faces])
    normals = at_samples(mesh.normals[mesh.faces])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    uv = at_samples(layout.uv[layout.faces])
    pixel = np.column_stack(
        [np.clip(np.floor(uv[:, 0] * width), 0, width - 1), np.clip(np.floor((1.0 - uv[:, 1]) * height), 0, height - 1)]
    ).astype(np.int32)
    return Surface(
        width=width,
        height=height,
        pixel=pixel,
        face=face,
        bary=bary,
        position=position.astype(np.float32),
        normal=normals.astype(np.float32),
        faces=FaceData(dposition=np.zeros((f, 6))),
    )


def to_vertices(values: np.ndarray, mesh: Mesh) -> np.ndarray:
    """(V, C) per-vertex values from the (F * 4, C) values of `vertex_surface(mesh)`'s samples."""
    f = len(mesh.faces)
    k = len(_PATTERN)
    corners = mesh.positions[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    _, weld = np.unique(mesh.positions, axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    values = np.asarray(values, dtype=np.float64).reshape(f, k, -1)
    total = np.zeros((int(weld.max()) + 1, values.shape[2]))
    weight = np.zeros(len(total))
    for corner in range(3):
        w = area[:, None] * _PATTERN[None, :, corner]  # (F, k): each sample's pull toward this corner
        target = weld[mesh.faces[:, corner]]
        np.add.at(total, target, (values * w[:, :, None]).sum(axis=1))
        np.add.at(weight, target, w.sum(axis=1))
    return (total / np.maximum(weight, 1e-30)[:, None])[weld]
