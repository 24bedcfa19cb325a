"""A one-sided rectangular area light of radiance L."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from texbake.config.lights import Animated, Color, Vec3
from texbake.raytrace.lights import (
    LightSample,
    area_sample,
    light_type,
)


class RectLight(Animated):
    """A one-sided rectangular area light; it emits toward edge_u x edge_v."""

    type: Literal["rect"]
    """Light type."""

    center: Vec3
    """Center of the rectangle."""

    edge_u: Vec3
    """One full edge vector."""

    edge_v: Vec3
    """The other full edge vector; the light faces edge_u x edge_v."""

    @model_validator(mode="after")
    def _area(self) -> RectLight:
        u, v = self.edge_u, self.edge_v
        cross = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        if max(abs(c) for c in cross) == 0.0:
            raise ValueError("edge_u and edge_v are parallel or zero: the rectangle has no area")
        return self

    radiance: float = Field(default=1.0, ge=0)
    """Emitted radiance, W/(m^2 sr)."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


@light_type("rect", RectLight)
def _rect(light: RectLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    eu, ev = np.asarray(light.edge_u, np.float64), np.asarray(light.edge_v, np.float64)
    normal = np.cross(eu, ev)
    area = float(np.linalg.norm(normal))
    normal /= area
    y = np.asarray(light.center, np.float64) + (u[:, :1] - 0.5) * eu + (u[:, 1:] - 0.5) * ev
    return area_sample(light, x, n, y, normal, area)
