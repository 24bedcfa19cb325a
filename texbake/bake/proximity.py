"""The proximity map: how near other surfaces are above each texel (xNormal's proximity map)."""

from __future__ import annotations

import numpy as np

from texbake.bake.maps import BakeContext, Outputs, map_type
from texbake.bake.surface import Surface
from texbake.config.schema import ProximityMap


@map_type("proximity", is_color=False, needs_rays=True)
def bake_proximity(surface: Surface, ctx: BakeContext, spec: ProximityMap) -> Outputs:
    """(N, 1): 1 - (nearest hit of cosine-weighted outward rays) / max_distance, in [0, 1]."""
    from texbake.bake.ao import hit_distances

    assert ctx.scene is not None and ctx.face_normals is not None
    reach = float(spec.max_distance or ctx.scene.diagonal / 4)
    nearest = hit_distances(surface, ctx.scene, ctx.face_normals, spec.samples, spec.seed, reach, inward=False,
                            reduce="min")  # fmt: skip
    return {"output": (1.0 - nearest / reach).astype(np.float32)[:, None]}
