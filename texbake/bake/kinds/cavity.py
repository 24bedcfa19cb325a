"""The cavity map: creases and pits up to a radius, darker the deeper."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.bake.maps import (
    TRANSFER_EXTRAS,
    BakeContext,
    Outputs,
    at_vertices,
    map_type,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput, Transfer
from texbake.io.meshes import Mesh


class CavityMap(MapOutput, Transfer):
    """Cavity (a data map, one channel): 1 on open surface, darker in creases and pits up to `radius` wide.

    Per vertex, d is how far it lies below the area-weighted mean of the surface within `radius`,
    along its normal; the map is 1 - clamp(contrast * d / radius, 0, 1). Convex and flat surface
    stay 1. Inside a sphere of radius R, d = radius^2 / (4 R). With `source`, from the high mesh.
    """

    type: Literal["cavity"]
    """Map type."""

    radius: float | None = Field(default=None, gt=0)
    """Scale of the cavities, in mesh units; default: 1/100 of the mesh's diagonal."""

    contrast: float = Field(default=4.0, gt=0)
    """Multiplies the depth before it is clamped."""


@map_type("cavity", CavityMap, is_color=False, background=1.0, extras=TRANSFER_EXTRAS)
def bake_cavity(surface: Surface, ctx: BakeContext, spec: CavityMap) -> Outputs:
    """(N, 1) cavity in [0, 1]: 1 open, darker in creases (see CavityMap)."""
    from texbake.bake.curvature import vertex_cavity

    def of(mesh: Mesh) -> np.ndarray:
        radius = spec.radius or float(np.linalg.norm(np.ptp(mesh.positions, axis=0))) / 100
        return vertex_cavity(mesh, radius, spec.contrast)[:, None]

    return at_vertices(of, surface, ctx, spec)
