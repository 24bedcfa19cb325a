"""Binary glTF: the mesh in the bake layout with its material's maps embedded."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.outputs.meshes import Material, MeshGeometry, mesh_format


@mesh_format("glb")
def _glb(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """Binary glTF embedding the material's maps; with a normal map, its MikkTSpace frames as TANGENT
    (three.js and others do not compute them). `second_uv_set`: the mesh's own UVs stay TEXCOORD_0 and
    the bake layout is TEXCOORD_1."""
    from texbake.io.meshes import write_glb

    own = g.own_uv if second_uv_set else None
    write_glb(
        outputs.path(final),
        g.positions,
        g.faces,
        g.uv if own is None else own,
        g.normals,
        material.base_color,
        uv1=None if own is None else g.uv,
        normal_rgb8=material.normal,
        tangents=material.tangents,
        alpha_cutoff=material.alpha[1] if material.alpha and material.alpha[0] == "mask" else None,
        maps=replace(material.maps, blend=bool(material.alpha and material.alpha[0] == "blend")),
    )
