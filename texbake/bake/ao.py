"""Ambient occlusion, ray-traced: the cosine-weighted open share of each texel's hemisphere.

AO = (1/pi) * integral over the hemisphere of V(w) cos(theta) dw. With
cosine-weighted directions the estimator is the mean of V over the samples,
so an unoccluded plane gets exactly 1. Rays leave p + epsilon * n_geometric
(n_geometric turned to the side of the shading normal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from texbake.bake.surface import Surface
from texbake.raytrace.sampling import base_pattern, hemisphere_rays
from texbake.raytrace.scene import RayScene

# Rays per task (one worker thread generates, traces and reduces them): about 30 bytes a ray.
RAYS_PER_TASK = 1 << 17


@dataclass(frozen=True)
class AOResult:
    """ao : (N,) float32 in [0, 1]; bent_normal : (N, 3) float32 unit, or None."""

    ao: np.ndarray
    bent_normal: np.ndarray | None


def geometric_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) unit face normals, counter-clockwise winding; zero for degenerate faces."""
    tri = positions[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1), 0.0)


def offset_normals(surface: Surface, face_normals: np.ndarray) -> np.ndarray:
    """Per texel: its face's geometric normal, turned toward the shading normal; (N, 3) float32."""
    ng = face_normals[surface.face].astype(np.float32)
    flip = (ng * surface.normal).sum(axis=1) < 0
    ng[flip] *= -1
    return ng


def bake_ao(
    surface: Surface,
    scene: RayScene,
    face_normals: np.ndarray,
    *,
    samples: int = 64,
    max_distance: float | None = None,
    falloff: str = "none",
    sampler: str = "sobol",
    seed: int = 0,
    bent_normal: bool = False,
) -> AOResult:
    """Ambient occlusion of every texel of `surface`.

    Parameters
    ----------
    surface : Surface
    scene : RayScene
        Holds every occluder (the surface's own mesh included).
    face_normals : (F, 3) float
        Geometric normals of the surface's mesh faces (for ray offsets).
    falloff : {'none', 'linear', 'smooth'}
        Weight of an occluder at distance t: 1, 1 - t/max_distance, or its smoothstep.

    Returns
    -------
    AOResult
    """
    n = len(surface)
    reach = float(max_distance or scene.diagonal)
    pattern = base_pattern(samples, sampler, seed)
    ao = np.empty(n, np.float32)
    bent = np.empty((n, 3), np.float32) if bent_normal else None
    offsets = offset_normals(surface, face_normals)
    ids = surface.linear_index
    per_task = max(1, RAYS_PER_TASK // samples)

    def task(start: int) -> None:
        # Generate, trace and reduce one run of texels on this worker thread.
        stop = min(start + per_task, n)
        count = (stop - start) * samples
        origins = np.empty((count, 3), np.float32)
        directions = np.empty((count, 3), np.float32)
        hemisphere_rays(
            surface.position[start:stop],
            surface.normal[start:stop],
            offsets[start:stop],
            ids[start:stop],
            pattern,
            np.uint64(seed),
            np.float32(scene.epsilon),
            origins,
            directions,
        )
        if falloff == "none":
            open_ = 1.0 - scene.occluded_batch(origins, directions, reach).reshape(-1, samples).astype(np.float32)
        else:
            t = scene.intersect_batch(origins, directions, reach)
            x = np.clip(t / reach, 0.0, 1.0)
            weight = 1.0 - x if falloff == "linear" else 1.0 - x * x * (3 - 2 * x)
            open_ = 1.0 - np.where(np.isfinite(t), weight, 0.0).astype(np.float32).reshape(-1, samples)
        ao[start:stop] = open_.mean(axis=1)
        if bent is not None:
            d = np.einsum("tsk,ts->tk", directions.reshape(-1, samples, 3), open_)
            length = np.linalg.norm(d, axis=1, keepdims=True)
            bent[start:stop] = np.where(length > 0, d / np.where(length > 0, length, 1), surface.normal[start:stop])

    scene.map(task, range(0, n, per_task))
    return AOResult(ao=ao, bent_normal=bent)


def hit_distances(
    surface: Surface,
    scene: RayScene,
    face_normals: np.ndarray,
    samples: int,
    seed: int,
    reach: float,
    inward: bool,
    reduce: str,
) -> np.ndarray:
    """Per texel, the distances to the first hits of cosine-weighted rays, reduced over its samples.

    Rays leave the surface outward (around n) or `inward` (around -n), offset to that side; a ray that
    hits nothing within `reach` counts as `reach`.

    Returns
    -------
    (N,) float32: the `reduce` ("mean" or "min") of each texel's `samples` distances.
    """
    side = offset_normals(surface, face_normals)
    sign = -1.0 if inward else 1.0
    pattern = base_pattern(samples, "sobol", seed)
    out = np.empty(len(surface), np.float32)
    per_task = max(1, (1 << 17) // samples)

    def task(start: int) -> None:
        stop = min(start + per_task, len(surface))
        n = (stop - start) * samples
        origins, directions = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
        hemisphere_rays(
            surface.position[start:stop],
            sign * surface.normal[start:stop],
            sign * side[start:stop],
            surface.linear_index[start:stop],
            pattern,
            np.uint64(seed),
            np.float32(scene.epsilon),
            origins,
            directions,
        )
        t = np.minimum(scene.intersect_batch(origins, directions, reach), reach).reshape(-1, samples)
        out[start:stop] = t.mean(axis=1) if reduce == "mean" else t.min(axis=1)

    scene.map(task, range(0, len(surface), per_task))
    return out
