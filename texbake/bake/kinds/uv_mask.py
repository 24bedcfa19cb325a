"""The UV mask: which texels a projector's layout maps."""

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


class UVMaskMap(MapOutput):
    """1 where a texel's face is mapped by the layout (a projector: facing it, inside its frustum), else 0."""

    type: Literal["uv_mask"]
    """Map type."""


@map_type("uv_mask", UVMaskMap, is_color=False)
def bake_uv_mask(surface: Surface, ctx: BakeContext, spec: UVMaskMap) -> Outputs:
    """(N, 1): 1 where the texel's face is valid in the layout."""
    face_valid = getattr(ctx.layout, "face_valid", None)
    valid = np.ones(len(surface), bool) if face_valid is None else face_valid[surface.face]
    return {"output": valid.astype(np.float32)[:, None]}
