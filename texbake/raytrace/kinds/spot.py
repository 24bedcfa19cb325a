"""A spot light: a point light limited to a cone with a smooth edge."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.config.base import Direction
from texbake.raytrace.kinds.point import PointLight
from texbake.raytrace.lights import (
    LightSample,
    light_type,
    point_irradiance,
    unit,
)


class SpotLight(PointLight):
    """A point light restricted to a cone, with a smooth edge."""

    type: Literal["spot"]  # type: ignore[assignment]  # narrows the parent's literal
    """Light type."""

    direction: Direction
    """The cone's axis."""

    angle: float = Field(default=45.0, gt=0, le=180)
    """Full cone angle in degrees: nothing outside it."""

    blend: float = Field(default=0.15, ge=0, le=1)
    """Share of the cone (from its edge inward) over which the light fades in."""


@light_type("spot", SpotLight)
def _spot(light: SpotLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    wi, dist, e = point_irradiance(light, x, n)
    # A smoothstep from the cone's edge to its inner `blend` part.
    axis = unit(light.direction)
    cos_a = -(wi @ axis)
    outer = np.cos(np.radians(light.angle / 2))
    inner = np.cos(np.radians(light.angle / 2 * (1 - light.blend)))
    t = np.clip((cos_a - outer) / max(inner - outer, 1e-12), 0.0, 1.0)
    e = e * t * t * (3 - 2 * t)
    return LightSample(wi, dist, e[:, None] * np.asarray(light.color, dtype=np.float64))
