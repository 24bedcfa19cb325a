"""OBJ + MTL: the mesh in the bake layout, its MTL naming the maps OBJ viewers read (a material per
texture set, `usemtl` on its faces)."""

from __future__ import annotations

import os
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.io.meshes import ObjMaterial, write_obj
from texbake.outputs.meshes import Material, MeshGeometry, TextureSet, mesh_format
from texbake.texture_sets import file_name


@mesh_format("obj", companions=lambda has_material: ("mtl",) if has_material else ())
def _obj(
    final: Path,
    files: dict[str, Path],
    g: MeshGeometry,
    sets: list[TextureSet],
    outputs: OutputSet,
    second_uv_set: bool,
) -> None:
    """OBJ + MTL referencing each set's base-color map (OBJ holds one UV set: the bake's)."""
    mtl = files.get("mtl", final.with_suffix(".mtl"))
    materials = [_material(s, final.parent, len(sets) > 1) for s in sets]
    has_mtl = len(materials) > 1 or materials[0].texture is not None or bool(materials[0].maps)
    write_obj(
        outputs.path(final),
        g.positions,
        g.faces,
        g.uv,
        g.normals,
        mtl_name=mtl.name,
        mtl_path=outputs.path(mtl) if has_mtl else None,
        materials=materials,
    )


def _material(texture_set: TextureSet, folder: Path, several: bool) -> ObjMaterial:
    """A set's MTL material (on its faces, when there are `several`): its base color (`map_Kd`), tangent-space
    normals (`map_Bump -bm 1` or `norm`, as `bake.obj_normal_map` says), emission (`map_Ke`) and the base
    color's alpha as a cut-out (`map_d`)."""
    material: Material = texture_set.material
    albedo = material.base_color_path
    normal = "map_Bump -bm 1" if material.obj_normal_map == "map_Bump" else "norm"
    extra = {
        normal: material.files.get("normal"),
        "map_Ke": material.files.get("emissive"),
        "map_d": albedo if material.alpha else None,
    }
    maps = {k: os.path.relpath(v, folder) for k, v in extra.items() if v is not None}
    texture = os.path.relpath(albedo, folder) if albedo else None
    if not several:
        return ObjMaterial(texture_set.material_name, None, texture, maps)
    # MTL names hold no spaces.
    return ObjMaterial(file_name(texture_set.material_name), texture_set.faces, texture, maps)
