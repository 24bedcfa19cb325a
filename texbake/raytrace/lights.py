"""Next-event estimation for each light type, vectorized over points.

`sample(light, x, n, u)` draws one point or direction on the light for each
shading point and returns what a visible sample adds to the irradiance
there: E = L cos(theta_x) / pdf (area lights: L cos_x cos_l A / r^2). The
caller traces the shadow rays. Lights found this way are never also
counted when a bounce ray hits them; emissive meshes and constant or
gradient skies are found by bounce rays only.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

from texbake.config.base import plain_record
from texbake.config.lights import LIGHT_MODELS, register_model


@dataclass(frozen=True)
class LightSample:
    """wi: (N, 3) unit directions toward the light; dist: (N,) distance (inf for distant);
    irradiance: (N, 3) what the sample adds if nothing blocks it."""

    wi: np.ndarray
    dist: np.ndarray
    irradiance: np.ndarray


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def orthonormal_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent and bitangent for unit normals (N, 3) or (3,) (Duff et al. 2017, as the ray generators)."""
    from texbake.raytrace.sampling import orthonormal_frames  # numba: not when a config is only loaded

    t, b = orthonormal_frames(np.ascontiguousarray(np.reshape(n, (-1, 3)), np.float64))
    return (t, b) if np.ndim(n) == 2 else (t[0], b[0])


def towards(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = y - x
    dist = np.linalg.norm(d, axis=1)
    return d / np.maximum(dist, 1e-30)[:, None], dist


# Light types: each is one module in texbake/raytrace/kinds/ (its config model and its sampler). -----


@functools.cache
def record_type(model: type) -> type:
    """The engine's plain record of a light's config model: a frozen dataclass of the same keys, less
    `animate` (the loader has evaluated it)."""
    return plain_record(model, __name__, leave_out=("animate",))


def light_record(config: Any) -> Any:
    """The engine record of a config light: its type's record (record_type) with the config's values."""
    kind = record_type(LIGHT_MODELS[config.type])
    return kind(**{f.name: getattr(config, f.name) for f in dataclasses.fields(kind)})


Sampler = Callable[[Any, np.ndarray, np.ndarray, np.ndarray], LightSample]
"""sampler(light, x, n, u) -> LightSample: one sample per point (see `sample`); `light` is the engine record
(light_record), with its model's keys."""

LIGHT_SAMPLERS: dict[str, Sampler] = {}
"""Next-event estimation of every light `type` that has one (the sky's is its Environment's)."""


class Environment(Protocol):
    """What rays that leave the scene see (texbake.raytrace.kinds.sky.Sky)."""

    @property
    def sampled_directly(self) -> bool:
        """Whether next-event estimation samples it (an HDR image), or only bounce rays find it."""

    def radiance(self, d: np.ndarray) -> np.ndarray:
        """(N, 3) radiance arriving from unit directions d (N, 3)."""

    def sample(self, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
        """One sample per point, as `sample`."""


LIGHT_ENVIRONMENTS: dict[str, Callable[..., Environment]] = {}
"""The light types that surround the scene (skies), by name."""

F = TypeVar("F", bound=Callable[..., Any])


def light_type(name: str, model: type) -> Callable[[F], F]:
    """@light_type(name, model): register the decorated function as the sampler of lights `type: name`,
    configured by `model` (its `type: Literal[name]` model; texbake.config.lights.LIGHT_MODELS)."""

    def register(sampler: F) -> F:
        register_model(name, model)
        LIGHT_SAMPLERS[name] = sampler
        return sampler

    return register


def environment_light(name: str, model: type, environment: Callable[..., Environment]) -> None:
    """Register light type `name` (configured by `model`) as an environment: no sampler of its own;
    environment(record, base_dir, working, ocio) makes what rays that leave the scene see."""
    register_model(name, model)
    LIGHT_ENVIRONMENTS[name] = environment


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
    light : a light record (light_record) of a type with a sampler
    x, n : (N, 3) float64
        Shading points and their unit normals.
    u : (N, 2) float64 in [0, 1)

    Returns
    -------
    LightSample
    """
    return LIGHT_SAMPLERS[light.type](light, x, n, u)


def point_irradiance(light: Any, x: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Direction, distance and irradiance (inverse square, cosine) of a point emitter."""
    wi, dist = towards(x, np.asarray(light.position, dtype=np.float64)[None, :])
    e = light.intensity * np.maximum((n * wi).sum(axis=1), 0.0) / np.maximum(dist, 1e-30) ** 2
    return wi, dist, e


def area_sample(
    light: Any, x: np.ndarray, n: np.ndarray, y: np.ndarray, normal: np.ndarray, area: float
) -> LightSample:
    """A one-sided area light sampled at points y (N, 3) spread uniformly over its `area`."""
    wi, dist = towards(x, y)
    cos_x = np.maximum((n * wi).sum(axis=1), 0.0)
    cos_l = np.maximum(-(wi @ normal), 0.0)  # one-sided: emits toward its normal
    e = light.radiance * cos_x * cos_l * area / np.maximum(dist, 1e-30) ** 2
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))


# Skies ------------------------------------------------------------------------------


# The light types register as their modules are imported.
from texbake.raytrace import kinds as _kinds  # noqa: E402, F401
