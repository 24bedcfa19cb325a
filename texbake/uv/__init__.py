"""UV layouts: the mesh's own UVs, a guarded xatlas unwrap, or a projection."""

from __future__ import annotations

from collections.abc import Callable

from texbake.io.meshes import Mesh
from texbake.uv.layout import UVLayout, existing_layout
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


def make_layout(mesh: Mesh, spec, resolution: int, warn: Callable[[str], None] | None = None) -> UVLayout:
    """The layout a UVSpec asks for (resolution: texels along the map's longer side)."""
    from texbake.uv import projections as P

    mode = spec.mode
    if mode == "existing":
        return existing_layout(mesh)
    if mode == "unwrap":
        return unwrap(mesh, resolution, spec.padding, spec.timeout, warn=warn, options=xatlas_options(spec))
    if mode == "box":
        return P.box(mesh, resolution, spec.padding, spec.timeout)
    if mode == "planar":
        p = spec.planar
        return P.planar(mesh, p.origin, p.rotate, p.axes, p.scale, p.offset)
    if mode == "cylindrical":
        c = spec.cylindrical
        return P.cylindrical(mesh, c.axis, c.origin, c.height, c.alpha, c.offset)
    if mode == "spherical":
        return P.spherical(mesh, spec.spherical.center, spec.spherical.up)
    p = spec.projective
    return P.projective(mesh, p.position, p.target, p.up, p.fov, p.extent, p.aspect)


__all__ = ["UVLayout", "existing_layout", "make_layout", "unwrap", "xatlas_options"]
