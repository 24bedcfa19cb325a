"""An isotropic point light: intensity I (W/sr), irradiance I cos / r^2."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.config.lights import Animated, Color, Vec3
from texbake.raytrace.lights import (
    LightSample,
    light_type,
    point_irradiance,
)


class PointLight(Animated):
    """An isotropic point light."""

    type: Literal["point"]
    """Light type."""

    position: Vec3
    """Where it is."""

    intensity: float = Field(default=1.0, ge=0)
    """Radiant intensity, W/sr: irradiance I cos(theta) / r^2 at distance r."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


@light_type("point", PointLight)
def _point(light: PointLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    wi, dist, e = point_irradiance(light, x, n)
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))
