"""The proximity map: how near other surfaces are above each texel (xNormal's proximity map)."""

from __future__ import annotations

import numpy as np

from texbake.bake.maps import BakeContext, Outputs, map_type
from texbake.bake.surface import Surface
from texbake.config.schema import ProximityMap


@map_type("proximity", is_color=False, needs_rays=True)
def bake_proximity(surface: Surface, ctx: BakeContext, spec: ProximityMap) -> Outputs:
    """(N, 1): 1 - (nearest hit of cosine-weighted outward rays) / max_distance, in [0, 1]."""
    from texbake.bake.ao import offset_normals
    from texbake.raytrace.sampling import base_pattern, hemisphere_rays

    assert ctx.scene is not None and ctx.face_normals is not None
    scene = ctx.scene
    reach = float(spec.max_distance or scene.diagonal / 4)
    outward = offset_normals(surface, ctx.face_normals)
    pattern = base_pattern(spec.samples, "sobol", spec.seed)
    out = np.empty(len(surface), np.float32)
    per_task = max(1, (1 << 17) // spec.samples)

    def task(start: int) -> None:
        stop = min(start + per_task, len(surface))
        n = (stop - start) * spec.samples
        origins, directions = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
        hemisphere_rays(surface.position[start:stop], surface.normal[start:stop], outward[start:stop],
                        surface.linear_index[start:stop], pattern, np.uint64(spec.seed), np.float32(scene.epsilon),
                        origins, directions)  # fmt: skip
        nearest = (
            np.minimum(scene.intersect_batch(origins, directions, reach), reach).reshape(-1, spec.samples).min(axis=1)
        )
        out[start:stop] = (1.0 - nearest / reach).astype(np.float32)

    scene.map(task, range(0, len(surface), per_task))
    return {"output": out[:, None]}
