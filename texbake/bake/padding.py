"""Edge padding: grow every chart outward so filtering and mips never see the background.

Each uncovered texel within `margin` texels (Euclidean) of a chart takes the
value of its nearest covered texel. The nearest texel comes from an exact,
separable Euclidean nearest-neighbour transform (Felzenszwalb & Huttenlocher,
"Distance Transforms of Sampled Functions", 2012): per column the nearest
covered row, then per row the lower envelope of parabolas. O(W H), two
parallel passes, one int32 array of scratch.
"""

from __future__ import annotations

import numba
import numpy as np

from texbake.threads import in_threads


@numba.njit(cache=True, nogil=True)
def _nearest_rows(covered, margin, near, start, stop):
    """near[:, x] = the nearest covered row in column x within `margin`, else -1, for x in start..stop-1."""
    h = covered.shape[0]
    for x in range(start, stop):
        last = -1
        for y in range(h):
            if covered[y, x]:
                last = y
            if last >= 0 and y - last <= margin:
                near[y, x] = last
        last = -1
        for y in range(h - 1, -1, -1):
            if covered[y, x]:
                last = y
            if last >= 0 and last - y <= margin:
                if near[y, x] < 0 or (last - y) < (y - near[y, x]):
                    near[y, x] = last


@numba.njit(cache=True, nogil=True)
def _fill_rows(image, covered, near, margin, start, stop):
    """Rows start..stop-1: lower envelope of parabolas (x - x')^2 + dy(x')^2, then copy from the argmin."""
    h, w, c = image.shape
    limit = margin * margin
    for y in range(start, stop):
        # Sites: columns with a covered texel within `margin` rows; f = dy^2.
        v = np.empty(w, dtype=np.int64)  # envelope's site columns
        z = np.empty(w + 1, dtype=np.float64)  # boundaries between parabolas
        f = np.empty(w, dtype=np.float64)
        k = -1
        for x in range(w):
            r = near[y, x]
            if r < 0:
                continue
            f[x] = float((y - r) * (y - r))
            if k < 0:
                k = 0
                v[0] = x
                z[0] = -np.inf
                z[1] = np.inf
                continue
            # Pop parabolas the new one hides (z[0] = -inf stops the loop at the first).
            s = ((f[x] + x * x) - (f[v[k]] + v[k] * v[k])) / (2.0 * (x - v[k]))
            while s <= z[k]:
                k -= 1
                s = ((f[x] + x * x) - (f[v[k]] + v[k] * v[k])) / (2.0 * (x - v[k]))
            k += 1
            v[k] = x
            z[k] = s
            z[k + 1] = np.inf
        if k < 0:
            continue
        j = 0
        for x in range(w):
            if covered[y, x]:
                continue
            while z[j + 1] < x:
                j += 1
            q = v[j]
            d = (x - q) * (x - q) + f[q]
            if d <= limit:
                src_y = near[y, q]
                for ch in range(c):
                    image[y, x, ch] = image[src_y, q, ch]


def dilate(image: np.ndarray, covered: np.ndarray, margin: int) -> np.ndarray:
    """Fill uncovered texels within `margin` texels of a chart from the nearest covered texel.

    Parameters
    ----------
    image : (H, W, C) float
    covered : (H, W) bool
    margin : int
        Euclidean distance in texels; 0 returns the image unchanged.

    Returns
    -------
    (H, W, C) float32, a new image; texels farther than `margin` keep their value.
    """
    out = np.array(image, dtype=np.float32, copy=True, order="C")
    if margin <= 0 or covered.all() or not covered.any():
        return out
    mask = np.ascontiguousarray(covered, dtype=np.bool_)
    near = np.full(mask.shape, -1, dtype=np.int32)
    in_threads(_nearest_rows, mask.shape[1], mask, int(margin), near, grain=64)
    # Sources are covered texels only, which the fill never writes: safe to fill in place (rows in threads).
    in_threads(_fill_rows, mask.shape[0], out, mask, near, int(margin), grain=64)
    return out


# Margins continued across UV seams --------------------------------------------------------------


def face_image(pixel: np.ndarray, face: np.ndarray, width: int, height: int, factor: int = 1) -> np.ndarray:
    """(H, W) int32: the face that covers each output texel (one of its samples'), -1 where none does.

    Parameters
    ----------
    pixel : (N, 2) int
        (x, y) of each Surface sample at `factor` times the output resolution.
    face : (N,) int
    """
    out = np.full((height, width), -1, dtype=np.int32)
    out[pixel[:, 1] // factor, pixel[:, 0] // factor] = face
    return out


def neighbours_of(corner_vertex: np.ndarray) -> np.ndarray:
    """(F, 3) the face across each face's edge k (the edge opposite corner k) in 3D, -1 at a border.

    `corner_vertex` (F, 3) holds mesh vertex ids: faces meet where they share both ends of an edge,
    whatever their UVs (a UV seam is such an edge).
    """
    f = len(corner_vertex)
    a = corner_vertex[:, [1, 2, 0]].reshape(-1)
    b = corner_vertex[:, [2, 0, 1]].reshape(-1)
    key = np.minimum(a, b).astype(np.int64) * (int(corner_vertex.max()) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    out = np.full(3 * f, -1, dtype=np.int64)
    # Pairs of consecutive equal keys are the two faces of an edge (a third face on it is left alone).
    same = np.flatnonzero(sorted_key[1:] == sorted_key[:-1])
    first, second = order[same], order[same + 1]
    out[first] = second // 3
    out[second] = first // 3
    return out.reshape(f, 3)


def _barycentric(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(N, 3) barycentric coordinates of 2D points p in triangles (a, b, c) (extrapolated outside)."""
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    den = np.where(np.abs(den) > 1e-30, den, 1e-30)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.column_stack([1.0 - v - w, v, w])


def _bilinear_covered(image: np.ndarray, covered: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear samples of `image` at UVs from covered texels only; (N, C) values and (N,) True where any
    of the four texels was covered."""
    h, w = covered.shape
    x = uv[:, 0] * w - 0.5
    y = (1.0 - uv[:, 1]) * h - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = x - x0, y - y0
    total = np.zeros((len(uv), image.shape[2]))
    weight = np.zeros(len(uv))
    for dx, dy, wgt in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
        xi, yi = np.clip(x0 + dx, 0, w - 1), np.clip(y0 + dy, 0, h - 1)
        ok = covered[yi, xi]
        wk = wgt * ok
        total += image[yi, xi] * wk[:, None]
        weight += wk
    found = weight > 1e-9
    return total / np.maximum(weight, 1e-30)[:, None], found


def adjacent_faces(
    image: np.ndarray,
    covered: np.ndarray,
    margin: int,
    faces_at: np.ndarray,
    uv: np.ndarray,
    corner_uv: np.ndarray,
    corner_vertex: np.ndarray,
    positions: np.ndarray,
    unit: str | None = None,
    neighbours: np.ndarray | None = None,
) -> np.ndarray:
    """Pad charts by `margin` texels with the surface across their UV seams, as Blender's "adjacent faces"
    margin does: a margin texel's UV is continued past the edge of the nearest chart texel's face onto the
    face across that edge in 3D (unfolded into the same plane), and the baked image is sampled where that
    point lies in the other face's chart. Texels past a mesh border, or whose continuation finds nothing
    covered, are extended from the nearest texel instead (`dilate`).

    Parameters
    ----------
    image : (H, W, C) float
    covered : (H, W) bool
    faces_at : (H, W) int
        The face covering each texel (`face_image`), -1 elsewhere.
    uv : (V', 2) float
        The layout's UVs; `corner_uv` (F, 3) indexes them per face corner.
    corner_vertex : (F, 3) int
        Mesh vertex of each face corner (3D adjacency).
    positions : (V, 3) float
    unit : {None, 'raw', 'n*0.5+0.5'}
        The image holds unit vectors (stored raw, or encoded n * 0.5 + 0.5): interpolated reads are
        renormalized.
    neighbours : (F, 3) int, optional
        `neighbours_of(corner_vertex)`, when the caller keeps it for several images of one mesh.

    Returns
    -------
    (H, W, C) float32, a new image.
    """
    out = dilate(image, covered, margin)  # the fallback, and the margin's extent
    if margin <= 0 or covered.all() or not covered.any():
        return out
    h, w = covered.shape
    # The nearest covered texel of every margin texel: dilate its coordinates.
    ys, xs = np.mgrid[0:h, 0:w]
    coords = np.stack([xs, ys], axis=-1).astype(np.float32)
    coords[~covered] = -1.0
    near = dilate(coords, covered, margin)
    todo = ~covered & (near[..., 0] >= 0)
    my, mx = np.nonzero(todo)
    if not len(my):
        return out
    sx, sy = near[my, mx, 0].astype(np.int64), near[my, mx, 1].astype(np.int64)
    f = faces_at[sy, sx].astype(np.int64)
    ok = f >= 0
    my, mx, f = my[ok], mx[ok], f[ok]
    p_uv = np.column_stack([(mx + 0.5) / w, 1.0 - (my + 0.5) / h])
    tri_uv = uv[corner_uv[f]]  # (M, 3, 2)
    lam = _barycentric(p_uv, tri_uv[:, 0], tri_uv[:, 1], tri_uv[:, 2])
    k = np.argmin(lam, axis=1)  # the edge the point is beyond: opposite its most negative corner
    across = (neighbours_of(corner_vertex) if neighbours is None else neighbours)[f, k]
    has = across >= 0
    my, mx, f, k, lam, across = my[has], mx[has], f[has], k[has], lam[has], across[has]
    # The point in 3D, in f's plane (extrapolated), and f's corners.
    tri = positions[corner_vertex[f]]  # (M, 3, 3)
    point = (lam[:, :, None] * tri).sum(axis=1)
    rows = np.arange(len(f))
    ia, ib = (k + 1) % 3, (k + 2) % 3
    a, b, d = tri[rows, ia], tri[rows, ib], tri[rows, k]  # shared edge a-b, f's third corner d
    va, vb = corner_vertex[f, ia], corner_vertex[f, ib]
    # The across face's third corner, unfolded about a-b into f's plane on the side away from d.
    g_corners = corner_vertex[across]
    third = np.argmax((g_corners != va[:, None]) & (g_corners != vb[:, None]), axis=1)
    c = positions[g_corners[rows, third]]
    edge = b - a
    length = np.maximum(np.linalg.norm(edge, axis=1, keepdims=True), 1e-30)
    e = edge / length
    away = (d - a) - ((d - a) * e).sum(1, keepdims=True) * e
    away = -away / np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-30)
    along_c = ((c - a) * e).sum(1, keepdims=True)
    height_c = np.linalg.norm((c - a) - along_c * e, axis=1, keepdims=True)
    c_flat = a + along_c * e + height_c * away

    # Barycentrics in the unfolded across face, in a 2D frame of the plane (e, away).
    def flat(q: np.ndarray) -> np.ndarray:
        r = q - a
        return np.column_stack([(r * e).sum(1), (r * away).sum(1)])

    beta = _barycentric(flat(point), flat(a), flat(b), flat(c_flat))
    beta = np.clip(beta, 0.0, None)  # past the across face too: its nearest point
    beta /= np.maximum(beta.sum(axis=1, keepdims=True), 1e-30)
    # Its UVs in the across face's own chart: the corners matched by mesh vertex.
    g_uv = uv[corner_uv[across]]
    pos_a = np.argmax(g_corners == va[:, None], axis=1)
    pos_b = np.argmax(g_corners == vb[:, None], axis=1)
    target = beta[:, 0:1] * g_uv[rows, pos_a] + beta[:, 1:2] * g_uv[rows, pos_b] + beta[:, 2:3] * g_uv[rows, third]
    values, found = _bilinear_covered(np.asarray(image, dtype=np.float32), covered, target)
    if unit is not None:
        values[:, :3] = renormalized(values[:, :3], encoded=unit != "raw")
    out[my[found], mx[found]] = values[found]
    return out


def renormalized(v: np.ndarray, encoded: bool) -> np.ndarray:
    """Unit vectors (N, 3) back to unit length after interpolation (decoded from n * 0.5 + 0.5 first)."""
    n = v * 2.0 - 1.0 if encoded else v
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return n * 0.5 + 0.5 if encoded else n


def pull_push(image: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fill texels that are not `valid` smoothly from the valid ones: a pyramid of valid-weighted 2 x 2
    means (pull), then every hole takes the bilinear upsampling of the level below it (push).

    Returns
    -------
    (H, W, C) float32, a new image; valid texels are unchanged.
    """
    out = np.array(image, dtype=np.float32, copy=True)
    if valid.all() or not valid.any():
        return out
    levels: list[tuple[np.ndarray, np.ndarray]] = [(out, valid.astype(np.float32))]
    while max(levels[-1][1].shape) > 1:
        img, wgt = levels[-1]
        h, w = wgt.shape
        ph, pw = h + (h & 1), w + (w & 1)
        img = np.pad(img * wgt[..., None], ((0, ph - h), (0, pw - w), (0, 0)))
        wgt = np.pad(wgt, ((0, ph - h), (0, pw - w)))
        total = img.reshape(ph // 2, 2, pw // 2, 2, -1).sum(axis=(1, 3))
        count = wgt.reshape(ph // 2, 2, pw // 2, 2).sum(axis=(1, 3))
        levels.append((total / np.maximum(count, 1e-30)[..., None], np.minimum(count, 1.0)))
    filled = levels[-1][0]
    for img, wgt in reversed(levels[:-1]):
        h, w = wgt.shape
        coarse = _upsample(filled, h, w)
        filled = np.where(wgt[..., None] > 0, img, coarse)
    out[~valid] = filled[~valid]
    return out


def _upsample(image: np.ndarray, h: int, w: int) -> np.ndarray:
    """Bilinear upsampling of a (h', w', C) level to (h, w, C), texel centers aligned (x2, cropped)."""
    hh, ww = image.shape[:2]
    y = np.clip((np.arange(h) + 0.5) / 2 - 0.5, 0, hh - 1)
    x = np.clip((np.arange(w) + 0.5) / 2 - 0.5, 0, ww - 1)
    y0, x0 = np.floor(y).astype(int), np.floor(x).astype(int)
    y1, x1 = np.minimum(y0 + 1, hh - 1), np.minimum(x0 + 1, ww - 1)
    fy, fx = (y - y0)[:, None, None], (x - x0)[None, :, None]
    top = image[y0][:, x0] * (1 - fx) + image[y0][:, x1] * fx
    bottom = image[y1][:, x0] * (1 - fx) + image[y1][:, x1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)
