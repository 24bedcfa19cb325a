"""Binary glTF: the mesh in the bake layout with its material's maps embedded (one primitive and material
per texture set)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from texbake.io.atomic import OutputSet
from texbake.outputs.meshes import Material, MeshGeometry, TextureSet, mesh_format


@mesh_format("glb")
def _glb(
    final: Path,
    files: dict[str, Path],
    g: MeshGeometry,
    sets: list[TextureSet],
    outputs: OutputSet,
    second_uv_set: bool,
) -> None:
    """Binary glTF embedding each texture set's maps; with a normal map, its MikkTSpace frames as TANGENT
    (three.js and others do not compute them). `second_uv_set`: the mesh's own UVs stay TEXCOORD_0 and
    the bake layout is TEXCOORD_1. Several sets are one mesh of several primitives, a material each."""
    from texbake.io.meshes import merge_glb, write_file

    if len(sets) == 1 and sets[0].name is None:
        data = _primitive(final, g, sets[0].material, second_uv_set)
    else:
        parts = [_primitive(final, g, s.material, second_uv_set, s.faces) for s in sets]
        data = merge_glb(parts, [s.material_name for s in sets])
    write_file(outputs.path(final), data)


def _primitive(
    final: Path, g: MeshGeometry, material: Material, second_uv_set: bool, faces: np.ndarray | None = None
) -> bytes:
    """A GLB of the faces `faces` (K,) of `g` (None: all) with `material`."""
    from texbake.io.meshes import glb_bytes

    tangents = material.tangents
    if faces is not None:
        tangents = None if tangents is None else tangents[faces]
        g = g.subset(faces)
    own = g.own_uv if second_uv_set else None
    return glb_bytes(
        final,
        g.positions,
        g.faces,
        g.uv if own is None else own,
        g.normals,
        material.base_color,
        uv1=None if own is None else g.uv,
        normal_rgb8=material.normal,
        tangents=tangents,
        alpha_cutoff=material.alpha[1] if material.alpha and material.alpha[0] == "mask" else None,
        maps=replace(material.maps, blend=bool(material.alpha and material.alpha[0] == "blend")),
    )
