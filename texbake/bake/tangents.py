"""MikkTSpace tangent frames (Mikkelsen 2008), per face corner.

Blender, Unity, Unreal, Substance and glTF viewers decode tangent-space
normal maps with MikkTSpace tangents computed from the mesh they are given;
a baker must encode with the very same frames or seams appear. This is a
port of the reference implementation's algorithm for triangle meshes (its
`genTangSpaceDefault`), step for step:

1. weld corners whose position, normal and UV are bit-identical;
2. mark triangles with two coincident positions degenerate (set aside);
3. per triangle: the UV-gradient directions (dP/du, dP/dv), their
   magnitudes, its orientation (UV winding agrees with 3D winding or is
   mirrored) and "group with anything" where its UV area or a gradient is 0;
4. neighbours across edges of opposite direction (consistent winding);
5. per welded vertex, groups: fans of triangles reached across edges around
   it with the same orientation (group-with-anything triangles take the
   orientation of the first group that reaches them);
6. per group, the face tangents projected onto the vertex normal's plane,
   averaged with weights of the corner angle *in that plane*, normalized
   (the default 180-degree threshold never splits a group, except for
   exactly opposite tangents, which the reference also splits);
7. degenerate triangles copy the frame of the first good corner with the
   same welded vertex; corners with none keep (1, 0, 0) and sign -1.

The bitangent sign w is +1 on orientation-preserving groups. Decoding, as
the reference's shaders do: B = w * cross(N, T) from the interpolated,
unnormalized N and T. Checked against the reference (the mikktspace crate,
via its WebAssembly build) on real meshes in tests/test_tangents.py.
"""

from __future__ import annotations

import numba
import numpy as np

from texbake.io.meshes import Mesh
from texbake.texel_cover import interpolate
from texbake.uv.layout import UVLayout

# The reference's NotZero(): |x| > FLT_MIN.
_TINY = 1.17549435e-38


def layout_corners(mesh: Mesh, layout: UVLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-corner positions, normals and UVs of a mesh in a layout; (F, 3, 3), (F, 3, 3), (F, 3, 2)."""
    vertex = layout.vertex_map[layout.faces]
    return mesh.positions[vertex], mesh.normals[vertex], layout.uv[layout.faces]


def object_tangents(mesh: Mesh, layout: UVLayout) -> tuple[np.ndarray, np.ndarray]:
    """MikkTSpace frames (F, 3, 4) and corner normals (F, 3, 3) in the file's coordinates, where engines
    compute them (a placed mesh's own file coordinates)."""
    vertex = layout.vertex_map[layout.faces]
    n = mesh.file_normals[vertex]
    return corner_tangents(mesh.file_positions[vertex], n, layout.uv[layout.faces]), n


def corner_tangents(positions: np.ndarray, normals: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """MikkTSpace tangents of a triangle soup.

    Parameters
    ----------
    positions, normals : (F, 3, 3) float
        Per corner; normals unit length.
    uv : (F, 3, 2) float

    Returns
    -------
    (F, 3, 4) float64
        Unit tangent (xyz) and bitangent sign (w, +1 or -1) per corner.
    """
    p = np.ascontiguousarray(positions, np.float64)
    n = np.ascontiguousarray(normals, np.float64)
    t = np.ascontiguousarray(uv, np.float64)
    nf = len(p)
    if nf == 0:
        return np.zeros((0, 3, 4))

    # 1. Welded vertex per corner: equal bit patterns of (position, normal, uv), as the reference hashes them.
    rows = np.concatenate([p.reshape(-1, 3), n.reshape(-1, 3), t.reshape(-1, 2)], axis=1)
    _, weld = np.unique(rows.view(np.uint64), axis=0, return_inverse=True)
    weld = weld.reshape(nf, 3).astype(np.int64)

    # 2. Degenerate: two corners at the same position (compared as floats).
    degenerate = (p[:, 0] == p[:, 1]).all(1) | (p[:, 0] == p[:, 2]).all(1) | (p[:, 1] == p[:, 2]).all(1)
    good = np.flatnonzero(~degenerate)

    # 3.-6. on the good triangles, in their original order.
    gp, gn, gt, gw = p[good], n[good], t[good], weld[good]
    vos, vot, orient, anything = _triangle_info(gp, gt)
    neighbor = _neighbors(gw)
    tangent = np.zeros((len(good), 3, 3))
    tangent[:, :, 0] = 1.0
    oriented = np.zeros((len(good), 3), np.bool_)
    _groups_and_frames(gp, gn, gw, vos, vot, orient, anything, neighbor, tangent, oriented)

    out = np.zeros((nf, 3, 4))
    out[:, :, 0] = 1.0
    out[:, :, 3] = -1.0
    out[good, :, :3] = tangent
    out[good, :, 3] = np.where(oriented, 1.0, -1.0)

    # 7. Degenerate corners: the frame of the first good corner on the same welded vertex.
    if len(good) < nf:
        first = np.full(int(weld.max()) + 1, -1, np.int64)
        vertex, at = np.unique(gw.reshape(-1), return_index=True)  # first occurrence of each welded vertex
        first[vertex] = at
        bad = np.flatnonzero(degenerate)
        src = first[weld[bad]]  # (B, 3) flat good-corner index or -1
        found = src >= 0
        good_out = out[good].reshape(-1, 4)
        rows_bad = out[bad]
        rows_bad[found] = good_out[src[found]]
        out[bad] = rows_bad
    return out


def _triangle_info(p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle: unit dP/du, dP/dv directions (F, 3), orientation-preserving and group-with-anything flags (F,)."""
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    t21, t31 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area = t21[:, 0] * t31[:, 1] - t21[:, 1] * t31[:, 0]  # twice the signed UV area
    os_ = t31[:, 1:2] * d1 - t21[:, 1:2] * d2
    ot_ = -t31[:, 0:1] * d1 + t21[:, 0:1] * d2
    orient = area > 0
    len_s, len_t = np.linalg.norm(os_, axis=1), np.linalg.norm(ot_, axis=1)
    usable = np.abs(area) > _TINY
    sign = np.where(orient, 1.0, -1.0)
    ok_s, ok_t = usable & (len_s > _TINY), usable & (len_t > _TINY)
    vos = np.where(ok_s[:, None], os_ * (sign / np.where(ok_s, len_s, 1.0))[:, None], 0.0)
    vot = np.where(ok_t[:, None], ot_ * (sign / np.where(ok_t, len_t, 1.0))[:, None], 0.0)
    abs_area = np.where(usable, np.abs(area), 1.0)
    anything = ~(usable & (len_s / abs_area > _TINY) & (len_t / abs_area > _TINY))
    return vos, vot, orient, anything


def _neighbors(weld: np.ndarray) -> np.ndarray:
    """(F, 3) triangle across edge k (corner k -> k+1) running the other way, or -1; ties as the reference pairs them."""
    nf = len(weld)
    a = weld.reshape(-1)
    b = weld[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    face = np.repeat(np.arange(nf), 3)
    order = np.lexsort((face, hi, lo))
    return _pair_edges(order, lo, hi, a, b, nf)


@numba.njit(cache=True)
def _pair_edges(order, lo, hi, a, b, nf):
    neighbor = np.full((nf, 3), -1, np.int64)
    m = len(order)
    for i in range(m):
        e = order[i]
        f, k = e // 3, e % 3
        if neighbor[f, k] != -1:
            continue
        j = i + 1
        while j < m and lo[order[j]] == lo[e] and hi[order[j]] == hi[e]:
            o = order[j]
            g, kg = o // 3, o % 3
            if a[o] == b[e] and b[o] == a[e] and neighbor[g, kg] == -1:
                neighbor[f, k] = g
                neighbor[g, kg] = f
                break
            j += 1
    return neighbor


@numba.njit(cache=True)
def _normalize_safe(v):
    length = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v / length if length != 0.0 else v


@numba.njit(cache=True)
def _project(v, n):
    return _normalize_safe(v - (n[0] * v[0] + n[1] * v[1] + n[2] * v[2]) * n)


@numba.njit(cache=True)
def _corner_of(weld, f, vertex):
    for i in range(3):
        if weld[f, i] == vertex:
            return i
    return -1


@numba.njit(cache=True)
def _groups_and_frames(p, n, weld, vos, vot, orient, anything, neighbor, tangent, oriented):
    """Steps 5 and 6: fill `tangent` (F, 3, 3) and `oriented` (F, 3) of every grouped corner."""
    nf = len(weld)
    assigned = np.full((nf, 3), -1, np.int64)
    orient = orient.copy()
    members = np.empty(3 * nf, np.int64)  # every group's faces, group after group
    stack = np.empty(6 * nf + 2, np.int64)
    group = 0
    for f in range(nf):
        for i in range(3):
            if anything[f] or assigned[f, i] != -1:
                continue
            vertex, g_orient = weld[f, i], orient[f]
            start = count = 0
            # Build the fan: f, then depth-first over neighbours across the corner's two edges (left first).
            assigned[f, i] = group
            members[0] = f
            count = 1
            top = 0
            stack[top] = neighbor[f, (i + 2) % 3]
            stack[top + 1] = neighbor[f, i]
            top = 2
            while top > 0:
                top -= 1
                tri = stack[top]
                if tri < 0:
                    continue
                c = _corner_of(weld, tri, vertex)
                if assigned[tri, c] != -1:
                    continue
                if anything[tri] and assigned[tri, 0] == -1 and assigned[tri, 1] == -1 and assigned[tri, 2] == -1:
                    orient[tri] = g_orient
                if orient[tri] != g_orient:
                    continue
                members[count] = tri
                count += 1
                assigned[tri, c] = group
                stack[top] = neighbor[tri, (c + 2) % 3]
                stack[top + 1] = neighbor[tri, c]
                top += 2
            _group_frames(p, n, weld, vos, vot, anything, members[start:count], vertex, g_orient, tangent, oriented)
            group += 1


@numba.njit(cache=True)
def _group_frames(p, n, weld, vos, vot, anything, faces, vertex, g_orient, tangent, oriented):
    """Step 6 for one group: a frame per subgroup (faces whose projected tangents are not exactly opposite)."""
    k = len(faces)
    c0 = _corner_of(weld, faces[0], vertex)
    normal = n[faces[0], c0]
    ps = np.empty((k, 3))
    pt = np.empty((k, 3))
    for j in range(k):
        ps[j] = _project(vos[faces[j]], normal)
        pt[j] = _project(vot[faces[j]], normal)
    done_keys = np.empty((k, k), np.bool_)
    done_frames = np.empty((k, 3))
    n_done = 0
    for j in range(k):
        f = faces[j]
        # Members of this face's subgroup.
        mine = np.zeros(k, np.bool_)
        for m in range(k):
            cos_s = ps[j, 0] * ps[m, 0] + ps[j, 1] * ps[m, 1] + ps[j, 2] * ps[m, 2]
            cos_t = pt[j, 0] * pt[m, 0] + pt[j, 1] * pt[m, 1] + pt[j, 2] * pt[m, 2]
            mine[m] = anything[f] or anything[faces[m]] or m == j or (cos_s > -1.0 and cos_t > -1.0)
        found = -1
        for d in range(n_done):
            if (done_keys[d] == mine).all():
                found = d
                break
        if found < 0:
            found = n_done
            done_keys[found] = mine
            done_frames[found] = _eval_frame(p, weld, anything, faces, mine, vertex, normal, ps)
            n_done += 1
        c = _corner_of(weld, f, vertex)
        tangent[f, c] = done_frames[found]
        oriented[f, c] = g_orient


@numba.njit(cache=True)
def _eval_frame(p, weld, anything, faces, mine, vertex, normal, ps):
    """The reference's EvalTspace: projected tangents weighted by the corner angle in the normal's plane."""
    acc = np.zeros(3)
    for m in range(len(faces)):
        f = faces[m]
        if not mine[m] or anything[f]:
            continue
        i = _corner_of(weld, f, vertex)
        p1 = p[f, i]
        v1 = _project(p[f, (i + 2) % 3] - p1, normal)
        v2 = _project(p[f, (i + 1) % 3] - p1, normal)
        cos = min(1.0, max(-1.0, v1[0] * v2[0] + v1[1] * v2[1] + v1[2] * v2[2]))
        acc += np.arccos(cos) * ps[m]
    return _normalize_safe(acc)


def tangent_basis(
    corner_frames: np.ndarray, corner_normals: np.ndarray, face: np.ndarray, bary: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-texel basis a MikkTSpace shader decodes with: interpolated, unnormalized T and N, B = w (N x T).

    Parameters
    ----------
    corner_frames : (F, 3, 4) from `corner_tangents`
    corner_normals : (F, 3, 3) vertex normals at the corners
    face : (N,) int
    bary : (N, 3) barycentrics in corner order

    Returns
    -------
    tangent, bitangent, normal : (N, 3) float64
    """
    corners = np.arange(3 * len(corner_frames), dtype=np.int64).reshape(-1, 3)
    frame = interpolate(np.ascontiguousarray(corner_frames.reshape(-1, 4), np.float64), corners, face, bary).astype(
        np.float64
    )
    normal = interpolate(np.ascontiguousarray(corner_normals.reshape(-1, 3), np.float64), corners, face, bary).astype(
        np.float64
    )
    tangent = frame[:, :3]
    bitangent = np.where(frame[:, 3:] < 0, -1.0, 1.0) * np.cross(normal, tangent)
    return tangent, bitangent, normal


def to_tangent_space(n: np.ndarray, tangent: np.ndarray, bitangent: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(N, 3) unit tangent-space normals v with normalize(v.x T + v.y B + v.z N) = n, as Blender's baker inverts.

    The basis is not orthonormal between vertices, so this is the inverse of [T B N], not its transpose;
    rows of the inverse are (B x N, N x T, T x B) / det.
    """
    det = (tangent * np.cross(bitangent, normal)).sum(axis=1, keepdims=True)
    det = np.where(np.abs(det) > 1e-30, det, 1e-30)
    v = (
        np.column_stack(
            [
                (np.cross(bitangent, normal) * n).sum(1),
                (np.cross(normal, tangent) * n).sum(1),
                (np.cross(tangent, bitangent) * n).sum(1),
            ]
        )
        / det
    )
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-30)


def from_tangent_space(v: np.ndarray, tangent: np.ndarray, bitangent: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals a MikkTSpace shader decodes from tangent-space v: normalize(v.x T + v.y B + v.z N)."""
    out = v[:, :1] * tangent + v[:, 1:2] * bitangent + v[:, 2:3] * normal
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-30)
