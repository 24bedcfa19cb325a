"""The ID map: one flat color per mesh, UV chart, material or part."""

from __future__ import annotations

from typing import Literal

import numpy as np

from texbake.bake.maps import (
    BakeContext,
    Outputs,
    map_type,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput
from texbake.domains import Domain
from texbake.io.color import distinct_colors


class IDMap(MapOutput):
    """Distinct flat colors per mesh or per UV chart (a color map, for masking in texturing tools)."""

    type: Literal["id"]
    """Map type."""

    by: Literal["mesh", "chart", "material", "part"] = "mesh"
    """What gets its own color: each mesh of the job, UV chart, material (OBJ `usemtl`, glTF material),
    or part (OBJ object or group, glTF node)."""

    def domain(self) -> Domain:
        return Domain.ID

    def channels(self) -> int:
        return 3


@map_type("id", IDMap, is_color=True, mip_rule="nearest")
def bake_id(surface: Surface, ctx: BakeContext, spec: IDMap) -> Outputs:
    """(N, 3): one flat color per mesh (its index in the job), UV chart, material or part."""
    if spec.by == "chart":
        from texbake.uv.metrics import chart_labels

        assert ctx.layout is not None
        n, label = chart_labels(ctx.layout)
        return {"output": distinct_colors(n)[label[surface.face]]}
    if spec.by in ("material", "part"):
        labels = ctx.mesh.labels(spec.by)
        return {"output": distinct_colors(len(labels.names))[labels.face[surface.face]]}
    return {"output": np.repeat(distinct_colors(ctx.mesh_index + 1)[-1:], len(surface), axis=0)}
