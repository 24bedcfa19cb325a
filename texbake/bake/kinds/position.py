"""The position map: surface positions in object or world space, bounds-normalized in integer files."""

from __future__ import annotations

from typing import Literal

import numpy as np

from texbake.bake.maps import (
    BakeContext,
    Outputs,
    map_type,
    scale_offset,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput
from texbake.domains import Domain
from texbake.io.meshes import Mesh, to_object


class PositionMap(MapOutput):
    """Surface position (a data map). Integer files hold it normalized to the mesh's bounding box."""

    type: Literal["position"]
    """Map type."""

    space: Literal["object", "world"] = "object"
    """`object`: the file's coordinates; `world`: after the mesh's `transform`."""

    def domain(self) -> Domain:
        return Domain.SIGNED

    def layer_name(self) -> str:
        return "P"  # Houdini's and Nuke's name of the layer

    def channels(self) -> int:
        return 3

    def self_describing(self) -> bool:
        return False  # the mesh's bounds decode it: `texbake:scale` / `texbake:offset`


@map_type("position", PositionMap, is_color=False, integer_encoding=lambda v, spec, ctx: _encode_position(v, spec, ctx))
def bake_position(surface: Surface, ctx: BakeContext, spec: PositionMap) -> Outputs:
    """Position, object or world space; (N, 3)."""
    if spec.space == "world":
        return {"output": surface.position}
    return {"output": to_object(ctx.mesh, surface.position)[0].astype(np.float32)}  # type: ignore[union-attr]  # to_object returns arrays for arrays given


def _encode_position(values: np.ndarray, spec: PositionMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """Positions normalized to the mesh's bounding box (also recorded as `texbake:bounds`)."""
    lo, hi = position_bounds(ctx.mesh, spec)
    extent = np.where(hi > lo, hi - lo, 1.0)
    bounds = {"texbake:bounds": " ".join(f"{x:.9g}" for x in (*lo, *hi))}
    return ((values - lo) / extent).astype(np.float32), {**bounds, **scale_offset(extent, lo)}


def position_bounds(mesh: Mesh, spec: PositionMap) -> np.ndarray:
    """(2, 3) bounds integer position maps are normalized to: the mesh's, in the map's space."""
    if spec.space == "world":
        return mesh.bounds
    p = mesh.file_positions
    return np.stack([p.min(axis=0), p.max(axis=0)])
