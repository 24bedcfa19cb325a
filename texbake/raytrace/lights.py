"""Next-event estimation for each light type, vectorized over points.

`sample(light, x, n, u)` draws one point or direction on the light for each
shading point and returns what a visible sample adds to the irradiance
there: E = L cos(theta_x) / pdf (area lights: L cos_x cos_l A / r^2). The
caller traces the shadow rays. Lights found this way are never also
counted when a bounce ray hits them; emissive meshes and constant or
gradient skies are found by bounce rays only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from texbake.raytrace.sampling import orthonormal_frames
from texbake.registry import registrar


@dataclass(frozen=True)
class LightSample:
    """wi: (N, 3) unit directions toward the light; dist: (N,) distance (inf for distant);
    irradiance: (N, 3) what the sample adds if nothing blocks it."""

    wi: np.ndarray
    dist: np.ndarray
    irradiance: np.ndarray


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def orthonormal_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent and bitangent for unit normals (N, 3) or (3,) (Duff et al. 2017, as the ray generators)."""
    t, b = orthonormal_frames(np.ascontiguousarray(np.reshape(n, (-1, 3)), np.float64))
    return (t, b) if np.ndim(n) == 2 else (t[0], b[0])


def _towards(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = y - x
    dist = np.linalg.norm(d, axis=1)
    return d / np.maximum(dist, 1e-30)[:, None], dist


# Lights as the engine sees them: plain records (config-independent), one per `type`. -------------

Vec = tuple[float, float, float]


@dataclass(frozen=True)
class PointLight:
    """An isotropic point emitter: intensity I (W/sr)."""

    position: Vec
    intensity: float = 1.0
    color: Vec = (1.0, 1.0, 1.0)
    type: str = "point"


@dataclass(frozen=True)
class SpotLight(PointLight):
    """A point emitter limited to a cone of full `angle` degrees about `direction`, `blend` soft."""

    direction: Vec = (0.0, 0.0, -1.0)
    angle: float = 45.0
    blend: float = 0.15
    type: str = "spot"


@dataclass(frozen=True)
class SunLight:
    """A distant light of irradiance E, a disc `angle` degrees wide, shining along `direction`."""

    direction: Vec
    irradiance: float = 1.0
    angle: float = 0.0
    color: Vec = (1.0, 1.0, 1.0)
    type: str = "sun"


@dataclass(frozen=True)
class RectLight:
    """A one-sided rectangle of radiance L, emitting toward edge_u x edge_v."""

    center: Vec
    edge_u: Vec
    edge_v: Vec
    radiance: float = 1.0
    color: Vec = (1.0, 1.0, 1.0)
    type: str = "rect"


@dataclass(frozen=True)
class DiskLight:
    """A one-sided disc of radiance L, emitting toward `normal`."""

    center: Vec
    normal: Vec
    radius: float
    radiance: float = 1.0
    color: Vec = (1.0, 1.0, 1.0)
    type: str = "disk"


@dataclass(frozen=True)
class SkyLight:
    """Radiance from every direction: constant, a zenith-horizon gradient, or a lat-long image."""

    color: Vec = (1.0, 1.0, 1.0)
    horizon: Vec | None = None
    ground: Vec | None = None
    image: str | None = None
    strength: float = 1.0
    up: Vec = (0.0, 1.0, 0.0)
    rotation: float = 0.0
    projection: str | None = None
    layout: str | None = None
    colorspace: str | None = None
    latlong: str | None = None
    """A lat-long image's orientation (None: `khronos`; a loaded job holds its target's)."""
    type: str = "sky"


LIGHT_RECORDS: dict[str, type] = {r.type: r for r in (PointLight, SpotLight, SunLight, RectLight, DiskLight, SkyLight)}
"""The engine's record of each light `type`; its fields are the config's keys."""


def light_record(config: Any) -> Any:
    """The engine record of a config light (any object with the same attributes, such as the schema model)."""
    kind = LIGHT_RECORDS[config.type]
    return kind(**{f.name: getattr(config, f.name) for f in fields(kind) if f.name != "type"})


Sampler = Callable[[Any, np.ndarray, np.ndarray, np.ndarray], LightSample]
"""sampler(light, x, n, u) -> LightSample: one sample per point (see `sample`)."""

LIGHT_SAMPLERS: dict[str, Sampler] = {}
"""Next-event estimation for every light `type` but the sky (which texbake.raytrace.lights.Sky samples)."""


light_sampler = registrar(LIGHT_SAMPLERS)
"""@light_sampler(name): register the decorated function as the sampler of lights with `type: name`."""


@dataclass(frozen=True)
class DirectLight:
    """A light sampled by next-event estimation (every `type` in LIGHT_SAMPLERS)."""

    spec: Any

    def sample(self, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
        """One sample per point; see `sample`."""
        return sample(self.spec, x, n, u)


def sample(light: Any, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    """One light sample per point.

    Parameters
    ----------
    light : a light record (PointLight, SpotLight, SunLight, RectLight, DiskLight)
    x, n : (N, 3) float64
        Shading points and their unit normals.
    u : (N, 2) float64 in [0, 1)

    Returns
    -------
    LightSample
    """
    return LIGHT_SAMPLERS[light.type](light, x, n, u)


def _point_irradiance(light: Any, x: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Direction, distance and irradiance (inverse square, cosine) of a point emitter."""
    wi, dist = _towards(x, np.asarray(light.position, dtype=np.float64)[None, :])
    e = light.intensity * np.maximum((n * wi).sum(axis=1), 0.0) / np.maximum(dist, 1e-30) ** 2
    return wi, dist, e


@light_sampler("point")
def _point(light: PointLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    wi, dist, e = _point_irradiance(light, x, n)
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))


@light_sampler("spot")
def _spot(light: SpotLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    wi, dist, e = _point_irradiance(light, x, n)
    # A smoothstep from the cone's edge to its inner `blend` part.
    axis = _unit(light.direction)
    cos_a = -(wi @ axis)
    outer = np.cos(np.radians(light.angle / 2))
    inner = np.cos(np.radians(light.angle / 2 * (1 - light.blend)))
    t = np.clip((cos_a - outer) / max(inner - outer, 1e-12), 0.0, 1.0)
    e = e * t * t * (3 - 2 * t)
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))


@light_sampler("sun")
def _sun(light: SunLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    toward = -_unit(light.direction)
    half = np.radians(light.angle / 2)
    cos_t = 1.0 - u[:, 0] * (1.0 - np.cos(half))  # uniform in the sun's cone
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t**2))
    phi = 2 * np.pi * u[:, 1]
    t, b = orthonormal_frame(toward)
    wi = (sin_t * np.cos(phi))[:, None] * t + (sin_t * np.sin(phi))[:, None] * b + cos_t[:, None] * toward
    e = light.irradiance * np.maximum((n * wi).sum(axis=1), 0.0)
    return LightSample(wi, np.full(len(x), np.inf), e[:, None] * np.asarray(light.color, dtype=np.float64))


@light_sampler("rect")
def _rect(light: RectLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    eu, ev = np.asarray(light.edge_u, np.float64), np.asarray(light.edge_v, np.float64)
    normal = np.cross(eu, ev)
    area = float(np.linalg.norm(normal))
    normal /= area
    y = np.asarray(light.center, np.float64) + (u[:, :1] - 0.5) * eu + (u[:, 1:] - 0.5) * ev
    return _area_sample(light, x, n, y, normal, area)


@light_sampler("disk")
def _disk(light: DiskLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    normal = _unit(light.normal)
    t, b = orthonormal_frame(normal)
    r = light.radius * np.sqrt(u[:, 0])
    phi = 2 * np.pi * u[:, 1]
    y = np.asarray(light.center, np.float64) + (r * np.cos(phi))[:, None] * t + (r * np.sin(phi))[:, None] * b
    return _area_sample(light, x, n, y, normal, np.pi * light.radius**2)


def _area_sample(
    light: Any, x: np.ndarray, n: np.ndarray, y: np.ndarray, normal: np.ndarray, area: float
) -> LightSample:
    """A one-sided area light sampled at points y (N, 3) spread uniformly over its `area`."""
    wi, dist = _towards(x, y)
    cos_x = np.maximum((n * wi).sum(axis=1), 0.0)
    cos_l = np.maximum(-(wi @ normal), 0.0)  # one-sided: emits toward its normal
    e = light.radiance * cos_x * cos_l * area / np.maximum(dist, 1e-30) ** 2
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))


# Skies ------------------------------------------------------------------------------


class Sky:
    """A sky light: radiance by direction, and importance sampling for HDR images.

    An image is any environment projection (texbake.envmap), placed with its pole on `up` and turned
    `rotation` degrees about it; lat-long images in the `latlong` orientation. Importance sampling runs
    on a lat-long of the image (the image itself when it is one) by luminance x sin(theta).
    """

    def __init__(
        self, spec: SkyLight, base_dir: Path = Path("."), working: str = "lin_rec709", ocio: str | None = None
    ) -> None:
        self.spec = spec
        self.up = _unit(spec.up)
        self.env = None
        if spec.image is not None:
            from texbake.envmap.tasks import load

            layout = None if spec.layout == "faces" else spec.layout
            env = load(
                str(base_dir / spec.image),
                spec.projection,
                layout,
                tuple(self.up),
                spec.rotation,
                "opengl",
                spec.colorspace,
                ocio,
                working,
                spec.latlong or "khronos",
            )
            self.env = env
            latlong = (
                env.cell_centered() if env.projection == "latlong" else env.convert("latlong", max(2 * env.size, 32))
            )
            self.image = latlong.faces[0][..., :3].astype(np.float64)
            if self.image.shape[2] < 3:
                self.image = np.repeat(self.image[..., :1], 3, axis=2)
            self.latlong = latlong
            h, w, _ = self.image.shape
            theta = (np.arange(h) + 0.5) / h * np.pi
            lum = self.image @ np.array([0.2126, 0.7152, 0.0722])
            weight = np.maximum(lum, 0.0) * np.sin(theta)[:, None] + 1e-12
            self.row_cdf = np.cumsum(weight.sum(axis=1))
            self.row_cdf /= self.row_cdf[-1]
            self.col_cdf = np.cumsum(weight, axis=1)
            self.col_cdf /= self.col_cdf[:, -1:]
            self.pdf_uv = weight / weight.sum() * (w * h)  # density over the unit (s, t) square

    @property
    def sampled_directly(self) -> bool:
        """HDR images are light-sampled; constant and gradient skies are found by bounce rays."""
        return self.env is not None

    def radiance(self, d: np.ndarray) -> np.ndarray:
        """(N, 3) radiance arriving from unit directions d (N, 3)."""
        s = self.spec
        if self.env is not None:
            values = self.env.lookup(d).astype(np.float64)
            return (values if values.shape[1] >= 3 else np.repeat(values[:, :1], 3, axis=1))[:, :3] * s.strength
        zenith = np.asarray(s.color, np.float64)
        if s.horizon is None and s.ground is None:
            return np.broadcast_to(zenith * s.strength, (len(d), 3)).copy()
        horizon = np.asarray(s.horizon if s.horizon is not None else s.color, np.float64)
        ground = np.asarray(s.ground if s.ground is not None else horizon, np.float64)
        up = (d @ self.up)[:, None]
        sky = horizon + (zenith - horizon) * np.clip(up, 0, 1)
        return np.where(up >= 0, sky, ground) * s.strength

    def sample(self, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
        """Importance-sample the image by luminance x sin(theta); E = L cos / pdf."""
        from texbake.envmap.projections import PROJECTIONS, to_world

        assert self.env is not None
        h, w, _ = self.image.shape
        row = np.minimum(np.searchsorted(self.row_cdf, u[:, 0], side="right"), h - 1)
        col = _search_rows(self.col_cdf, row, u[:, 1])
        # Where u fell inside the chosen row and column is again uniform: the sub-texel position.
        lo_r = np.where(row > 0, self.row_cdf[row - 1], 0.0)
        fr = np.clip((u[:, 0] - lo_r) / np.maximum(self.row_cdf[row] - lo_r, 1e-300), 0, 1)
        lo_c = np.where(col > 0, self.col_cdf[row, col - 1], 0.0)
        fc = np.clip((u[:, 1] - lo_c) / np.maximum(self.col_cdf[row, col] - lo_c, 1e-300), 0, 1)
        t = (row + fr) / h
        canonical, _ = to_world(PROJECTIONS["latlong"], np.zeros(len(u), np.int64), (col + fc) / w, t)
        wi = canonical @ self.latlong.frame  # canonical -> world
        sin_t = np.sin(t * np.pi)
        pdf = self.pdf_uv[row, col] / (2 * np.pi**2 * np.maximum(sin_t, 1e-12))
        cos_x = np.maximum((n * wi).sum(axis=1), 0.0)
        e = self.image[row, col] * self.spec.strength * (cos_x / pdf)[:, None]
        return LightSample(wi, np.full(len(x), np.inf), e)


def _search_rows(cdf: np.ndarray, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    """searchsorted(cdf[r], value) for many (r, value) pairs at once."""
    h, w = cdf.shape
    flat = (cdf + np.arange(h)[:, None]).ravel()  # rows made disjoint: row r spans (r, r + 1]
    idx = np.searchsorted(flat, rows + values, side="right") - rows * w
    return np.clip(idx, 0, w - 1)
