"""UV layouts: the mesh's own UVs, a guarded xatlas unwrap, or a projection."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from texbake.io.meshes import Mesh
from texbake.registry import registrar
from texbake.uv.layout import UVLayout, existing_layout
from texbake.uv.projections import POINT_PROJECTIONS
from texbake.uv.unwrap import unwrap

# xatlas presets; explicit `charts` / `pack` keys override them key by key.
PRESETS: dict[str, dict[str, dict]] = {
    "texture": {"charts": {}, "pack": {}},
    "lightmap": {
        # Bigger charts (normal seams matter little for light), blocks for compression, room for filtering.
        "charts": {"normal_seam_weight": 1.0, "max_cost": 4.0},
        "pack": {"bilinear": True, "block_align": True},
    },
}


def xatlas_options(spec) -> dict:
    """{"charts": {...}, "pack": {...}} from a UVSpec: preset first, then the keys the user set."""
    base = PRESETS.get(spec.preset or "texture", PRESETS["texture"])
    charts = {**base["charts"], **(spec.charts.model_dump(exclude_unset=True) if spec.charts else {})}
    pack = {**base["pack"], **(spec.pack.model_dump(exclude_unset=True) if spec.pack else {})}
    return {"charts": charts, "pack": pack}


LayoutMaker = Callable[[Mesh, Any, int, Callable[[str], None] | None], UVLayout]
"""make(mesh, uv_spec, resolution, warn) -> UVLayout."""

UV_METHODS: dict[str, LayoutMaker] = {}
"""Every `uv.mode` by name."""


uv_method = registrar(UV_METHODS)
"""@uv_method(name): register the decorated function as the layout maker of `uv: {mode: name}`."""


def make_layout(mesh: Mesh, spec: Any, resolution: int, warn: Callable[[str], None] | None = None) -> UVLayout:
    """The layout a UVSpec asks for (resolution: texels along the map's longer side)."""
    return UV_METHODS[spec.mode](mesh, spec, resolution, warn)


@uv_method("existing")
def _existing(mesh: Mesh, spec: Any, resolution: int, warn: Callable[[str], None] | None) -> UVLayout:
    return existing_layout(mesh)


@uv_method("unwrap")
def _unwrap(mesh: Mesh, spec: Any, resolution: int, warn: Callable[[str], None] | None) -> UVLayout:
    layout = unwrap(mesh, resolution, spec.padding, spec.timeout, warn=warn, options=xatlas_options(spec))
    return _tiled(mesh, layout, spec, resolution)


@uv_method("box")
def _box(mesh: Mesh, spec: Any, resolution: int, warn: Callable[[str], None] | None) -> UVLayout:
    from texbake.uv import projections as P

    return _tiled(mesh, P.box(mesh, resolution, spec.padding, spec.timeout), spec, resolution)


def _tiled(mesh: Mesh, layout: UVLayout, spec: Any, resolution: int) -> UVLayout:
    """`layout`, or its charts over `uv.tiles` UDIM tiles."""
    if spec.tiles == 1:
        return layout
    from texbake.uv.unwrap import over_tiles

    return over_tiles(mesh, layout, spec.tiles, resolution, spec.padding, spec.timeout)


def _projection_method(name: str) -> LayoutMaker:
    """The layout maker of a projection of positions: its layout with the config's `uv.<name>` keys."""

    def make(mesh: Mesh, spec: Any, resolution: int, warn: Callable[[str], None] | None) -> UVLayout:
        return POINT_PROJECTIONS[name].layout(mesh, getattr(spec, name))

    return make


for _name in POINT_PROJECTIONS:
    UV_METHODS[_name] = _projection_method(_name)


__all__ = ["UV_METHODS", "UVLayout", "existing_layout", "make_layout", "unwrap", "uv_method", "xatlas_options"]
