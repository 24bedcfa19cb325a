"""OBJ + MTL: the mesh in the bake layout, its MTL naming the maps OBJ viewers read."""

from __future__ import annotations

import os
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.outputs.meshes import Material, MeshGeometry, mesh_format


@mesh_format("obj", companions=lambda has_material: ("mtl",) if has_material else ())
def _obj(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """OBJ + MTL referencing the base-color map (OBJ holds one UV set: the bake's)."""
    from texbake.io.meshes import write_obj

    albedo = material.base_color_path
    texture = os.path.relpath(albedo, final.parent) if albedo else None
    mtl = files.get("mtl", final.with_suffix(".mtl"))
    # MTL's statements for the other maps: the tangent-space normals (`map_Bump -bm 1` or `norm`, as
    # `bake.obj_normal_map` says), `map_Ke` (emission), `map_d` (the base color's alpha, a cut-out).
    normal = "map_Bump -bm 1" if material.obj_normal_map == "map_Bump" else "norm"
    extra = {
        normal: material.files.get("normal"),
        "map_Ke": material.files.get("emissive"),
        "map_d": albedo if material.alpha else None,
    }
    mtl_maps = {k: os.path.relpath(v, final.parent) for k, v in extra.items() if v is not None}
    has_mtl = texture is not None or bool(mtl_maps)
    write_obj(
        outputs.path(final),
        g.positions,
        g.faces,
        g.uv,
        g.normals,
        texture,
        mtl_name=mtl.name,
        mtl_path=outputs.path(mtl) if has_mtl else None,
        mtl_maps=mtl_maps,
    )
