"""The thickness map: mean distance of rays cast into the surface."""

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


class ThicknessMap(MapOutput):
    """Thickness (a data map): mean distance along rays cast into the surface, over max_distance."""

    type: Literal["thickness"]
    """Map type."""

    samples: int = Field(default=32, ge=1, le=4096)
    """Rays per texel, cosine-weighted around the inward normal."""

    max_distance: float | None = Field(default=None, gt=0)
    """Distance that maps to 1 (and what a ray that escapes counts as); default: the scene diagonal / 4."""

    seed: Seed = 0
    """Seed of the sample pattern."""


@map_type("thickness", ThicknessMap, is_color=False, needs_rays=True, warmup=({"samples": 4},))
def bake_thickness(surface: Surface, ctx: BakeContext, spec: ThicknessMap) -> Outputs:
    """(N, 1): mean hit distance of rays cast into the surface, over max_distance, in [0, 1]."""
    from texbake.bake.ao import hit_distances

    assert ctx.scene is not None and ctx.face_normals is not None
    reach = float(spec.max_distance or ctx.scene.diagonal / 4)
    t = hit_distances(surface, ctx.scene, ctx.face_normals, spec.samples, spec.seed, reach, inward=True, reduce="mean")
    return {"output": (t / reach).astype(np.float32)[:, None]}
