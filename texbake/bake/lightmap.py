"""Light maps: irradiance at every texel, path-traced (wavefront, in batches of paths).

E(x) = integral of L_in(x, w) cos(theta) dw over the hemisphere. Each path:
- starts at its own point of the texel (stratified over its footprint on the
  face, as Cycles' baker jitters), unless a wall hides that point from the
  texel's center;
- adds next-event estimates of the explicit lights (point, spot, sun, rect,
  disk, HDR sky) through shadow rays;
- continues along a cosine-weighted direction, whose estimate of E is
  pi * L_in: a miss adds the sky (constant or gradient skies are found only
  this way), a hit adds the surface's emission (emissive meshes likewise),
  and the path carries on with throughput times the hit's albedo, since the
  hit's outgoing radiance is L_e + (albedo / pi) * E(hit);
- after `russian_roulette` bounces ends with probability 1 - sqrt(max(throughput)),
  as Cycles ends its paths.

Leaks: a texel whose first rays mostly hit back faces sits inside geometry
(under a wall, inside a closed mesh); it is marked invalid and the padding
fills it from valid neighbours, as Bakery and Unity do.

Random numbers are counter-based per (seed, texel, sample, dimension), so
results do not depend on batching or threads; batches run on the scene's
threads.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from texbake.bake.surface import Surface
from texbake.io.color import as_rgb
from texbake.io.meshes import Mesh, to_object
from texbake.raytrace.hits import hit_frames, points_on_faces
from texbake.raytrace.lights import (
    LIGHT_ENVIRONMENTS,
    LIGHT_SAMPLERS,
    DirectLight,
    Environment,
    light_record,
    orthonormal_frame,
)
from texbake.raytrace.rng import path_keys, uniform
from texbake.raytrace.sampling import cosine_about, rotated_points
from texbake.raytrace.scene import RayScene
from texbake.textures.graph import Samples, value
from texbake.textures.nodes import record

# Paths per batch: bounds memory (a few hundred bytes a path).
PATHS_PER_BATCH = 1 << 18


@dataclass
class ShadedMesh:
    """What bounce rays need of a mesh they hit."""

    mesh: Mesh
    albedo: object
    emission: object | None
    emission_strength: float


class SceneShading:
    """Material lookups at ray hits, for every mesh of the RayScene (in its order)."""

    def __init__(
        self, meshes: list[ShadedMesh], scene: RayScene, textures: dict, base_dir: Path, working: str, ocio: str | None
    ) -> None:
        # The texture engine reads records of the config's nodes (texbake.textures.nodes).
        self.meshes = [replace(m, albedo=record(m.albedo), emission=record(m.emission)) for m in meshes]
        self.scene = scene
        self.textures, self.base_dir, self.working, self.ocio = record(textures), base_dir, working, ocio
        self.normals = np.ascontiguousarray(np.concatenate([m.mesh.normals for m in meshes]), np.float64)
        # Per mesh: its albedo and emission as RGB when they are constants (looked up, not evaluated).
        self._constant = {
            "albedo": [_constant_rgb(m.albedo, 1.0) for m in self.meshes],
            "emission": [_constant_rgb(m.emission, m.emission_strength) for m in self.meshes],
        }

    def _samples(
        self,
        mesh: Mesh,
        local_face: np.ndarray,
        bary: np.ndarray,
        position: np.ndarray,
        normal: np.ndarray,
        dposition: np.ndarray | None = None,
    ) -> Samples:
        uv: np.ndarray | None = None
        duv: np.ndarray | None = None
        if mesh.uv is not None:
            tri = mesh.uv[mesh.faces[local_face]]
            uv = (1 - bary[:, 0] - bary[:, 1])[:, None] * tri[:, 0] + bary[:, :1] * tri[:, 1] + bary[:, 1:] * tri[:, 2]
            if dposition is not None:
                duv = _uv_footprint(mesh, local_face, tri, dposition)
        # Solid textures read the file's coordinates, as the mesh's own bakes do.
        object_position, object_normal = to_object(mesh, position, normal)
        object_dp = None
        if dposition is not None:
            dp = dposition.reshape(-1, 2, 3)
            if mesh.world_from_object is not None:
                dp = dp @ np.linalg.inv(mesh.world_from_object[:3, :3]).T
            object_dp = dp.reshape(-1, 6)
        return Samples(
            uv=uv,
            position=object_position,
            normal=object_normal,
            duv=duv,
            dposition=object_dp,
            base_dir=self.base_dir,
            named=self.textures,
            working_space=self.working,
            ocio_config=self.ocio,
        )

    def _material(
        self,
        which: str,
        mesh_idx: np.ndarray,
        face: np.ndarray,
        bary: np.ndarray,
        position: np.ndarray,
        normal: np.ndarray,
        dposition: np.ndarray | None = None,
    ) -> np.ndarray:
        constant = self._constant[which]
        if all(c is not None for c in constant):  # one gather for scenes of plain colors
            return np.array(constant)[mesh_idx]
        out = np.zeros((len(face), 3))
        for k, sm in enumerate(self.meshes):
            sel = np.flatnonzero(mesh_idx == k)
            v = sm.albedo if which == "albedo" else sm.emission
            if len(sel) == 0 or v is None:
                continue
            if constant[k] is not None:
                out[sel] = constant[k]
                continue
            local = face[sel] - self.scene.face_offsets[k]
            s = self._samples(
                sm.mesh, local, bary[sel], position[sel], normal[sel], None if dposition is None else dposition[sel]
            )
            raw = value(v, s)
            got = np.broadcast_to(raw, (len(sel), raw.shape[1]))
            out[sel] = as_rgb(got) * (1.0 if which == "albedo" else sm.emission_strength)
        return out

    def albedo(
        self,
        mesh_idx: np.ndarray,
        face: np.ndarray,
        bary: np.ndarray,
        position: np.ndarray,
        normal: np.ndarray,
        dposition: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N, 3) albedo at hits (mesh index, global face, bary, position, normal); `dposition` (N, 6): the
        world footprint (dP/dx, dP/dy) of each hit, so textures filter over it (camera views)."""
        return np.clip(self._material("albedo", mesh_idx, face, bary, position, normal, dposition), 0.0, 1.0)

    def emission(self, *args) -> np.ndarray:
        """(N, 3) emitted radiance at hits."""
        return self._material("emission", *args)

    @property
    def emissive(self) -> bool:
        return any(m.emission is not None for m in self.meshes)

    def emitters(self) -> Emitters | None:
        """The emissive faces as lights sampled directly (made once), or None when nothing emits."""
        if not hasattr(self, "_emitters"):
            self._emitters = _emitters(self) if self.emissive else None
        return self._emitters

    def hit_frame(self, face: np.ndarray, bary: np.ndarray, wo: np.ndarray):
        """Position, shading normal and geometric normal at hits, both normals turned toward -wo."""
        return hit_frames(
            self.scene.positions,
            self.scene.faces,
            self.normals,
            face,
            np.ascontiguousarray(bary, np.float64),
            np.ascontiguousarray(wo, np.float64),
        )


def _constant_rgb(v: object, strength: float) -> np.ndarray | None:
    """A material value that is a plain number or color, as (3,) RGB times `strength` (None otherwise;
    no value: black)."""
    if v is None:
        return np.zeros(3)
    if isinstance(v, (int, float)) or (isinstance(v, tuple) and all(isinstance(x, (int, float)) for x in v)):
        return as_rgb(np.atleast_1d(np.asarray(v, np.float64))[None, :])[0] * strength
    return None


def _uv_footprint(mesh: Mesh, face: np.ndarray, tri_uv: np.ndarray, dposition: np.ndarray) -> np.ndarray:
    """(N, 4) UV footprint (du/dx, dv/dx, du/dy, dv/dy) of world footprints (N, 6) on the faces hit: each
    dP is written in the face's edge basis, whose UV edges give its UV change."""
    p = mesh.positions[mesh.faces[face]].astype(np.float64)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    t1, t2 = tri_uv[:, 1] - tri_uv[:, 0], tri_uv[:, 2] - tri_uv[:, 0]
    # Least squares: dP = a e1 + b e2 (dP lies in the face's plane), then dUV = a t1 + b t2.
    g11, g12, g22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    det = np.where(np.abs(g11 * g22 - g12 * g12) > 1e-30, g11 * g22 - g12 * g12, 1e-30)
    out = np.empty((len(face), 4))
    for k, dp in enumerate((dposition[:, :3], dposition[:, 3:])):
        r1, r2 = (dp * e1).sum(1), (dp * e2).sum(1)
        a, b = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
        out[:, 2 * k : 2 * k + 2] = a[:, None] * t1 + b[:, None] * t2
    return out


@dataclass(frozen=True)
class Emitters:
    """Emissive faces, sampled in proportion to their power (area x emission at the face's center).

    Attributes
    ----------
    face, mesh : (E,) int
        Global face index (the scene's) and mesh index of each emitter.
    corners : (E, 3, 3) float
        World positions of its corners.
    normal : (E, 3) float
        Unit geometric normal.
    cdf : (E,) float
        Cumulative selection probability.
    pdf_area : (F,) float
        Per global face of the scene: selection probability / area (0 for faces not sampled).
    """

    face: np.ndarray
    mesh: np.ndarray
    corners: np.ndarray
    normal: np.ndarray
    cdf: np.ndarray
    pdf_area: np.ndarray

    def sample(self, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, ...]:
        """One point on an emitter per shading point x (N, 3) with normal n, from u (N, 3) in [0, 1).

        Returns
        -------
        index, bary (N, 2) Embree-style (u, v), point (N, 3), wi (N, 3) unit, dist (N,), pdf (N,) per
        solid angle at x (0 where the point is behind x or the emitter is seen edge-on).
        """
        index = np.minimum(np.searchsorted(self.cdf, u[:, 0], side="right"), len(self.cdf) - 1)
        r = np.sqrt(u[:, 1])
        bary = np.column_stack([r * (1.0 - u[:, 2]), r * u[:, 2]])  # uniform on the triangle
        c = self.corners[index]
        point = (1.0 - bary.sum(axis=1))[:, None] * c[:, 0] + bary[:, :1] * c[:, 1] + bary[:, 1:] * c[:, 2]
        d = point - x
        dist = np.sqrt((d * d).sum(axis=1))
        wi = d / np.maximum(dist, 1e-30)[:, None]
        cos_y = np.abs((self.normal[index] * wi).sum(axis=1))
        facing = ((n * wi).sum(axis=1) > 0) & (cos_y > 1e-8) & (dist > 0)
        pdf = np.where(facing, self.pdf_area[self.face[index]] * dist * dist / np.maximum(cos_y, 1e-8), 0.0)
        return index, bary, point, wi, dist, pdf

    def pdf(self, face: np.ndarray, t: np.ndarray, cos_y: np.ndarray) -> np.ndarray:
        """Solid-angle pdf at the ray's origin with which emitter sampling picks a hit on `face` at
        distance t, seen at cosine cos_y (0 for faces it never picks)."""
        return self.pdf_area[face] * t * t / np.maximum(np.abs(cos_y), 1e-8)


def _emitters(shading: SceneShading) -> Emitters | None:
    """The scene's emissive faces with their selection probabilities (None if none emits at its center)."""
    scene = shading.scene
    faces, meshes = [], []
    for k, sm in enumerate(shading.meshes):
        if sm.emission is not None:
            count = len(sm.mesh.faces)
            faces.append(scene.face_offsets[k] + np.arange(count))
            meshes.append(np.full(count, k))
    if not faces:
        return None
    face, mesh = np.concatenate(faces), np.concatenate(meshes)
    corners = scene.positions[scene.faces[face]].astype(np.float64)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2.0 * area, 1e-30)[:, None]
    center = corners.mean(axis=1)
    radiance = shading.emission(mesh, face, np.full((len(face), 2), 1.0 / 3.0), center, normal)
    power = area * radiance.max(axis=1)
    keep = power > 0
    if not keep.any():
        return None
    face, mesh, corners, normal, area, power = (
        face[keep],
        mesh[keep],
        corners[keep],
        normal[keep],
        area[keep],
        power[keep],
    )
    prob = power / power.sum()
    pdf_area = np.zeros(int(scene.face_offsets[-1]))
    pdf_area[face] = prob / area
    return Emitters(face=face, mesh=mesh, corners=corners, normal=normal, cdf=np.cumsum(prob), pdf_area=pdf_area)


@dataclass(frozen=True)
class TexelFootprints:
    """Where a texel's paths start: spread over the texel's footprint on its face, as Cycles' baker jitters
    its samples, so a texel is the mean over its area (a shadow edge crossing it is averaged, not sampled
    at the center). Points the footprint puts outside the face are mirrored back into it (Cycles does too).

    Attributes
    ----------
    corners, corner_normals : (N, 3, 3) float
        Per texel: its face's corner positions and vertex normals (world).
    bary : (N, 2) float
        Barycentrics (b1, b2) of the texel's center.
    dbary : (N, 4) float
        Their change per texel step (db1/dx, db2/dx, db1/dy, db2/dy).
    """

    corners: np.ndarray
    corner_normals: np.ndarray
    bary: np.ndarray
    dbary: np.ndarray

    @classmethod
    def of(cls, surface: Surface, mesh: Mesh) -> TexelFootprints | None:
        """The footprints of a rasterized Surface's texels (None when it was not rasterized)."""
        faces = surface.faces
        if faces is None or faces.corners is None or faces.dbary is None:
            return None
        corners = faces.corners[surface.face]
        return cls(
            corners=mesh.positions[corners].astype(np.float64),
            corner_normals=mesh.normals[corners].astype(np.float64),
            bary=surface.bary[:, 1:].astype(np.float64),
            dbary=faces.dbary[surface.face],
        )

    def at(self, texel: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (M, 3) and unit normals (M, 3) at `offset` (M, 2) in [0, 1)^2 across texels `texel` (M,)."""
        d = self.dbary[texel]
        ox, oy = offset[:, :1] - 0.5, offset[:, 1:] - 0.5
        b = _mirror_into_triangle(self.bary[texel] + ox * d[:, 0:2] + oy * d[:, 2:4])
        return points_on_faces(self.corners, self.corner_normals, texel, b)


def _mirror_into_triangle(b: np.ndarray) -> np.ndarray:
    """(M, 2) barycentrics (b1, b2) folded back into the triangle b1, b2 >= 0, b1 + b2 <= 1 by mirroring at
    its edges (twice, for footprints larger than the face), then clamped."""
    b = b.copy()
    for _ in range(2):
        b = np.abs(b)
        over = b.sum(axis=1) > 1.0
        b[over] = 1.0 - b[over][:, ::-1]
    b = np.clip(b, 0.0, 1.0)
    total = b.sum(axis=1, keepdims=True)
    return np.where(total > 1.0, b / np.maximum(total, 1e-30), b)


@dataclass(frozen=True)
class LightmapResult:
    """irradiance : (N, 3) float32; valid : (N,) bool (False: the texel sits inside geometry);
    direction : (N, 4) float32, the light's dominant world direction and its directionality;
    sh : (N, 4, 3) float32, the L1 spherical-harmonic irradiance terms (see `_Incoming.per_point`)."""

    irradiance: np.ndarray
    valid: np.ndarray
    direction: np.ndarray
    sh: np.ndarray


def bake_lightmap(
    surface: Surface,
    scene: RayScene,
    shading: SceneShading,
    offset_normals: np.ndarray,
    lights: list,
    *,
    samples: int = 64,
    bounces: int = 2,
    russian_roulette: int = 3,
    leak_threshold: float = 0.5,
    seed: int = 0,
    directions: bool = False,
    sh: bool = False,
    base_dir: Path = Path("."),
    working: str = "lin_rec709",
    ocio: str | None = None,
    mesh: Mesh | None = None,
) -> LightmapResult:
    """Irradiance of every texel of `surface` from `lights` and emissive meshes.

    Parameters
    ----------
    offset_normals : (N, 3) float
        Per texel, the geometric normal on the shading normal's side (ray offsets).
    lights : list of config lights
    directions, sh : bool
        Also keep the light's dominant direction / its L1 spherical harmonics.
    mesh : Mesh, optional
        The mesh `surface` was rasterized from: paths then start all over their texel, not at its center.
    """
    direct, skies = scene_lights(lights, base_dir, working, ocio)
    traced = trace_irradiance(
        surface.position,
        surface.normal,
        offset_normals,
        surface.linear_index,
        scene,
        shading,
        direct,
        skies,
        samples=samples,
        bounces=bounces,
        russian_roulette=russian_roulette,
        seed=seed,
        directions=directions,
        sh=sh,
        footprints=None if mesh is None else TexelFootprints.of(surface, mesh),
    )
    return LightmapResult(
        irradiance=traced.irradiance, valid=traced.backface <= leak_threshold, direction=traced.direction, sh=traced.sh
    )


# Rec. 709 luminance weights: how much a contribution counts toward the dominant direction.
_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


class _Incoming:
    """Per path of a batch, where its light came from (at the point itself: a light's direction, or the
    first ray's for light that came in along it): the luminance-weighted sum of those directions (the
    direction map) and the radiance's projection on the spherical harmonics of bands 0 and 1 (SH L1)."""

    def __init__(self, paths: int, normal: np.ndarray, directions: bool, sh: bool) -> None:
        self.directions, self.sh = directions, sh
        self.enabled = directions or sh
        """Off: nothing is kept (neither map asked for)."""
        self.first = np.zeros((paths, 3)) if self.enabled else np.zeros((0, 3))
        """The first bounce ray's direction of each path."""
        self.normal = normal
        self.sum = np.zeros((paths, 3)) if directions else np.zeros((0, 3))
        self.weight = np.zeros(paths) if directions else np.zeros(0)
        self.moments = np.zeros((paths, 4, 3)) if sh else np.zeros((0, 4, 3))
        """Per path and RGB channel: sum of w and of w * (x, y, z) of the directions, w = L / pdf."""

    def add(self, paths: np.ndarray, contribution: np.ndarray, toward: np.ndarray | None) -> None:
        """Light `contribution` (M, 3) reached `paths` from `toward` (M, 3; None: along their first rays)."""
        if not self.enabled:
            return
        w_dir = self.first[paths] if toward is None else toward
        if self.directions:
            lum = contribution @ _LUMINANCE
            self.sum[paths] += lum[:, None] * w_dir
            self.weight[paths] += lum
        if self.sh:
            # A contribution is an irradiance estimate L cos / pdf: over the cosine, the radiance's L / pdf.
            w = contribution / np.maximum(_dot(self.normal[paths], w_dir), 1e-6)[:, None]
            self.moments[paths, 0] += w
            self.moments[paths, 1:] += w_dir[:, :, None] * w[:, None, :]

    def per_point(self, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """Per point (`samples` consecutive paths):

        - (P, 4) the unit mean direction and its directionality (zeros without `directions`);
        - (P, 4, 3) the SH L1 irradiance terms E0 (RGB) and E1 along world x, y, z (RGB each), such that
          the irradiance on a surface of any unit normal n there is E0 + E1 . n: E0 = pi Y00 L00 and
          E1 = (2 pi / 3) Y1 (L11, L1-1, L10) (Ramamoorthi and Hanrahan 2001), which with Y00^2 = 1 / (4 pi)
          and Y1^2 = 3 / (4 pi) are mean(w) / 4 and mean(w d) / 2 (zeros without `sh`).
        """
        points = len(self.first) // samples if self.enabled else 0
        direction = np.zeros((points, 4))
        if self.directions:
            total = self.sum.reshape(-1, samples, 3).sum(axis=1)
            weight = self.weight.reshape(-1, samples).sum(axis=1)
            length = np.linalg.norm(total, axis=1)
            unit = total / np.maximum(length, 1e-30)[:, None]
            direction = np.column_stack([unit, np.where(weight > 0, length / np.maximum(weight, 1e-30), 0.0)])
        sh = np.zeros((points, 4, 3))
        if self.sh:
            mean = self.moments.reshape(-1, samples, 4, 3).mean(axis=1)
            sh = np.concatenate([mean[:, :1] / 4.0, mean[:, 1:] / 2.0], axis=1)
        return direction, sh


class _Stratified:
    """The random numbers of a batch's paths: a scrambled Sobol' point set of `samples` points in all of a
    path's dimensions (every bounce's direction, roulette and light samples), shifted per texel
    (Cranley-Patterson rotation), so that each texel's paths cover every dimension evenly; unbiased per
    texel, as AO's rays are. Paths are texel-major: path p is sample p % samples of texel p // samples."""

    def __init__(self, samples: int, seed: int, texel_keys: np.ndarray, dims: int) -> None:
        self.samples = samples
        self.pattern = _sobol(samples, dims, seed % 2**32)
        self.shift = uniform(texel_keys, 0, dims)  # (texels, dims): each texel's rotation

    def __call__(self, dim: int, count: int, paths: np.ndarray) -> np.ndarray:
        """(len(paths), count) numbers in [0, 1) of dimensions dim .. dim + count - 1 of `paths`."""
        return rotated_points(self.pattern, self.shift, self.samples, paths, dim, count)


@functools.lru_cache(maxsize=16)
def _sobol(samples: int, dims: int, seed: int) -> np.ndarray:
    """(samples, dims) scrambled Sobol' points (AO's base pattern in more dimensions), made once per size."""
    from texbake.raytrace.sampling import base_pattern

    return base_pattern(samples, "sobol", seed, dims)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) row-wise dot products of (N, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def _max3(a: np.ndarray) -> np.ndarray:
    """(N,) largest of the three channels of (N, 3)."""
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def _bounce_pdf(cos: np.ndarray, defensive: bool) -> np.ndarray:
    """Solid-angle density of a bounce direction at cosine `cos`: cosine-weighted, or (defensive) an even
    mix of cosine-weighted and uniform over the hemisphere."""
    return 0.5 * cos / np.pi + 0.25 / np.pi if defensive else cos / np.pi


def _uniform_about(n: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 3) directions uniform over the hemispheres about unit normals n (N, 3), from u (N, 2)."""
    t, b = orthonormal_frame(n)
    z = u[:, :1]
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * u[:, 1:]
    return r * np.cos(phi) * t + r * np.sin(phi) * b + z * n


def _power_heuristic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Veach's power heuristic a^2 / (a^2 + b^2) (1 where both are 0)."""
    a2, b2 = a * a, b * b
    return np.where(a2 + b2 > 0, a2 / np.maximum(a2 + b2, 1e-300), 1.0)


def _emitter_sample(
    emitters: Emitters,
    shading: SceneShading,
    scene: RayScene,
    u: np.ndarray,
    x: np.ndarray,
    n: np.ndarray,
    origin: np.ndarray,
    defensive: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) irradiance estimate from one point on an emissive face per path vertex, MIS-weighted against
    the cosine-sampled bounce ray (which finds the same emitters: its hits carry the other weight), and
    (N, 3) the directions toward those points."""
    out = np.zeros((len(x), 3))
    index, bary, point, wi, dist, pdf = emitters.sample(x, n, u)
    ok = np.flatnonzero(pdf > 0)
    if not len(ok):
        return out, wi
    tmax = (dist[ok] * (1 - 1e-4) - scene.epsilon).astype(np.float32)
    visible = ~scene.occluded(origin[ok], wi[ok], tmax)
    ok = ok[visible]
    if not len(ok):
        return out, wi
    e = index[ok]
    radiance = shading.emission(emitters.mesh[e], emitters.face[e], bary[ok], point[ok], emitters.normal[e])
    cos_x = _dot(n[ok], wi[ok])
    weight = _power_heuristic(pdf[ok], _bounce_pdf(cos_x, defensive))
    out[ok] = radiance * (cos_x * weight / pdf[ok])[:, None]
    return out, wi


def scene_lights(lights: list, base_dir: Path, working: str, ocio: str | None) -> tuple[list, list[Environment]]:
    """(lights sampled directly, skies) of config lights: lights with a sampler and HDR skies are sampled
    directly; every sky is what rays miss into."""
    records = [light_record(lt) for lt in lights]
    nee = [DirectLight(lt) for lt in records if lt.type in LIGHT_SAMPLERS]
    skies = [
        LIGHT_ENVIRONMENTS[lt.type](lt, base_dir, working, ocio) for lt in records if lt.type in LIGHT_ENVIRONMENTS
    ]
    return [*nee, *(s for s in skies if s.sampled_directly)], skies


def trace_irradiance(
    position: np.ndarray,
    normal: np.ndarray,
    offset_normals: np.ndarray,
    linear_index: np.ndarray,
    scene: RayScene,
    shading: SceneShading,
    direct: list,
    skies: list[Environment],
    *,
    samples: int,
    bounces: int,
    russian_roulette: int,
    seed: int,
    directions: bool = False,
    sh: bool = False,
    footprints: TexelFootprints | None = None,
) -> Traced:
    """Irradiance at points by path tracing, the share of first rays that hit back faces, and where the
    light came from.

    Parameters
    ----------
    position, normal, offset_normals : (N, 3) world points, shading normals, geometric normals on the
        shading normal's side
    linear_index : (N,) int
        A distinct index per point: its paths' random numbers derive from (seed, index, sample).
    footprints : TexelFootprints, optional
        The points' texels: each path then starts at its own point of its texel (stratified over the
        texel like every other dimension) instead of the texel's center.
    directions, sh : bool
        Keep the light's dominant direction / its SH L1 terms (zeros without).
    """
    n_tex = len(position)
    irradiance = np.zeros((n_tex, 3), np.float32)
    backface_share = np.zeros(n_tex)
    direction = np.zeros((n_tex, 4), np.float32)
    sh_terms = np.zeros((n_tex, 4, 3), np.float32)
    tracer = _PathTracer(
        scene,
        shading,
        direct,
        skies,
        samples=samples,
        bounces=bounces,
        russian_roulette=russian_roulette,
        directions=directions,
        sh=sh,
        jitter=footprints is not None,
    )

    def batch(span: tuple[int, int]) -> None:
        start, stop = span
        x = np.repeat(position[start:stop].astype(np.float64), samples, axis=0)
        n = np.repeat(normal[start:stop].astype(np.float64), samples, axis=0)
        ng = np.repeat(offset_normals[start:stop].astype(np.float64), samples, axis=0)
        strata = _Stratified(samples, seed, path_keys(seed, linear_index[start:stop], 1), tracer.dims)
        if footprints is not None:
            x, n = _spread_starts(
                footprints, scene, x, n, ng, start, samples, strata(tracer.dims - 2, 2, np.arange(len(x)))
            )
        total, backface, incoming = tracer.trace(x, n, ng, strata)
        irradiance[start:stop] = total.reshape(-1, samples, 3).mean(axis=1)
        backface_share[start:stop] = backface.reshape(-1, samples).mean(axis=1)
        if incoming.enabled:
            direction[start:stop], sh_terms[start:stop] = incoming.per_point(samples)

    # Batches run on the scene's threads (both cores busy); each writes its own rows.
    per_batch = max(1, PATHS_PER_BATCH // samples)
    scene.map(batch, [(a, min(a + per_batch, n_tex)) for a in range(0, n_tex, per_batch)])
    return Traced(irradiance, backface_share, direction, sh_terms)


def _spread_starts(
    footprints: TexelFootprints,
    scene: RayScene,
    center: np.ndarray,
    normal: np.ndarray,
    offset_normal: np.ndarray,
    first: int,
    samples: int,
    u: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Path starts (P, 3) and normals spread over their texels (texel-major, from texel `first` on) by
    u (P, 2); a start that geometry separates from its texel's center (where a wall stands on the
    surface, the part of the texel behind it: under a box resting on a floor) stays at the center, so
    a texel is the mean over the part of it that can be seen."""
    x, n = footprints.at(first + np.arange(len(center)) // samples, u)
    # The segment from the center to the start, lifted off the surface as rays leave it.
    d = x - center
    length = np.sqrt(_dot(d, d))
    moved = np.flatnonzero(length > 0)
    hidden = scene.occluded(
        center[moved] + scene.epsilon * offset_normal[moved],
        d[moved] / length[moved, None],
        (length[moved] * (1 + 1e-4)).astype(np.float32),
    )
    back = moved[hidden]
    x[back], n[back] = center[back], normal[back]
    return x, n


class Traced(NamedTuple):
    """What `trace_irradiance` finds per point.

    Attributes
    ----------
    irradiance : (N, 3) float32
    backface : (N,) float
        Share of first rays that hit back faces, in [0, 1].
    direction : (N, 4) float32
        The luminance-weighted mean of the directions light arrived from (the first ray's, for light
        that bounced) normalized, and its length before normalizing over the luminance (directionality).
    sh : (N, 4, 3) float32
        SH L1 irradiance terms E0 and E1 (x, y, z), RGB each: E(n) = E0 + E1 . n.
    """

    irradiance: np.ndarray
    backface: np.ndarray
    direction: np.ndarray
    sh: np.ndarray


class _PathTracer:
    """The paths of a batch, bounce by bounce (wavefront): next-event estimation of every light and
    emitter, a cosine-weighted bounce ray, Russian roulette."""

    def __init__(
        self,
        scene: RayScene,
        shading: SceneShading,
        direct: list,
        skies: list[Environment],
        *,
        samples: int,
        bounces: int,
        russian_roulette: int,
        directions: bool,
        sh: bool,
        jitter: bool,
    ) -> None:
        self.scene, self.shading, self.direct, self.skies = scene, shading, direct, skies
        self.samples, self.bounces, self.russian_roulette = samples, bounces, russian_roulette
        self.directions, self.sh = directions, sh
        # Random dimensions per bounce: direction (2), roulette (1), the first bounce's choice of density (1),
        # then 2 per light, then 3 for an emissive face (next-event estimation of emitters, weighted against
        # the bounce ray by MIS); the last 2, the start's place in its texel.
        self.emitters = shading.emitters()
        self.dims_per_bounce = 4 + 2 * len(direct) + (3 if self.emitters is not None else 0)
        self.dims = self.dims_per_bounce * (bounces + 1) + (2 if jitter else 0)

    def trace(self, x: np.ndarray, n: np.ndarray, ng: np.ndarray, strata: _Stratified):
        """Paths from points x (P, 3) with shading normals n and offset normals ng: per path the irradiance
        estimate (P, 3), whether its first ray hit a back face (P,), and its light's directions."""
        scene, shading, emitters = self.scene, self.shading, self.emitters
        far = np.float32(3e37)
        paths = len(x)
        total = np.zeros((paths, 3))
        backface = np.zeros(paths, bool)
        flux = _Incoming(paths, n, self.directions, self.sh)
        # The live paths' state, compacted every bounce: their indices, vertices and throughput.
        ids = np.arange(paths)
        beta = np.ones((paths, 3))
        for depth in range(self.bounces + 1):
            if len(ids) == 0:
                break
            dim = depth * self.dims_per_bounce
            # SH needs L / pdf bounded: the first bounce draws from cosine and uniform densities evenly.
            defensive = self.sh and depth == 0
            origin = x + scene.epsilon * ng
            # Next-event estimation: every explicit light, one sample each.
            for j, light in enumerate(self.direct):
                u = strata(dim + 4 + 2 * j, 2, ids)
                ls = light.sample(x, n, u)
                idx = np.flatnonzero(_max3(ls.irradiance) > 0)
                if not len(idx):
                    continue
                tmax = np.where(np.isfinite(ls.dist[idx]), ls.dist[idx] * (1 - 1e-4) - scene.epsilon, far)
                seen = idx[~scene.occluded(origin[idx], ls.wi[idx], tmax.astype(np.float32))]
                c = beta[seen] * ls.irradiance[seen]
                total[ids[seen]] += c
                flux.add(ids[seen], c, ls.wi[seen] if depth == 0 else None)
            if emitters is not None:
                u = strata(dim + 4 + 2 * len(self.direct), 3, ids)
                c, toward = _emitter_sample(emitters, shading, scene, u, x, n, origin, defensive)
                c = beta * c
                total[ids] += c
                flux.add(ids, c, toward if depth == 0 else None)
            # Bounce: a cosine-weighted ray, whose estimate of E is pi * L_in.
            u = strata(dim, 2, ids)
            wi = cosine_about(n, u)
            if defensive:
                uniform_dir = strata(dim + 3, 1, ids)[:, 0] < 0.5
                wi[uniform_dir] = _uniform_about(n[uniform_dir], u[uniform_dir])
                # Its estimate of E is L_in cos / pdf: beta carries cos / (pi pdf) beside the pi below.
                cos = np.maximum(_dot(n, wi), 0.0)
                beta = beta * (cos / (np.pi * _bounce_pdf(cos, True)))[:, None]
            if depth == 0 and flux.enabled:
                flux.first[ids] = wi
            hits = scene.intersect(origin, wi)
            miss = ~hits.hit
            for sky in self.skies:
                if not sky.sampled_directly and miss.any():
                    c = beta[miss] * np.pi * sky.radiance(wi[miss])
                    total[ids[miss]] += c
                    flux.add(ids[miss], c, None)
            hit_idx = np.flatnonzero(hits.hit)
            if len(hit_idx) == 0:
                break
            face, bary = hits.face[hit_idx], hits.bary[hit_idx].astype(np.float64)
            w_hit = wi[hit_idx]
            hp, hn, hng = shading.hit_frame(face, bary, w_hit)
            args = (hits.mesh[hit_idx], face, bary, hp, hn)
            emitted = shading.emission(*args) if shading.emissive else None
            if depth == 0:
                # A first hit on a back face means the texel is inside geometry (a leak), unless that
                # face emits: an emitter seen from behind is a light, not a wall around the texel.
                front = _dot(hits.geometric_normal[hit_idx], w_hit) < 0
                lit = np.zeros(len(hit_idx), bool) if emitted is None else _max3(emitted) > 0
                backface[ids[hit_idx]] = ~front & ~lit
            if emitted is not None:
                weight = np.ones(len(hit_idx))
                if emitters is not None:  # MIS: the share the bounce ray gets against emitter sampling
                    cos_x = np.maximum(_dot(n[hit_idx], w_hit), 0.0)
                    unit_ng = hits.geometric_normal[hit_idx] / np.maximum(
                        np.linalg.norm(hits.geometric_normal[hit_idx], axis=1, keepdims=True), 1e-30
                    )
                    p_light = emitters.pdf(face, hits.t[hit_idx].astype(np.float64), _dot(unit_ng, w_hit))
                    weight = _power_heuristic(_bounce_pdf(cos_x, defensive), p_light)
                c = beta[hit_idx] * np.pi * emitted * weight[:, None]
                total[ids[hit_idx]] += c
                flux.add(ids[hit_idx], c, None)
            if depth == self.bounces:
                break
            # Continue from the hits: throughput times albedo; Russian roulette from `russian_roulette` on.
            ids, beta = ids[hit_idx], beta[hit_idx] * shading.albedo(*args)
            x, n, ng = hp, hn, hng
            keep = _max3(beta) > 0
            if depth + 1 >= self.russian_roulette:
                q = np.sqrt(np.clip(_max3(beta), 0.0, 1.0))
                keep &= strata(dim + 2, 1, ids)[:, 0] < q
                beta = beta / np.where(keep, q, 1.0)[:, None]
            if not keep.all():
                ids, beta, x, n, ng = ids[keep], beta[keep], x[keep], n[keep], ng[keep]
        return total, backface, flux
