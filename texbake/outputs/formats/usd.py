"""USD: a stage with the mesh bound to a UsdPreviewSurface that reads the map files (texbake.io.usd):
`usd` writes .usda text, `usdc` a binary crate, `usdz` a package holding the stage and its maps."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from texbake.io.atomic import OutputSet
from texbake.io.color import DATA, LINEAR, SRGB
from texbake.io.usd import (
    USD_IMAGE_EXTENSIONS,
    USD_RENDERER_EXTENSIONS,
    UsdInput,
    UsdMaterial,
    UsdMesh,
    UsdTexture,
    Vec4,
    write_usd,
    write_usdz,
)
from texbake.outputs.meshes import MeshGeometry, SlotFile, TextureSet, mesh_format


@mesh_format("usd", suffix="usda")
def _stage(
    final: Path,
    files: dict[str, Path],
    g: MeshGeometry,
    sets: list[TextureSet],
    outputs: OutputSet,
    second_uv_set: bool,
) -> None:
    """A USD stage, text or binary (crate) by its suffix: the mesh bound to a UsdPreviewSurface per texture
    set reading the map files beside it."""
    write_usd(outputs.path(final), usd_mesh(g, sets, final.parent, False, second_uv_set))


mesh_format("usdc")(_stage)


@mesh_format("usdz")
def _usdz(
    final: Path,
    files: dict[str, Path],
    g: MeshGeometry,
    sets: list[TextureSet],
    outputs: OutputSet,
    second_uv_set: bool,
) -> None:
    """A USDZ package (AR Quick Look, Reality Composer): the stage and the PNG/JPEG/EXR maps it reads."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="texbake-usdz-") as scratch:
        layer = Path(scratch) / f"{final.stem}.usdc"
        textures = write_usd(layer, usd_mesh(g, sets, final.parent, True, second_uv_set))
        write_usdz(outputs.path(final), layer, layer.name, textures)


def usd_mesh(g: MeshGeometry, sets: list[TextureSet], folder: Path, packaged: bool, second_uv_set: bool) -> UsdMesh:
    """The stage's content: the geometry and a material per texture set reading, per slot, the first map
    file USD reads (`packaged`: one a USDZ may hold, named inside the package by its file name)."""
    readable = USD_IMAGE_EXTENSIONS if packaged else USD_RENDERER_EXTENSIONS
    names: dict[Path, str] = {}

    def texture(f: SlotFile, scale: Vec4 | None = None, bias: Vec4 | None = None) -> UsdTexture:
        if packaged:
            name = names.setdefault(
                f.path, f.path.name if f.path.name not in names.values() else f"{len(names)}_{f.path.name}"
            )
        else:
            name = Path(os.path.relpath(f.path, folder)).as_posix()
        colorspace, ocio = usd_colorspace(f.colorspace)
        return UsdTexture(name, f.written, colorspace, scale, bias, ocio)

    def usable(f: SlotFile) -> bool:
        # USD names a tile set with <UDIM> only: a <UVTILE> (u1_v1) set is not one it reads.
        return f.path.suffix.lower() in readable and "<UVTILE>" not in f.path.name

    materials = []
    for texture_set in sets:
        surface, constants = texture_set.material.surface(usable)
        # One UsdUVTexture per (file, scale, bias): an ORM's three inputs read one node.
        inputs = [UsdInput(i.name, texture(i.file, i.scale, i.bias), i.output) for i in surface]
        faces = None if texture_set.name is None else texture_set.faces
        materials.append(UsdMaterial(texture_set.name, faces, inputs, dict(constants)))
    own = g.own_uv if second_uv_set else None
    return UsdMesh(replace(g, own_uv=own), sets[0].material.tangents, materials)


def usd_colorspace(colorspace: str | None) -> tuple[str, str | None]:
    """UsdUVTexture's `sourceColorSpace` for a file in OCIO space `colorspace`, and the asset's `colorSpace`
    for one USD cannot name that way: sRGB-encoded files are `sRGB`; data and scene-linear Rec.709 (what
    UsdPreviewSurface computes in) are `raw`."""
    if colorspace == SRGB:
        return "sRGB", None
    if colorspace in (None, DATA, LINEAR):
        return "raw", None
    return "raw", colorspace
