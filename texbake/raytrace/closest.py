"""Closest points on a triangle mesh (exact), for queries rays cannot answer.

A bounding-volume hierarchy over the triangles is walked nearest child first;
a box farther than the best distance so far is skipped. It is a linear BVH
(Karras 2012): the triangles sorted once along a Morton curve of their
centroids, each node's range split where its codes cross a plane of the
Morton grid (a few triangles a leaf), the boxes summed up from the leaves;
so building it is one sort and two linear passes (bench/bench_closest.py),
and it is built only when a ray misses. Each triangle reached is solved
exactly (Ericson, Real-Time Collision Detection, 5.1.5). Embree's own
point queries are not exposed by embreex, so the walk is ours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from texbake.io.meshes import Mesh

# Triangles per BVH leaf.
_LEAF = 4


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
        self.order, codes = _morton_order(self.triangles)
        self.lo, self.hi, self.child, self.first, self.count = _build(self.triangles, self.order, codes, _LEAF)

    def query(self, points: np.ndarray) -> Closest:
        """Closest mesh points to (N, 3) `points`; ties go to the lowest face index."""
        points = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
        face, bary, distance = _query(
            points, self.triangles, self.lo, self.hi, self.child, self.first, self.count, self.order
        )
        point = np.einsum("nk,nkc->nc", bary, self.triangles[face]) if len(points) else np.zeros((0, 3))
        return Closest(face, bary, point, distance)


def _morton_order(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) the triangles in the order of a 30-bit Morton code of their centroids (ties by index), and
    (F,) uint64 the codes in that order."""
    lo, hi = triangles.min(axis=(0, 1)), triangles.max(axis=(0, 1))
    code = _morton_codes(triangles, lo, 1024.0 / np.maximum(hi - lo, 1e-300))
    order = np.argsort(code, kind="stable")
    return order, code[order]


@numba.njit(cache=True, parallel=True)
def _morton_codes(triangles, lo, scale):
    """(F,) uint64: each centroid's cell in a 1024^3 grid over the box from `lo`, its bits interleaved."""
    n = len(triangles)
    code = np.empty(n, np.uint64)
    for f in numba.prange(n):
        out = np.uint64(0)
        for c in range(3):
            centroid = (triangles[f, 0, c] + triangles[f, 1, c] + triangles[f, 2, c]) / 3.0
            cell = np.uint64(min(max((centroid - lo[c]) * scale[c], 0.0), 1023.0))
            # Two zero bits after each of the cell's 10 bits, shifted to this axis.
            x = cell
            x = (x | (x << np.uint64(16))) & np.uint64(0x030000FF)
            x = (x | (x << np.uint64(8))) & np.uint64(0x0300F00F)
            x = (x | (x << np.uint64(4))) & np.uint64(0x030C30C3)
            x = (x | (x << np.uint64(2))) & np.uint64(0x09249249)
            out |= x << np.uint64(c)
        code[f] = out
    return code


@numba.njit(cache=True)
def _build(triangles, order, codes, leaf):
    """BVH over `order` (triangle indices along a Morton curve, `codes` theirs): per node its box (lo, hi),
    first child (the second is child + 1; -1 for a leaf), and for leaves the range [first, first + count)
    of `order`. A range splits where the highest bit of the codes that differs in it turns to 1 (a plane
    of the Morton grid, Karras 2012), or in half where the codes are all equal."""
    n = len(order)
    size = 4 * (n // leaf + 1) + 1  # leaves hold more than leaf / 2 triangles: under 4 n / leaf nodes
    lo = np.full((size, 3), np.inf)
    hi = np.full((size, 3), -np.inf)
    child = np.full(size, -1, np.int64)
    first = np.zeros(size, np.int64)
    count = np.zeros(size, np.int64)
    # Topology first; children are allocated in pairs, after their parent.
    todo = np.empty((size, 3), np.int64)
    todo[0] = (0, 0, n)
    top, nodes = 1, 1
    while top > 0:
        top -= 1
        node, start, stop = todo[top]
        if stop - start <= leaf:
            first[node], count[node] = start, stop - start
            for k in range(start, stop):
                for corner in range(3):
                    for c in range(3):
                        v = triangles[order[k], corner, c]
                        lo[node, c] = min(lo[node, c], v)
                        hi[node, c] = max(hi[node, c], v)
            continue
        mid = _split(codes, start, stop, leaf // 2)
        child[node] = nodes
        todo[top] = (nodes, start, mid)
        todo[top + 1] = (nodes + 1, mid, stop)
        top += 2
        nodes += 2
    # Boxes of inner nodes from their children's, deepest first (a child's index is above its parent's).
    for node in range(nodes - 1, -1, -1):
        left = child[node]
        if left >= 0:
            for c in range(3):
                lo[node, c] = min(lo[left, c], lo[left + 1, c])
                hi[node, c] = max(hi[left, c], hi[left + 1, c])
    return lo[:nodes].copy(), hi[:nodes].copy(), child[:nodes].copy(), first[:nodes].copy(), count[:nodes].copy()


@numba.njit(cache=True)
def _split(codes, start, stop, least):
    """Where [start, stop) splits: the first index whose code has the range's highest differing bit set,
    kept `least` from either end (so leaves hold at least `least` triangles)."""
    a, b = codes[start], codes[stop - 1]
    mid = (start + stop) // 2
    if a != b:
        diff = a ^ b
        bit = np.uint64(1)
        while bit <= (diff >> np.uint64(1)):
            bit = bit << np.uint64(1)
        lo, hi = start, stop - 1  # codes[lo] has the bit clear, codes[hi] has it set
        while hi - lo > 1:
            m = (lo + hi) // 2
            if codes[m] & bit:
                hi = m
            else:
                lo = m
        mid = hi
    return min(max(mid, start + least), stop - least)


@numba.njit(cache=True)
def _box_distance2(p, lo, hi):
    d = 0.0
    for c in range(3):
        if p[c] < lo[c]:
            d += (lo[c] - p[c]) ** 2
        elif p[c] > hi[c]:
            d += (p[c] - hi[c]) ** 2
    return d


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


@numba.njit(cache=True, parallel=True)
def _query(points, triangles, lo, hi, child, first, count, order):
    n = len(points)
    face = np.zeros(n, np.int64)
    bary = np.zeros((n, 3))
    distance = np.zeros(n)
    for i in numba.prange(n):
        p = points[i]
        best, best_face = np.inf, -1
        ba = bb = bc = 0.0
        stack = np.empty(128, np.int64)
        stack[0], top = 0, 1
        while top > 0:
            top -= 1
            node = stack[top]
            # A box as far as the best so far is still searched (ties go to the lowest face, whatever the tree).
            if _box_distance2(p, lo[node], hi[node]) > best * best * (1.0 + 1e-9):
                continue
            if child[node] < 0:
                for k in range(first[node], first[node] + count[node]):
                    f = order[k]
                    a, b, c = triangles[f, 0], triangles[f, 1], triangles[f, 2]
                    wa, wb, wc = _on_triangle(p, a, b, c)
                    q = wa * a + wb * b + wc * c
                    d = np.sqrt(((q - p) ** 2).sum())
                    if d < best or (d == best and f < best_face):
                        best, best_face, ba, bb, bc = d, f, wa, wb, wc
                continue
            # Nearer child last on the stack, so it is visited first.
            left, right = child[node], child[node] + 1
            dl, dr = _box_distance2(p, lo[left], hi[left]), _box_distance2(p, lo[right], hi[right])
            if dl <= dr:
                stack[top], stack[top + 1] = right, left
            else:
                stack[top], stack[top + 1] = left, right
            top += 2
        face[i], distance[i] = best_face, best
        bary[i, 0], bary[i, 1], bary[i, 2] = ba, bb, bc
    return face, bary, distance
