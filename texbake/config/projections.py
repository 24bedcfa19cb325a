"""Parameters of the projections that make UVs from positions: a bake layout's (`uv: {mode: planar,
planar: {...}}`) and a texture node's coordinates (`coords: planar, planar: {...}`)."""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from texbake.config.base import Direction, StrictModel


class PlanarSpec(StrictModel):
    """Planar projection: a frame's first two coordinates."""

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Origin of the frame."""

    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """XYZ Euler angles (degrees) of an orthonormal frame; ignored when `axes` is given."""

    axes: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = None
    """Three axis vectors (u, v, w) of a possibly non-orthogonal frame, inverted for you."""

    scale: tuple[float, float] = (1.0, 1.0)
    """u and v per unit along the first two axes."""

    offset: tuple[float, float] = (0.0, 0.0)
    """Added to (u, v)."""

    @model_validator(mode="after")
    def _frame(self) -> PlanarSpec:
        if self.axes is not None and abs(np.linalg.det(np.array(self.axes))) < 1e-12:
            raise ValueError("axes are linearly dependent (the frame is singular)")
        if 0.0 in self.scale:
            raise ValueError("scale must not be 0")
        return self


class CylindricalSpec(StrictModel):
    """Cylindrical projection: u = alpha phi / 2 pi + offset_u, v = z / height + offset_v."""

    axis: Direction = (0.0, 0.0, 1.0)
    """The cylinder's axis."""

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """A point on the axis (z = 0)."""

    height: float = Field(default=1.0, gt=0)
    """Length along the axis that spans v from 0 to 1."""

    alpha: float = Field(default=1.0, gt=0)
    """u per turn."""

    offset: tuple[float, float] = (0.0, 0.0)
    """Added to (u, v)."""


class SphericalSpec(StrictModel):
    """Spherical projection: u = phi / 2 pi, v = theta / pi (north pole at v = 1)."""

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Center of the sphere."""

    up: Direction = (0.0, 0.0, 1.0)
    """Direction of the north pole."""


class ProjectiveSpec(StrictModel):
    """Slide-projector mapping from a camera; faces facing away or outside the frustum are flagged."""

    position: tuple[float, float, float] = (0.0, 0.0, 5.0)
    """Projector position."""

    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Point it looks at."""

    up: Direction = (0.0, 1.0, 0.0)
    """Up direction of the image."""

    fov: float = Field(default=45.0, gt=0, lt=180)
    """Vertical field of view in degrees (perspective)."""

    extent: float | None = Field(default=None, gt=0)
    """Orthographic projection instead: the image's full height in mesh units."""

    aspect: float = Field(default=1.0, gt=0)
    """Image width / height."""

    @model_validator(mode="after")
    def _frame(self) -> ProjectiveSpec:
        view = np.subtract(self.target, self.position)
        if np.linalg.norm(view) < 1e-12:
            raise ValueError("position and target are the same point: the projector has no view direction")
        if np.linalg.norm(np.cross(view, self.up)) < 1e-9 * np.linalg.norm(view) * np.linalg.norm(self.up):
            raise ValueError("up is parallel to the view direction (target - position): the image has no up")
        return self
