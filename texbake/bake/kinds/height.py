"""The height map: signed distance from the low surface to a high mesh."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from texbake.bake.maps import (
    TRANSFER_EXTRAS,
    BakeContext,
    Outputs,
    map_type,
    scale_offset,
    transfer_match,
    with_miss,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput, Transfer
from texbake.domains import Domain


class HeightMap(MapOutput, Transfer):
    """Height (a data map): signed distance from the low surface to a high-poly mesh along the normal."""

    type: Literal["height"]
    """Map type."""

    range: float | None = Field(default=None, gt=0)
    """Heights from -range to +range (mesh units) map to 0..1 in integer and GPU files, 0.5 at the low
    surface (Substance's max frontal/rear distance); default: the map's own largest |height|, recorded
    in the file's `texbake:scale` / `texbake:offset` (so .dds/.ktx2 need `range`). Float files hold
    heights as they are."""

    def domain(self) -> Domain:
        return Domain.SIGNED

    def self_describing(self) -> bool:
        return self.range is not None

    def source_need(self) -> str | None:
        return "a 'source' mesh"


@map_type(
    "height",
    HeightMap,
    is_color=False,
    extras=TRANSFER_EXTRAS,
    integer_encoding=lambda v, spec, ctx: _encode_height(v, spec, ctx),
)
def bake_height(surface: Surface, ctx: BakeContext, spec: HeightMap) -> Outputs:
    """(N, 1): signed distance from the low surface to the high one (+ outside), mesh units."""
    m = transfer_match(surface, ctx, spec)
    return with_miss({"output": m.height.astype(np.float32)[:, None]}, spec, m)


def _encode_height(values: np.ndarray, spec: HeightMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """0.5 + 0.5 * height / range: 0.5 at the low surface; range is the spec's, else the largest |height|."""
    reach = spec.range or float(np.abs(values).max(initial=0.0)) or 1.0
    stored = (0.5 + 0.5 * np.clip(values / reach, -1.0, 1.0)).astype(np.float32)
    return stored, scale_offset(np.array([2.0 * reach]), np.array([-reach]))
