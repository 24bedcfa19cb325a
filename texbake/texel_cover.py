"""UV-space rasterization on plain arrays: which texel centers fall in which triangle.

It sits below uv/ and bake/ (both use it) and knows only UVs and faces; the Surface of a mesh
is assembled from its coverage in texbake.bake.rasterize.

Conventions
-----------
- Pixel space: x = u * W, y = (1 - v) * H; texel (i, j) has its center at
  (i + 0.5, j + 0.5). Row 0 is the top of the image, where v = 1.
- A texel belongs to a triangle when its center is inside. A center exactly
  on an edge (or vertex) belongs to the triangle that contains the point
  nudged by an infinitesimal (-delta, +epsilon), delta << epsilon: a
  consistent symbolic perturbation, so an edge shared by two triangles gives
  its texels to exactly one of them.
- Edge functions are evaluated with the edge's endpoints in a canonical
  (lexicographic) order and negated as needed, so the two triangles sharing
  an edge compute exactly opposite values: no double counting and no cracks
  from rounding.
- Zero-area UV triangles cover nothing; UVs outside [0, 1]^2 are not wrapped.
- Overlapping UVs: a texel covered by several triangles is kept once (for the
  lowest face index, or the layout's lowest `face_rank`: a projector's nearest
  face) and reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from texbake.threads import in_threads


@dataclass(frozen=True)
class RasterStats:
    """What the rasterizer saw.

    Attributes
    ----------
    covered : int
        Texels in the Surface.
    overlap_pixels : (K, 2) int32
        (column, row) of texels covered by more than one triangle.
    overlap_faces : (M,) int32
        Faces that cover at least one of those texels.
    degenerate_faces : int
        Faces with zero UV area (they cover no texel).
    outside_faces : int
        Faces reaching outside the unit UV square (texels there are not baked).
    """

    width: int
    height: int
    covered: int
    overlap_pixels: np.ndarray
    overlap_faces: np.ndarray
    degenerate_faces: int
    outside_faces: int

    @property
    def overlap_texels(self) -> int:
        """Number of texels covered more than once."""
        return len(self.overlap_pixels)


@numba.njit(cache=True, inline="always")
def _edge(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    """cross(b - a, p - a), computed from the canonically ordered endpoints."""
    if ax < bx or (ax == bx and ay < by):
        return (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    return -((ax - bx) * (py - by) - (ay - by) * (px - bx))


@numba.njit(cache=True, inline="always")
def _tie(ax: float, ay: float, bx: float, by: float) -> float:
    """Sign of cross(b - a, (-delta, 1)): which side of edge a->b the nudged point is on."""
    if bx != ax:
        return 1.0 if bx > ax else -1.0
    return 1.0 if by > ay else -1.0


@numba.njit(cache=True, inline="always")
def _inside(o: float, tie: float) -> bool:
    return o > 0.0 or (o == 0.0 and tie > 0.0)


@numba.njit(cache=True)
def _scan_face(xy, tri, width, height, write, start, out_pixel, out_face, out_bary, face):
    """Count (write=False) or emit (write=True) the texels of one triangle."""
    x0, y0 = xy[tri[0], 0], xy[tri[0], 1]
    x1, y1 = xy[tri[1], 0], xy[tri[1], 1]
    x2, y2 = xy[tri[2], 0], xy[tri[2], 1]
    area = _edge(x0, y0, x1, y1, x2, y2)
    if not (area > 0.0 or area < 0.0):  # zero or NaN
        return 0
    s = 1.0 if area > 0.0 else -1.0
    t0 = s * _tie(x1, y1, x2, y2)
    t1 = s * _tie(x2, y2, x0, y0)
    t2 = s * _tie(x0, y0, x1, y1)
    # Texel centers i + 0.5 within the bounding box, clipped to the image.
    i_lo = max(int(np.ceil(min(x0, x1, x2) - 0.5)), 0)
    i_hi = min(int(np.floor(max(x0, x1, x2) - 0.5)), width - 1)
    j_lo = max(int(np.ceil(min(y0, y1, y2) - 0.5)), 0)
    j_hi = min(int(np.floor(max(y0, y1, y2) - 0.5)), height - 1)
    n = 0
    for j in range(j_lo, j_hi + 1):
        py = j + 0.5
        for i in range(i_lo, i_hi + 1):
            px = i + 0.5
            o0 = s * _edge(x1, y1, x2, y2, px, py)
            if not _inside(o0, t0):
                continue
            o1 = s * _edge(x2, y2, x0, y0, px, py)
            if not _inside(o1, t1):
                continue
            o2 = s * _edge(x0, y0, x1, y1, px, py)
            if not _inside(o2, t2):
                continue
            if write:
                k = start + n
                out_pixel[k, 0] = i
                out_pixel[k, 1] = j
                out_face[k] = face
                total = o0 + o1 + o2
                out_bary[k, 0] = o0 / total
                out_bary[k, 1] = o1 / total
                out_bary[k, 2] = o2 / total
            n += 1
    return n


@numba.njit(cache=True, nogil=True)
def _scan_range(xy, faces, width, height, write, offsets, counts, out_pixel, out_face, out_bary, start, stop):
    """Faces start..stop-1: counts[f] = texels of face f (write=False), or their texels written at
    offsets[f] (write=True). One kernel for both passes: one compile serves them."""
    for f in range(start, stop):
        n = _scan_face(xy, faces[f], width, height, write, offsets[f], out_pixel, out_face, out_bary, f)
        if not write:
            counts[f] = n


def _count(xy: np.ndarray, faces: np.ndarray, width: int, height: int) -> np.ndarray:
    """(F,) texels of each face."""
    counts = np.zeros(faces.shape[0], dtype=np.int64)
    none = (np.zeros((0, 2), np.int32), np.zeros(0, np.int32), np.zeros((0, 3), np.float32))
    in_threads(_scan_range, faces.shape[0], xy, faces, width, height, False, np.zeros_like(counts), counts, *none)
    return counts


def _emit(
    xy: np.ndarray,
    faces: np.ndarray,
    width: int,
    height: int,
    offsets: np.ndarray,
    out_pixel: np.ndarray,
    out_face: np.ndarray,
    out_bary: np.ndarray,
) -> None:
    """Write every face's texels at its offset."""
    unused = np.zeros(0, np.int64)  # counts are not written in this pass
    in_threads(
        _scan_range, faces.shape[0], xy, faces, width, height, True, offsets, unused, out_pixel, out_face, out_bary
    )


@numba.njit(cache=True)
def _first_owner(pixel, face, rank, width, owner, overlapped, keep):
    """keep[k]: row k owns its texel (lowest face rank, then lowest face index); overlapped texels.

    `owner` (W*H,) int32 arrives filled with -1, `overlapped` (W*H,) and `keep` (N,) bool with False:
    allocated by the caller, so that no array constructor is compiled here.
    """
    n = pixel.shape[0]
    for k in range(n):
        idx = np.int64(pixel[k, 1]) * width + pixel[k, 0]
        o = owner[idx]
        if o < 0:
            owner[idx] = k
        else:
            overlapped[idx] = True
            if rank[face[k]] < rank[face[o]]:
                owner[idx] = k
    for k in range(n):
        idx = np.int64(pixel[k, 1]) * width + pixel[k, 0]
        keep[k] = owner[idx] == k


def interpolate(values: np.ndarray, corners: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Barycentric interpolation of a per-vertex attribute.

    Parameters
    ----------
    values : (V, C) float64
    corners : (F, 3) int64
        Vertex of each face corner, in the order the barycentrics refer to.
    face : (N,) int32
    bary : (N, 3) float32

    Returns
    -------
    (N, C) float32
    """
    out = np.empty((face.shape[0], values.shape[1]), dtype=np.float32)
    in_threads(_interpolate_range, face.shape[0], values, corners, face, bary, out, grain=4096)
    return out


@numba.njit(cache=True, nogil=True)
def _interpolate_range(values, corners, face, bary, out, start, stop):
    """out[k] for k in start..stop-1 (see `interpolate`)."""
    c = values.shape[1]
    for k in range(start, stop):
        tri = corners[face[k]]
        b0, b1, b2 = bary[k, 0], bary[k, 1], bary[k, 2]
        for ch in range(c):
            out[k, ch] = b0 * values[tri[0], ch] + b1 * values[tri[1], ch] + b2 * values[tri[2], ch]


def normalize_rows(v: np.ndarray) -> None:
    """Scale each (N, 3) row to unit length in place (zero rows stay zero)."""
    in_threads(_normalize_range, v.shape[0], v, grain=4096)


@numba.njit(cache=True, nogil=True)
def _normalize_range(v, start, stop):
    for k in range(start, stop):
        norm = np.sqrt(v[k, 0] * v[k, 0] + v[k, 1] * v[k, 1] + v[k, 2] * v[k, 2])
        if norm > 0.0:
            inv = 1.0 / norm
            v[k, 0] *= inv
            v[k, 1] *= inv
            v[k, 2] *= inv


def pixel_coordinates(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    """(V, 2) UVs -> (V, 2) float64 pixel-space points (x = u W, y = (1 - v) H)."""
    xy = np.empty((len(uv), 2), dtype=np.float64)
    xy[:, 0] = uv[:, 0] * width
    xy[:, 1] = (1.0 - uv[:, 1]) * height
    return xy


def rasterize_texels(
    uv: np.ndarray, faces: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (texel, triangle) pair whose center is inside, in face order.

    Parameters
    ----------
    uv : (V, 2) float
    faces : (F, 3) int

    Returns
    -------
    pixel : (M, 2) int32, face : (M,) int32, bary : (M, 3) float32
        M counts a texel once per triangle that covers it.
    """
    xy = pixel_coordinates(np.asarray(uv, dtype=np.float64), width, height)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    counts = _count(xy, faces, width, height)
    offsets = np.zeros(len(faces), dtype=np.int64)
    np.cumsum(counts[:-1], out=offsets[1:])
    total = int(counts.sum())
    pixel = np.empty((total, 2), dtype=np.int32)
    face = np.empty(total, dtype=np.int32)
    bary = np.empty((total, 3), dtype=np.float32)
    _emit(xy, faces, width, height, offsets, pixel, face, bary)
    return pixel, face, bary


def cover(
    uv: np.ndarray, faces: np.ndarray, width: int, height: int, face_rank: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, RasterStats]:
    """The texels a layout covers, one row per texel, and what the rasterizer saw.

    Parameters
    ----------
    uv : (V, 2) float
    faces : (F, 3) int
    face_rank : (F,) float, optional
        Of several faces covering a texel, the lowest rank keeps it (then the lowest index).

    Returns
    -------
    pixel : (N, 2) int32, face : (N,) int32, bary : (N, 3) float32, stats : RasterStats
    """
    pixel, face, bary = rasterize_texels(uv, faces, width, height)
    # One row per texel: the lowest-ranked (then lowest) face keeps it, overlaps are reported.
    rank = np.zeros(len(faces)) if face_rank is None else np.asarray(face_rank, dtype=np.float64)
    owner = np.full(width * height, -1, dtype=np.int32)
    overlapped = np.zeros(width * height, dtype=np.bool_)
    keep = np.zeros(len(pixel), dtype=np.bool_)
    _first_owner(pixel, face, rank, width, owner, overlapped, keep)
    overlap_idx = np.flatnonzero(overlapped)
    overlap_faces = np.unique(np.concatenate([face[~keep], face[owner[overlap_idx]]]))
    if not keep.all():
        pixel, face, bary = pixel[keep], face[keep], bary[keep]
    overlap_pixels = np.stack([overlap_idx % width, overlap_idx // width], axis=1).astype(np.int32)
    corner_uv = uv[faces]  # (F, 3, 2)
    xy = pixel_coordinates(uv, width, height)[faces]
    area = (xy[:, 1, 0] - xy[:, 0, 0]) * (xy[:, 2, 1] - xy[:, 0, 1]) - (xy[:, 1, 1] - xy[:, 0, 1]) * (
        xy[:, 2, 0] - xy[:, 0, 0]
    )
    stats = RasterStats(
        width=width,
        height=height,
        covered=len(pixel),
        overlap_pixels=overlap_pixels,
        overlap_faces=overlap_faces.astype(np.int32),
        degenerate_faces=int(np.count_nonzero(area == 0.0)),
        outside_faces=int(np.count_nonzero(((corner_uv < 0.0) | (corner_uv > 1.0)).any(axis=(1, 2)))),
    )
    return pixel, face, bary, stats


def face_derivatives(
    corner_values: np.ndarray, uv: np.ndarray, faces: np.ndarray, width: int, height: int
) -> np.ndarray:
    """Per face, how an attribute changes per texel step: (F, 2k) = (d/dx, d/dy).

    Parameters
    ----------
    corner_values : (F, 3, k)
        The attribute at each face's corners, in the order of `faces`' corners.
    uv : (V, 2), faces : (F, 3)
        The layout.

    x is one texel to the right (u up by 1/W), y one texel down (v down by 1/H).
    Faces with zero UV area get zeros.
    """
    xy = pixel_coordinates(uv, width, height)[faces]  # (F, 3, 2)
    edges_xy = np.stack([xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]], axis=2)  # (F, 2, 2) columns
    edges_v = np.stack([corner_values[:, 1] - corner_values[:, 0], corner_values[:, 2] - corner_values[:, 0]], axis=2)
    det = edges_xy[:, 0, 0] * edges_xy[:, 1, 1] - edges_xy[:, 0, 1] * edges_xy[:, 1, 0]
    ok = det != 0
    inv = np.zeros_like(edges_xy)
    inv[ok, 0, 0] = edges_xy[ok, 1, 1] / det[ok]
    inv[ok, 0, 1] = -edges_xy[ok, 0, 1] / det[ok]
    inv[ok, 1, 0] = -edges_xy[ok, 1, 0] / det[ok]
    inv[ok, 1, 1] = edges_xy[ok, 0, 0] / det[ok]
    jac = edges_v @ inv  # (F, k, 2): columns d/dx, d/dy
    return np.concatenate([jac[:, :, 0], jac[:, :, 1]], axis=1)
