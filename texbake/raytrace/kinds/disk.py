"""A one-sided disc area light of radiance L."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.config.base import Direction
from texbake.config.lights import Animated, Color, Vec3
from texbake.raytrace.lights import (
    LightSample,
    area_sample,
    light_type,
    orthonormal_frame,
    unit,
)


class DiskLight(Animated):
    """A one-sided disc area light."""

    type: Literal["disk"]
    """Light type."""

    center: Vec3
    """Center of the disc."""

    normal: Direction
    """Side it emits toward."""

    radius: float = Field(gt=0)
    """Disc radius."""

    radiance: float = Field(default=1.0, ge=0)
    """Emitted radiance, W/(m^2 sr)."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


@light_type("disk", DiskLight)
def _disk(light: DiskLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    normal = unit(light.normal)
    t, b = orthonormal_frame(normal)
    r = light.radius * np.sqrt(u[:, 0])
    phi = 2 * np.pi * u[:, 1]
    y = np.asarray(light.center, np.float64) + (r * np.cos(phi))[:, None] * t + (r * np.sin(phi))[:, None] * b
    return area_sample(light, x, n, y, normal, np.pi * light.radius**2)
