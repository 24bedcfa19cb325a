"""The curvature map: mean curvature of the low mesh, or of the high mesh at the matched points."""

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
    scale_offset,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput, Transfer
from texbake.domains import Domain


class CurvatureMap(MapOutput, Transfer):
    """Mean curvature from the mesh (a data map): convex > 0, concave < 0, in 1 / mesh units; with `source`,
    the high mesh's at the matched points.

    Float files hold the curvature; integer files 0.5 + 0.5 * clamp(curvature * scale), so 0.5 is flat.
    """

    type: Literal["curvature"]
    """Map type."""

    scale: float | None = Field(default=None, gt=0)
    """Length that maps curvature 1/scale to white in integer files; default: 1/20 of the mesh's diagonal."""

    def domain(self) -> Domain:
        return Domain.SIGNED


@map_type(
    "curvature",
    CurvatureMap,
    is_color=False,
    extras=TRANSFER_EXTRAS,
    integer_encoding=lambda v, spec, ctx: _encode_curvature(v, spec, ctx),
)
def bake_curvature(surface: Surface, ctx: BakeContext, spec: CurvatureMap) -> Outputs:
    """(N, 1) mean curvature at each texel (vertex estimates interpolated), 1 / mesh units."""
    from texbake.bake.curvature import vertex_curvature

    return at_vertices(lambda mesh: vertex_curvature(mesh)[:, None], surface, ctx, spec)


def _encode_curvature(values: np.ndarray, spec: CurvatureMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """0.5 + 0.5 * clamp(curvature * scale): 0.5 is flat (curvature beyond 1/scale is clipped)."""
    scale = spec.scale or float(np.linalg.norm(np.ptp(ctx.mesh.positions, axis=0))) / 20
    stored = (0.5 + 0.5 * np.clip(values * scale, -1.0, 1.0)).astype(np.float32)
    return stored, scale_offset(np.array([2.0 / scale]), np.array([-1.0 / scale]))
