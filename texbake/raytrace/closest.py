"""Closest points on a triangle mesh (exact), for queries rays cannot answer.

Candidates come from k-d trees: the nearest vertex bounds the distance d, and
only triangles whose centroid lies within d + r of the query (r: the largest
circumradius-from-centroid among ordinary triangles) can hold a closer point.
The few largest triangles are tested against every query, so one huge
triangle does not widen every search. Each candidate is solved exactly
(Ericson, Real-Time Collision Detection, 5.1.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

from texbake.io.meshes import Mesh

# Triangles larger (from centroid to farthest corner) than this quantile are tested against every query.
_BIG_QUANTILE = 0.995
# Nearest centroids fetched per query before falling back to a ball search.
_K = 32


@dataclass(frozen=True)
class Closest:
    """face : (N,) int64; bary : (N, 3) float64 barycentrics of the point in it; point : (N, 3); distance : (N,)."""

    face: np.ndarray
    bary: np.ndarray
    point: np.ndarray
    distance: np.ndarray


class ClosestPoints:
    """Exact closest-point queries on one mesh (built once, queried many times)."""

    def __init__(self, mesh: Mesh) -> None:
        self.triangles = np.ascontiguousarray(mesh.positions[mesh.faces], np.float64)  # (F, 3, 3)
        centroid = self.triangles.mean(axis=1)
        radius = np.linalg.norm(self.triangles - centroid[:, None], axis=2).max(axis=1)
        cut = np.quantile(radius, _BIG_QUANTILE) if len(radius) > 200 else np.inf
        self.big = np.flatnonzero(radius > cut).astype(np.int64)
        self.big_centroid, self.big_radius = centroid[self.big], radius[self.big]
        self.small = np.flatnonzero(radius <= cut).astype(np.int64)
        self.small_radius = float(radius[self.small].max()) if len(self.small) else 0.0
        self.vertex_tree = cKDTree(mesh.positions)
        self.centroid_tree = cKDTree(centroid[self.small]) if len(self.small) else None

    def query(self, points: np.ndarray) -> Closest:
        """Closest mesh points to (N, 3) `points`; ties go to the lowest face index."""
        points = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
        n = len(points)
        none = np.zeros(0, np.int64)
        if self.centroid_tree is None or n == 0:
            return Closest(*self._solve(points, np.zeros((n, 0), np.int64), none, np.zeros(n + 1, np.int64)))
        # Pass 1: the triangles of the K nearest centroids, and the big ones.
        face, bary, point, distance = (np.empty(0),) * 4
        todo = np.arange(n)
        reach = np.full(n, np.inf)
        k = _K
        while len(todo):
            k = min(k, len(self.small))
            dist, idx = self.centroid_tree.query(points[todo], k=k, distance_upper_bound=float(reach[todo].max()), workers=2)
            dist, idx = dist.reshape(len(todo), k), idx.reshape(len(todo), k)
            candidates = np.where(idx < len(self.small), self.small[np.minimum(idx, len(self.small) - 1)], -1)
            got = self._solve(points[todo], candidates, none, np.zeros(len(todo) + 1, np.int64))
            if not len(face):
                face, bary, point, distance = got
            else:
                for full, part in zip((face, bary, point, distance), got):
                    full[todo] = part
            # Exact unless an unseen centroid may still be within reach (the K-th is): ask again with 4K.
            reach[todo] = got[3] * (1 + 1e-9) + self.small_radius + 1e-12
            if k == len(self.small):
                break
            todo = todo[dist[:, -1] <= reach[todo]]
            k *= 4
        return Closest(face, bary, point, distance)

    def _solve(self, points, candidates, ragged, offsets):
        return _closest(points, self.triangles, candidates, ragged, offsets, self.big, self.big_centroid, self.big_radius)


@numba.njit(cache=True)
def _on_triangle(p, a, b, c):
    """Closest point to p on triangle abc, as barycentrics (wa, wb, wc) (Ericson 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return 1.0 - v, v, 0.0
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return 1.0 - w, 0.0, w
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - w, w
    denom = va + vb + vc
    if denom == 0.0:  # degenerate triangle: its first corner
        return 1.0, 0.0, 0.0
    v, w = vb / denom, vc / denom
    return 1.0 - v - w, v, w


@numba.njit(cache=True)
def _consider(p, triangles, f, best):
    """Update best = (distance, face, wa, wb, wc) with triangle f."""
    a, b, c = triangles[f, 0], triangles[f, 1], triangles[f, 2]
    wa, wb, wc = _on_triangle(p, a, b, c)
    q = wa * a + wb * b + wc * c
    d = np.sqrt(((q - p) ** 2).sum())
    if d < best[0] or (d == best[0] and f < best[1]):
        best[0], best[1], best[2], best[3], best[4] = d, f, wa, wb, wc


@numba.njit(cache=True, parallel=True)
def _closest(points, triangles, candidates, ragged, offsets, big, big_centroid, big_radius):
    n = len(points)
    face = np.full(n, -1, np.int64)
    bary = np.zeros((n, 3))
    point = np.zeros((n, 3))
    distance = np.full(n, np.inf)
    for i in numba.prange(n):
        p = points[i]
        best = np.array([np.inf, -1.0, 0.0, 0.0, 0.0])
        for j in range(candidates.shape[1]):
            if candidates[i, j] >= 0:
                _consider(p, triangles, candidates[i, j], best)
        for j in range(offsets[i], offsets[i + 1]):
            _consider(p, triangles, ragged[j], best)
        for j in range(len(big)):
            # Skip a big triangle whose bounding sphere lies beyond the best distance.
            if np.sqrt(((big_centroid[j] - p) ** 2).sum()) - big_radius[j] <= best[0]:
                _consider(p, triangles, big[j], best)
        f = int(best[1])
        face[i], distance[i] = f, best[0]
        bary[i, 0], bary[i, 1], bary[i, 2] = best[2], best[3], best[4]
        point[i] = best[2] * triangles[f, 0] + best[3] * triangles[f, 1] + best[4] * triangles[f, 2]
    return face, bary, point, distance
