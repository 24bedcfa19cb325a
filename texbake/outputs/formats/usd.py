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
    UsdMesh,
    UsdTexture,
    Vec4,
    write_usd,
    write_usdz,
)
from texbake.outputs.meshes import Material, MeshGeometry, SlotFile, mesh_format


@mesh_format("usd", suffix="usda")
def _usda(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """A text USD stage: the mesh bound to a UsdPreviewSurface reading the map files beside it."""
    write_usd(outputs.path(final), usd_mesh(g, material, final.parent, False, second_uv_set))


@mesh_format("usdc")
def _usdc(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """A binary (crate) USD stage, as `usd`."""
    write_usd(outputs.path(final), usd_mesh(g, material, final.parent, False, second_uv_set))


@mesh_format("usdz")
def _usdz(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """A USDZ package (AR Quick Look, Reality Composer): the stage and the PNG/JPEG/EXR maps it reads."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="texbake-usdz-") as scratch:
        layer = Path(scratch) / f"{final.stem}.usdc"
        textures = write_usd(layer, usd_mesh(g, material, final.parent, True, second_uv_set))
        write_usdz(outputs.path(final), layer, layer.name, textures)


def usd_mesh(g: MeshGeometry, material: Material, folder: Path, packaged: bool, second_uv_set: bool) -> UsdMesh:
    """The stage's content: the geometry and, per slot, the first map file USD reads (`packaged`: one a
    USDZ may hold, named inside the package by its file name)."""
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

    def first(slot: str) -> SlotFile | None:
        return next((f for f in material.slot_files.get(slot, ()) if usable(f)), None)

    inputs: list[UsdInput] = []
    constants: dict[str, float | int] = {}
    if (base := first("base_color")) is not None:
        node = texture(base)
        inputs.append(UsdInput("diffuseColor", node, "rgb"))
        if material.alpha is not None and base.channels == 4:
            inputs.append(UsdInput("opacity", node, "a"))
            if material.alpha[0] == "mask":
                constants["opacityThreshold"] = float(material.alpha[1])
    if (normal := first("normal")) is not None:
        # Shader normals are +Y up in [-1, 1]: n * 0.5 + 0.5 files scale by 2 and bias by -1, DirectX's green flipped.
        flip = -1.0 if normal.convention == "directx" else 1.0
        encoded = normal.normal_encoded
        scale: Vec4 | None = (2.0, 2.0 * flip, 2.0, 1.0) if encoded else (1.0, flip, 1.0, 1.0)
        bias: Vec4 | None = (-1.0, -flip, -1.0, 0.0) if encoded else (0.0, 0.0, 0.0, 0.0)
        if not encoded and flip > 0:
            scale = bias = None  # raw +Y up normals are read as they are
        inputs.append(UsdInput("normal", texture(normal, scale, bias), "rgb"))
    if (emissive := first("emissive")) is not None:
        inputs.append(UsdInput("emissiveColor", texture(emissive), "rgb"))
    if (occlusion := first("occlusion")) is not None:
        inputs.append(UsdInput("occlusion", texture(occlusion), "r"))
    taken = {i.name for i in inputs}
    for pack in (f for f in material.slot_files.get("pack", ()) if usable(f)):
        # A pack's channels by role: smoothness is read as roughness = 1 - smoothness (its channel's scale -1, bias 1).
        roles = dict(zip("rgba", pack.roles))
        fills = {"roughness" if role == "smoothness" else role for role in roles.values()}
        if not fills & {"occlusion", "roughness", "metallic"} - taken:
            continue  # nothing the surface still lacks
        k = [-1.0 if roles.get(c) == "smoothness" else 1.0 for c in "rgba"]
        o = [1.0 if roles.get(c) == "smoothness" else 0.0 for c in "rgba"]
        smooth = "smoothness" in roles.values()
        node = texture(pack, (k[0], k[1], k[2], k[3]), (o[0], o[1], o[2], o[3])) if smooth else texture(pack)
        for channel, role in roles.items():
            name = "roughness" if role == "smoothness" else role
            if name in ("occlusion", "roughness", "metallic") and name not in taken:
                inputs.append(UsdInput(name, node, channel))
                taken.add(name)
    own = g.own_uv if second_uv_set else None
    return UsdMesh(replace(g, own_uv=own), material.tangents, inputs, constants)


def usd_colorspace(colorspace: str | None) -> tuple[str, str | None]:
    """UsdUVTexture's `sourceColorSpace` for a file in OCIO space `colorspace`, and the asset's `colorSpace`
    for one USD cannot name that way: sRGB-encoded files are `sRGB`; data and scene-linear Rec.709 (what
    UsdPreviewSurface computes in) are `raw`."""
    if colorspace == SRGB:
        return "sRGB", None
    if colorspace in (None, DATA, LINEAR):
        return "raw", None
    return "raw", colorspace
