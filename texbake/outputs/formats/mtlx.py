"""MaterialX: the output mesh's material as a `.mtlx` document (a gltf_pbr surface reading the map files
beside it: texbake.io.mtlx), for MaterialX-native renderers and look-dev tools."""

from __future__ import annotations

import os
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.io.color import DATA
from texbake.io.mtlx import MtlxInput, write_mtlx
from texbake.io.usd import USD_RENDERER_EXTENSIONS
from texbake.outputs.meshes import Material, MeshGeometry, SlotFile, mesh_format


@mesh_format("mtlx")
def _mtlx(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """A MaterialX document with the mesh's material (the mesh itself goes in the other formats)."""

    def usable(f: SlotFile) -> bool:
        # MaterialX's image node reads what OIIO reads (and <UDIM> sets); not GPU containers.
        return f.path.suffix.lower() in USD_RENDERER_EXTENSIONS and "<UVTILE>" not in f.path.name

    surface, constants = material.surface(usable)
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
    write_mtlx(outputs.path(final), f"M_{g.name}", inputs, constants)
