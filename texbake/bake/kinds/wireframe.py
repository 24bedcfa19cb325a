"""The wireframe map: the layout's triangle edges as anti-aliased lines."""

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
from texbake.config.maps import MapOutput


class WireframeMap(MapOutput):
    """The layout's triangle edges as lines (a data map: 1 on an edge, 0 inside)."""

    type: Literal["wireframe"]
    """Map type."""

    width: float = Field(default=1.0, gt=0)
    """Line width in texels (anti-aliased over one texel)."""


@map_type("wireframe", WireframeMap, is_color=False)
def bake_wireframe(surface: Surface, ctx: BakeContext, spec: WireframeMap) -> Outputs:
    """(N, 1): 1 within `width` texels of the texel's triangle's edges (in the layout), fading over a texel."""
    from texbake.texel_cover import pixel_coordinates

    assert ctx.layout is not None
    xy = pixel_coordinates(ctx.layout.uv, surface.width, surface.height)[ctx.layout.faces]  # (F, 3, 2)
    e = np.stack([xy[:, 2] - xy[:, 1], xy[:, 0] - xy[:, 2], xy[:, 1] - xy[:, 0]], axis=1)  # edge opposite corner k
    length = np.linalg.norm(e, axis=2)  # (F, 3)
    twice_area = np.abs(e[:, 1, 0] * e[:, 2, 1] - e[:, 1, 1] * e[:, 2, 0])  # (F,)
    # Distance to the edge opposite corner k: bary_k times that corner's height over the edge.
    height = twice_area[:, None] / np.maximum(length, 1e-30)
    d = (surface.bary * height[surface.face]).min(axis=1)
    w = spec.width / 2
    return {"output": np.clip(w + 0.5 - d, 0.0, 1.0).astype(np.float32)[:, None]}
