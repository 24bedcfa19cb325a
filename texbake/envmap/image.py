"""An environment map in memory: its projection, its faces, and lookups and conversions by direction."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from texbake.envmap import _kernels as k
from texbake.envmap.projections import PROJECTIONS, Projection, face_shape, oriented

# Grid side of the stratified lookups an output texel averages at most; beyond it the source is
# halved first (2x2 boxes), so shrinking a map many times stays one pass per level.
MAX_GRID = 8


@dataclass(frozen=True, eq=False)
class EnvMap:
    """Radiance by direction, in one projection.

    Attributes
    ----------
    projection : str
        A name of texbake.envmap.projections.PROJECTIONS.
    faces : (F, H, W, C) float32
        Scene-linear values, row 0 at the top of each face.
    frame : (3, 3) float
        Takes world directions to the map's canonical frame (projections.frame()).
    """

    projection: str
    faces: np.ndarray
    frame: np.ndarray = field(default_factory=lambda: np.eye(3))
    border: bool = False
    """A border-sampled lat-long (maketx's `oiio:sampleborder`): texels on the poles and the seam."""

    @property
    def proj(self) -> Projection:
        return PROJECTIONS[self.projection]

    @property
    def size(self) -> int:
        """A face's height in texels."""
        return int(self.faces.shape[1])

    @property
    def channels(self) -> int:
        return int(self.faces.shape[3])

    @functools.cached_property
    def padded(self) -> np.ndarray:
        """(F, H + 2, W + 2, C) faces bordered across their seams, for seamless bilinear lookups."""
        faces = np.ascontiguousarray(self.faces, np.float32)
        if self.proj.disc or self.projection == "dualparaboloid":
            faces = k.fill_off_map(self.proj.kernel, faces)
        return k.pad_faces(self.proj.kernel, faces)

    def lookup(self, dirs: np.ndarray) -> np.ndarray:
        """(N, C) float32 bilinear values in world directions (N, 3) (unit length)."""
        local = np.ascontiguousarray(np.asarray(dirs, np.float64).reshape(-1, 3) @ self.frame.T)
        if self.border:
            return k.lookup_border_latlong(np.ascontiguousarray(self.faces[0], np.float32), local)
        return k.lookup(self.proj.kernel, self.padded, local)

    def directions(self, face: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 3) world directions of face `face`'s texel centers, and (H, W) on-map flags."""
        _, h, w = face_shape(self.proj, self.size)
        d, valid = k.directions(self.proj.kernel, face, h, w)
        return d @ self.frame, valid

    def solid_angles(self) -> np.ndarray:
        """(F, H, W) solid angle of every texel, steradians (0 off the map)."""
        return k.solid_angles(self.proj.kernel, *face_shape(self.proj, self.size))

    def convert(self, projection: str, size: int, frame: np.ndarray | None = None) -> EnvMap:
        """This map in another projection (or size, or frame), each output texel integrated over its solid angle.

        Parameters
        ----------
        projection : target projection name
        size : target face height in texels (a lat-long's is half its width)
        frame : (3, 3) the target's world-to-canonical matrix (default: this map's)
        """
        target = PROJECTIONS[projection]
        frame = self.frame if frame is None else np.asarray(frame, np.float64)
        nf, h, w = face_shape(target, size)
        src = self.cell_centered()._reduced_for(target, h * w * nf)
        # Output canonical -> world -> source canonical.
        rotation = np.ascontiguousarray(src.frame @ frame.T)
        faces = k.resample(src.proj.kernel, src.padded, rotation, target.kernel, nf, h, w, MAX_GRID)
        return EnvMap(projection, faces, frame)

    def cell_centered(self) -> EnvMap:
        """This map with texel centers at ((i + 0.5) / W, (j + 0.5) / H): border-sampled lat-longs are
        resampled at the same size, every other map is itself."""
        if not self.border:
            return self
        d, _ = k.directions(k.LATLONG, 0, self.faces.shape[1], self.faces.shape[2])
        values = k.lookup_border_latlong(np.ascontiguousarray(self.faces[0], np.float32), d.reshape(-1, 3))
        return EnvMap(self.projection, values.reshape(1, *self.faces.shape[1:]), self.frame)

    def _reduced_for(self, target: Projection, texels: int) -> EnvMap:
        """This map halved until an output texel covers at most MAX_GRID^2 of its texels on average."""
        src = self
        while src.faces.shape[0] * src.faces.shape[1] * src.faces.shape[2] > MAX_GRID**2 * texels and src.size > 1:
            src = EnvMap(src.projection, _halve(src.faces), src.frame)
        return src


def _halve(faces: np.ndarray) -> np.ndarray:
    """(F, H, W, C) -> (F, H // 2, W // 2, C) by 2x2 box averages (odd edges dropped)."""
    f, h, w, c = faces.shape
    h2, w2 = max(h // 2, 1), max(w // 2, 1)
    cut = faces[:, : h2 * 2, : w2 * 2]
    return cut.reshape(f, h2, 2, w2, 2, c).mean(axis=(2, 4), dtype=np.float64).astype(np.float32)


def file_frame(projection: str) -> np.ndarray:
    """(3, 3) the frame a file of `projection` has by default: OpenGL's cube table, a lat-long's center on +X
    (projections.LATLONG_ORIENTATIONS['khronos'])."""
    return oriented(np.eye(3), projection)


def constant(projection: str, size: int, value: np.ndarray | list[float], frame: np.ndarray | None = None) -> EnvMap:
    """A map holding one value everywhere (in `frame`, default file_frame)."""
    nf, h, w = face_shape(PROJECTIONS[projection], size)
    v = np.asarray(value, np.float32)
    return EnvMap(
        projection, np.broadcast_to(v, (nf, h, w, len(v))).copy(), file_frame(projection) if frame is None else frame
    )


def from_function(projection: str, size: int, fn, frame: np.ndarray | None = None) -> EnvMap:
    """A map whose texels hold fn(world directions (N, 3)) -> (N, C) at their centers (0 off the map), in
    `frame` (default file_frame: its faces are what a file of it holds)."""
    frame = file_frame(projection) if frame is None else frame
    proj = PROJECTIONS[projection]
    nf, h, w = face_shape(proj, size)
    faces = []
    for f in range(nf):
        d, valid = k.directions(proj.kernel, f, h, w)
        values = np.asarray(fn((d @ frame).reshape(-1, 3)), np.float32).reshape(h, w, -1)
        faces.append(values * valid[..., None])
    return EnvMap(projection, np.stack(faces), frame)
