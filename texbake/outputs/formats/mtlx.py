"""MaterialX: the output mesh's material as a `.mtlx` document (a gltf_pbr surface reading the map files
beside it: texbake.io.mtlx), for MaterialX-native renderers and look-dev tools."""

from __future__ import annotations

import os
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.io.color import DATA
from texbake.io.mtlx import MtlxInput, MtlxMaterial, write_mtlx
from texbake.io.usd import USD_RENDERER_EXTENSIONS
from texbake.outputs.meshes import MeshGeometry, SlotFile, TextureSet, mesh_format


@mesh_format("mtlx")
def _mtlx(
    final: Path,
    files: dict[str, Path],
    g: MeshGeometry,
    sets: list[TextureSet],
    outputs: OutputSet,
    second_uv_set: bool,
) -> None:
    """A MaterialX document with the mesh's material, one per texture set (`M_MESH`, `M_MESH_SET`); the mesh
    itself goes in the other formats."""

    def usable(f: SlotFile) -> bool:
        # MaterialX's image node reads what OIIO reads (and <UDIM> sets); not GPU containers.
        return f.path.suffix.lower() in USD_RENDERER_EXTENSIONS and "<UVTILE>" not in f.path.name

    materials = []
    for texture_set in sets:
        surface, constants = texture_set.material.surface(usable)
        inputs = [
            MtlxInput(
                i.name,
                Path(os.path.relpath(i.file.path, final.parent)).as_posix(),
                None if i.file.colorspace in (None, DATA) else i.file.colorspace,
                i.file.channels,
                i.output,
                i.scale,
                i.bias,
            )
            for i in surface
        ]
        name = f"M_{g.name}" if texture_set.name is None else f"M_{g.name}_{texture_set.name}"
        materials.append(MtlxMaterial(name, inputs, constants))
    write_mtlx(outputs.path(final), materials)
