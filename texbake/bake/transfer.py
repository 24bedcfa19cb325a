"""High-poly to low-poly transfer: rays from the low surface find the high surface.

Each low texel at p with normal n casts one ray:
- without a cage, from p + front * n toward -n, up to front + back;
- with a cage (the low mesh pushed outward: same vertices and faces), from
  the cage point c at the texel's barycentrics toward p, up to |p - c| + back.
The first high surface the ray meets is the texel's match. A ray that meets
nothing falls back to the high surface closest to p, and is reported in the
`ray_miss` mask. Multi-part assets pair by name: the texels of a low part
`X_low` only see the high part `X_high` (parts are OBJ objects or groups,
glTF nodes, or a single-part file's own name).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numba
import numpy as np

from texbake.bake.displace import vertex_normals
from texbake.bake.surface import Surface
from texbake.errors import InputError
from texbake.io.meshes import Mesh, load_mesh, place, same_position
from texbake.raytrace.closest import ClosestPoints
from texbake.raytrace.scene import RayScene


@dataclass(frozen=True)
class Match:
    """Where each low texel lands on the high mesh; arrays of length N.

    hit : (N,) bool
        The ray met the high mesh (else: the closest high point).
    face : (N,) int64
        High face matched.
    bary : (N, 3) float64
        Barycentrics of the match in that face (corner order).
    position : (N, 3)
        The matched point.
    normal : (N, 3)
        High interpolated unit normal there.
    height : (N,)
        Signed distance from the low surface to the match, + outside (along the ray).
    """

    hit: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    height: np.ndarray


class HighPart:
    """A high mesh (or one named part of it) ready for queries; `faces` maps its faces to the whole mesh's.

    Its RayScene and closest-point index are built when first used.
    """

    def __init__(self, mesh: Mesh, faces: np.ndarray) -> None:
        self.mesh, self.faces = mesh, faces

    @functools.cached_property
    def scene(self) -> RayScene:
        return RayScene([self.mesh])

    @functools.cached_property
    def closest(self) -> ClosestPoints:
        return ClosestPoints(self.mesh)


@functools.lru_cache(maxsize=8)
def _load(path: str, mtime_ns: int) -> Mesh:
    return load_mesh(path)


@functools.lru_cache(maxsize=16)
def _part(path: str, mtime_ns: int, part: str | None, placement: tuple[float, ...] | None) -> HighPart:
    mesh = place(_load(path, mtime_ns), None if placement is None else np.array(placement).reshape(4, 4))
    faces = np.arange(len(mesh.faces))
    if part is not None:
        labels = mesh.labels("part")
        faces = np.flatnonzero(labels.face == labels.names.index(part))
        mesh = Mesh(mesh.name, mesh.positions, mesh.faces[faces], mesh.normals)
    return HighPart(mesh, faces)


def load_cached(path: Path) -> Mesh:
    """A mesh file, loaded once per file version."""
    p = path.resolve()
    return _load(str(p), p.stat().st_mtime_ns)


def high_part(path: Path, part: str | None = None, world_from_object: np.ndarray | None = None) -> HighPart:
    """The high mesh of `path` (or its part named `part`), placed like the low mesh, with its RayScene and
    closest-point index; cached."""
    p = path.resolve()
    key = None if world_from_object is None else tuple(np.asarray(world_from_object, float).ravel())
    return _part(str(p), p.stat().st_mtime_ns, part, key)


_LOW = re.compile(r"_low$", re.IGNORECASE)
_HIGH = re.compile(r"_high$", re.IGNORECASE)


def pairing(low: Mesh, high: Mesh) -> tuple[dict[str, str], list[str]]:
    """Low part name -> high part name, paired by `X_low` <-> `X_high`; and the low parts left unpaired.

    Empty (everything sees everything) unless some low part ends in `_low` and some high part in `_high`.
    """
    lows, highs = low.labels("part").names, high.labels("part").names
    stems = {_HIGH.sub("", h).lower(): h for h in highs if _HIGH.search(h)}
    if not stems or not any(_LOW.search(n) for n in lows):
        return {}, []
    pairs = {n: stems[_LOW.sub("", n).lower()] for n in lows if _LOW.search(n) and _LOW.sub("", n).lower() in stems}
    return pairs, [n for n in lows if n not in pairs]


def match(
    surface: Surface,
    low: Mesh,
    source: Path,
    front: float | None,
    back: float | None,
    cage: Mesh | None = None,
    corners: np.ndarray | None = None,
    pair_by_name: bool = True,
) -> Match:
    """Find the high surface under every low texel (see the module docstring).

    Parameters
    ----------
    corners : (F, 3) int64, optional
        Mesh vertex of each layout face corner (the barycentrics' order); needed with a cage.
    """
    diag = float(np.linalg.norm(np.ptp(low.positions, axis=0)))
    front = front or diag / 50
    back = back or front
    p, n = surface.position, surface.normal  # (N, 3) float32
    # Rays: from the cage toward the low surface, or from p + front n along -n.
    if cage is not None:
        assert corners is not None
        c = np.einsum("nk,nkc->nc", surface.bary, cage.positions[corners[surface.face]].astype(np.float32))
        offset = np.linalg.norm(p - c, axis=1)
        flat = offset <= 1e-9 * diag
        origins = np.where(flat[:, None], p + np.float32(1e-6 * diag) * n, c)
        directions = np.where(flat[:, None], -n, (p - c) / np.maximum(offset, 1e-30)[:, None])
        start = np.where(flat, np.float32(1e-6 * diag), offset).astype(np.float32)
    else:
        origins, directions, start = p + np.float32(front) * n, -n, np.full(len(p), front, np.float32)

    whole = high_part(source, None, low.world_from_object)
    out = _Accumulator(origins, directions, start + np.float32(back), p)
    pairs, _ = pairing(low, whole.mesh) if pair_by_name else ({}, [])
    if pairs:
        labels = low.labels("part")
        part_of = labels.face[surface.face]
        for k, name in enumerate(labels.names):
            rows = np.flatnonzero(part_of == k)
            if len(rows):
                out.trace(high_part(source, pairs[name], low.world_from_object) if name in pairs else whole, rows)
    else:
        out.trace(whole, np.arange(len(p)))

    # Attributes of the matches on the whole high mesh.
    high = whole.mesh
    normal, height = _attributes(
        out.hit, out.face, out.bary, out.position, out.t, start, p, n, high.normals, high.faces
    )
    return Match(hit=out.hit, face=out.face, bary=out.bary, position=out.position, normal=normal, height=height)


@numba.njit(cache=True, parallel=True)
def _attributes(hit, face, bary, position, t, start, p, n, normals, faces):
    """High interpolated unit normals (N, 3) and signed heights (N,): along the ray for hits, along n for the rest."""
    count = len(hit)
    normal = np.empty((count, 3))
    height = np.empty(count)
    for i in numba.prange(count):
        tri = faces[face[i]]
        x = bary[i, 0] * normals[tri[0]] + bary[i, 1] * normals[tri[1]] + bary[i, 2] * normals[tri[2]]
        length = np.sqrt((x * x).sum())
        normal[i] = x / length if length > 1e-30 else x
        if hit[i]:
            height[i] = start[i] - t[i]
        else:
            height[i] = (
                (position[i, 0] - p[i, 0]) * n[i, 0]
                + (position[i, 1] - p[i, 1]) * n[i, 1]
                + (position[i, 2] - p[i, 2]) * n[i, 2]
            )
    return normal, height


@numba.njit(cache=True, parallel=True)
def _store(rows, hit_face, uv, t, origins, directions, face_map, out_hit, out_face, out_bary, out_position, out_t):
    """Write one part's ray results into the per-texel arrays (misses are filled after)."""
    for k in numba.prange(len(rows)):
        i = rows[k]
        hit = hit_face[k] >= 0
        out_hit[i] = hit
        if hit:
            u, v = np.float64(uv[k, 0]), np.float64(uv[k, 1])
            out_face[i] = face_map[hit_face[k]]
            out_bary[i, 0], out_bary[i, 1], out_bary[i, 2] = 1.0 - u - v, u, v
            out_t[i] = t[k]
            for c in range(3):
                out_position[i, c] = origins[i, c] + np.float64(t[k]) * directions[i, c]


class _Accumulator:
    """Per-texel match results, filled part by part from one set of rays."""

    def __init__(self, origins: np.ndarray, directions: np.ndarray, tmax: np.ndarray, p: np.ndarray) -> None:
        self.origins, self.directions, self.tmax, self.p = origins, directions, tmax, p
        n = len(p)
        self.hit = np.zeros(n, bool)
        self.face = np.zeros(n, np.int64)
        self.bary = np.zeros((n, 3))
        self.position = np.zeros((n, 3))
        self.t = np.zeros(n)

    def trace(self, part: HighPart, rows: np.ndarray) -> None:
        """Rays `rows` against one high part; misses take its closest point to the low surface."""
        hits = part.scene.intersect(self.origins[rows], self.directions[rows], self.tmax[rows])
        _store(
            rows,
            hits.face,
            hits.bary,
            hits.t,
            self.origins,
            self.directions,
            part.faces,
            self.hit,
            self.face,
            self.bary,
            self.position,
            self.t,
        )
        miss = rows[hits.face < 0]
        if len(miss):
            near = part.closest.query(self.p[miss])
            self.face[miss], self.bary[miss], self.position[miss] = part.faces[near.face], near.bary, near.point


def load_cage(path: Path, low: Mesh) -> Mesh:
    """A cage mesh for `low`, placed like it: same vertex and face count (the low mesh with its vertices moved)."""
    cage = place(load_cached(path), low.world_from_object)
    if len(cage.positions) != len(low.positions) or len(cage.faces) != len(low.faces):
        raise InputError(
            f"{path}: a cage must be the low mesh with moved vertices: it has {len(cage.positions)} vertices and"
            f" {len(cage.faces)} faces, {low.source or low.name} has {len(low.positions)} and {len(low.faces)}"
        )
    return cage


def offset_cage(low: Mesh, offset: float) -> Mesh:
    """The low mesh with every vertex pushed `offset` along the area-weighted mean normal of all faces at
    its position: one normal per position, so copies split at hard edges and UV seams move together and
    the cage is closed where the low mesh is."""
    _, group = same_position(low.positions)
    return replace(low, positions=low.positions + offset * vertex_normals(low.positions, low.faces, group))


def transfer_albedo(high: Mesh, m: Match, working: str = "lin_rec709", ocio: str | None = None) -> np.ndarray:
    """(N, 3) linear base color of the high mesh at the matches: its texture, else its vertex colors, else black."""
    from texbake.io.color import SRGB, convert
    from texbake.textures.sampling import MipChain, sample_image

    out = np.zeros((len(m.hit), 3), np.float32)
    w = m.bary[:, :, None]
    if high.texture is not None and high.uv is not None:
        at = high.uv if high.texture_uv is None else high.texture_uv
        uv = (w * at[high.faces[m.face]]).sum(axis=1)
        chain = MipChain.single(convert(high.texture[..., :3], SRGB, working, ocio))
        out[:] = sample_image(chain, uv, filter="bilinear")
    elif high.colors is not None:
        out[:] = convert((w * high.colors[high.faces[m.face]][:, :, :3]).sum(axis=1), SRGB, working, ocio)
    return out
