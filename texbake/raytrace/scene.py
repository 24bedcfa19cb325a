"""RayScene: Embree (through embreex) behind a thin adapter; the only place embreex is imported.

Every mesh of a job goes into one scene. Queries take large batches of rays
and split them over a thread pool (embreex releases the GIL while it traces);
each ray's result depends only on that ray, so results are identical for
any thread count. Work handed to `map` runs on the pool itself; queries it
makes run on its own thread (a pool never waits on itself).

Conventions: origins and directions are float32 (Embree's precision);
`epsilon` (a fixed fraction of the scene's bounding-box diagonal) is the
offset callers put between a surface and a ray leaving it.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from texbake.io.meshes import Mesh
from texbake.progress import chunks

T = TypeVar("T")
R = TypeVar("R")

# Ray origin offset, as a fraction of the scene diagonal.
EPSILON_FRACTION = 2e-5
# Rays per task handed to a thread: large enough to amortize the Python call.
RAYS_PER_TASK = 1 << 17


@dataclass(frozen=True)
class Hits:
    """Closest hits of a ray batch.

    Attributes
    ----------
    t : (N,) float32
        Distance along the (unit) direction; inf for a miss.
    face : (N,) int32
        Face index in the scene (meshes concatenated in order); -1 for a miss.
    mesh : (N,) int32
        Index of the mesh hit; -1 for a miss.
    bary : (N, 2) float32
        Embree's (u, v): the hit is (1 - u - v) p0 + u p1 + v p2.
    geometric_normal : (N, 3) float32
        Unnormalized face normal (p1 - p0) x (p2 - p0) of the face hit.
    """

    t: np.ndarray
    face: np.ndarray
    mesh: np.ndarray
    bary: np.ndarray
    geometric_normal: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """(N,) bool."""
        return self.face >= 0


class RayScene:
    """Closest-hit and occlusion queries against all meshes of a job."""

    def __init__(self, meshes: list[Mesh], threads: int | None = None) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        if not meshes:
            raise ValueError("a RayScene needs at least one mesh")
        positions = np.concatenate([m.positions for m in meshes]).astype(np.float32)
        offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
        faces = np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]).astype(np.int32)
        self.face_offsets = np.cumsum([0] + [len(m.faces) for m in meshes]).astype(np.int64)
        self.positions = positions
        self.faces = faces
        lo, hi = positions.min(axis=0), positions.max(axis=0)
        self.diagonal = float(np.linalg.norm(hi - lo)) or 1.0
        self.epsilon = EPSILON_FRACTION * self.diagonal
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, positions, faces)
        self.threads = threads or os.cpu_count() or 1
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._on_pool = threading.local()  # .active: this thread runs a task of `map`
        # Build the BVH now, not inside the first timed query.
        self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32), query="OCCLUDED")

    def close(self) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> RayScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
        """fn over items on the scene's threads (in order); the queries fn makes run on its thread."""
        items = list(items)
        with chunks(len(items)) as count:

            def counted(x: T) -> R:
                was, self._on_pool.active = getattr(self._on_pool, "active", False), True
                try:
                    result = fn(x)
                finally:
                    self._on_pool.active = was
                count.tick()
                return result

            if self._pool is None or len(items) == 1 or getattr(self._on_pool, "active", False):
                return [counted(x) for x in items]
            return list(self._pool.map(counted, items))

    def _map(self, fn: Callable[[int, int], None], n: int) -> None:
        self.map(lambda ab: fn(*ab), [(s, min(s + RAYS_PER_TASK, n)) for s in range(0, n, RAYS_PER_TASK)])

    def occluded_batch(self, origins: np.ndarray, directions: np.ndarray, tmax: float) -> np.ndarray:
        """`occluded` on the calling thread: for work already split over `map`."""
        return self._scene.run(origins, directions, dists=float(tmax), query="OCCLUDED") != -1

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tmax: float | np.ndarray) -> np.ndarray:
        """Whether anything lies along each ray within (0, tmax].

        Parameters
        ----------
        origins, directions : (N, 3) float32
        tmax : float or (N,) float32

        Returns
        -------
        (N,) bool
        """
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(directions, dtype=np.float32)
        t = float(np.asarray(tmax)) if np.isscalar(tmax) else np.ascontiguousarray(tmax, dtype=np.float32)
        out = np.empty(len(o), dtype=bool)

        def run(a: int, b: int) -> None:
            dist = t if isinstance(t, float) else t[a:b].copy()
            out[a:b] = self._scene.run(o[a:b], d[a:b], dists=dist, query="OCCLUDED") != -1

        self._map(run, len(o))
        return out

    def intersect(self, origins: np.ndarray, directions: np.ndarray, tmax: float | np.ndarray = np.inf) -> Hits:
        """Closest hit along each ray within (0, tmax]."""
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(directions, dtype=np.float32)
        n = len(o)
        big = np.float32(3e38)
        t = (
            np.full(n, min(float(np.asarray(tmax)), 3e38), np.float32)
            if np.isscalar(tmax)
            else np.minimum(tmax, big).astype(np.float32)
        )
        face = np.empty(n, np.int32)
        bary = np.empty((n, 2), np.float32)
        ng = np.empty((n, 3), np.float32)

        def run(a: int, b: int) -> None:
            r = self._scene.run(o[a:b], d[a:b], dists=t[a:b].copy(), query="INTERSECT", output=1)
            face[a:b] = r["primID"]
            t[a:b] = r["tfar"]
            bary[a:b, 0], bary[a:b, 1] = r["u"], r["v"]
            ng[a:b] = r["Ng"]

        self._map(run, n)
        miss = face < 0
        t[miss] = np.inf
        mesh = np.searchsorted(self.face_offsets, face, side="right").astype(np.int32) - 1
        mesh[miss] = -1
        return Hits(t=t, face=face, mesh=mesh, bary=bary, geometric_normal=ng)

    def intersect_batch(self, origins: np.ndarray, directions: np.ndarray, tmax: float) -> np.ndarray:
        """Distance to the closest hit on the calling thread; (N,) float32, inf for a miss."""
        r = self._scene.run(origins, directions, dists=float(min(tmax, 3e38)), query="DISTANCE")
        return np.where(r >= np.float32(min(tmax, 3e38)), np.float32(np.inf), r).astype(np.float32)
