"""The proximity map: how near other surfaces are above each texel (xNormal's proximity map)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.bake.maps import (
    BakeContext,
    Outputs,
    map_type,
)
from texbake.bake.surface import Surface
from texbake.config.base import Seed
from texbake.config.maps import MapOutput


class ProximityMap(MapOutput):
    """Proximity (a data map, one channel): how near other surfaces are, seen from the surface.

    1 - t_min / max_distance, where t_min is the nearest hit of cosine-weighted rays over the outer
    hemisphere (clamped to [0, 1]; 0 where nothing is within reach). Under a parallel plane at
    distance d it is 1 - d / max_distance.
    """

    type: Literal["proximity"]
    """Map type."""

    samples: int = Field(default=32, ge=1, le=4096)
    """Rays per texel."""

    max_distance: float | None = Field(default=None, gt=0)
    """Distance that maps to 0; default: the scene diagonal / 4."""

    seed: Seed = 0
    """Seed of the sample pattern."""


@map_type("proximity", ProximityMap, is_color=False, needs_rays=True)
def bake_proximity(surface: Surface, ctx: BakeContext, spec: ProximityMap) -> Outputs:
    """(N, 1): 1 - (nearest hit of cosine-weighted outward rays) / max_distance, in [0, 1]."""
    from texbake.bake.ao import hit_distances

    assert ctx.scene is not None and ctx.face_normals is not None
    reach = float(spec.max_distance or ctx.scene.diagonal / 4)
    nearest = hit_distances(
        surface, ctx.scene, ctx.face_normals, spec.samples, spec.seed, reach, inward=False, reduce="min"
    )
    return {"output": (1.0 - nearest / reach).astype(np.float32)[:, None]}
