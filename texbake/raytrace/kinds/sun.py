"""A distant sun: irradiance E from a direction, a disc of finite angle for soft shadows."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.config.base import Direction
from texbake.config.lights import Animated, Color
from texbake.raytrace.lights import (
    LightSample,
    light_type,
    orthonormal_frame,
    unit,
)


class SunLight(Animated):
    """A distant directional light (optionally a disc of finite angular size, for soft shadows)."""

    type: Literal["sun"]
    """Light type."""

    direction: Direction
    """Direction the light travels (from the sun toward the scene)."""

    irradiance: float = Field(default=1.0, ge=0)
    """Irradiance on a surface facing the sun, W/m^2."""

    angle: float = Field(default=0.0, ge=0, le=90)
    """Angular diameter in degrees (the real sun: 0.53); 0 gives hard shadows."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


@light_type("sun", SunLight)
def _sun(light: SunLight, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
    toward = -unit(light.direction)
    half = np.radians(light.angle / 2)
    cos_t = 1.0 - u[:, 0] * (1.0 - np.cos(half))  # uniform in the sun's cone
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t**2))
    phi = 2 * np.pi * u[:, 1]
    t, b = orthonormal_frame(toward)
    wi = (sin_t * np.cos(phi))[:, None] * t + (sin_t * np.sin(phi))[:, None] * b + cos_t[:, None] * toward
    e = light.irradiance * np.maximum((n * wi).sum(axis=1), 0.0)
    return LightSample(wi, np.full(len(x), np.inf), e[:, None] * np.asarray(light.color, dtype=np.float64))
