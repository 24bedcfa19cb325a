"""USD stages of an output mesh (Pixar's usd-core): a UsdGeomMesh with its UVs, normals and tangent frames,
bound to a UsdPreviewSurface material whose UsdUVTexture nodes read the baked maps.

Conventions (https://openusd.org/release/spec_usdpreviewsurface.html): the texture coordinates are the
`st` primvar (v up, as OBJ and the bake layout), read through a UsdPrimvarReader_float2; a texture's
`sourceColorSpace` is `sRGB` for sRGB-encoded files and `raw` for data and scene-linear ones (a file
in another OCIO space is `raw` with that space as the asset's `colorSpace`); tangent-space normals
are +Y up in [-1, 1], so a file holding n * 0.5 + 0.5 is read with scale (2, 2, 2, 1) and bias
(-1, -1, -1, 0) (usdchecker's NormalMapTextureValidator). The stage is Y up in meters, as glTF.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from texbake.errors import JobError
from texbake.io.meshes import MeshGeometry

USD_IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".exr")
"""Texture files every USD consumer reads, and the only ones a USDZ package may hold (usdchecker's
FileExtensionValidator); Storm, Karma, Arnold and RenderMan read more (TIFF, TX) through OIIO."""

USD_RENDERER_EXTENSIONS = (*USD_IMAGE_EXTENSIONS, ".tif", ".tiff", ".tx", ".tga", ".hdr")
"""Texture files a .usda/.usdc stage may name: what USD renderers read (HioImage, OIIO)."""

USD_EXTRA = 'USD output needs Pixar\'s usd-core: pip install "texbake[usd]"'

USD_FORMATS = ("usd", "usdc", "usdz")
"""`bake.mesh_formats` entries that write USD (texbake.outputs.meshes): a .usda text stage, a .usdc
binary crate, a .usdz package."""


Vec4 = tuple[float, float, float, float]


@dataclass(frozen=True)
class UsdTexture:
    """One UsdUVTexture node: a file and how its values are read.

    Attributes
    ----------
    file : str
        The asset path as written in the stage (relative to the stage, `/` separated).
    source : Path
        Where the file's bytes are now (a USDZ package copies them in).
    colorspace : str
        `sRGB` or `raw`.
    scale, bias : (4,) tuple of float or None
        texel * scale + bias: what the shader sees (normals: (2, 2, 2, 1), (-1, -1, -1, 0)).
    ocio : str or None
        The OCIO space of a `raw` file that is neither data nor the working space (its `colorSpace`).
    """

    file: str
    source: Path
    colorspace: str
    scale: Vec4 | None = None
    bias: Vec4 | None = None
    ocio: str | None = None


@dataclass(frozen=True)
class UsdInput:
    """A UsdPreviewSurface input fed by an output of a texture (`rgb`, `r`, `g`, `b`, `a`)."""

    name: str
    texture: UsdTexture
    output: str


@dataclass(frozen=True)
class UsdMaterial:
    """A UsdPreviewSurface material of a stage, bound to some faces.

    Attributes
    ----------
    name : str or None
        Its name (a GeomSubset of its faces is bound to it); None: the mesh's one material, `NAME_mat`.
    faces : (K,) int or None
        The faces it is bound to; None: all.
    inputs : list of UsdInput
    constants : dict
        UsdPreviewSurface inputs set to a value (`opacityThreshold`, `useSpecularWorkflow`).
    """

    name: str | None
    faces: np.ndarray | None
    inputs: Sequence[UsdInput]
    constants: dict[str, float | int]


@dataclass(frozen=True)
class UsdMesh:
    """What a stage holds: the mesh in the file's coordinates and its materials.

    Attributes
    ----------
    geometry : MeshGeometry
        The mesh in the file's coordinates, the bake layout (v up) as `st`, its own UVs as `st1` when
        given; its name, made a valid identifier, names the default prim.
    tangents : (F, 3, 4) float or None
        MikkTSpace frames per face corner (w: bitangent sign), as the normal map was baked with: the
        faceVarying `tangents` and `binormals` primvars the UsdPreviewSurface spec's example names.
    materials : list of UsdMaterial
        One bound to the whole mesh, or one per texture set, each bound to a GeomSubset of its faces.
    """

    geometry: MeshGeometry
    tangents: np.ndarray | None
    materials: Sequence[UsdMaterial]


def usd_available() -> bool:
    """True when Pixar's usd-core (`pxr`, the `usd` extra) is installed."""
    import importlib.util

    return importlib.util.find_spec("pxr") is not None


def identifier(name: str) -> str:
    """`name` as a USD prim name: letters, digits and `_`, not starting with a digit."""
    from pxr import Tf

    return str(Tf.MakeValidIdentifier(name))


# UsdPreviewSurface inputs' value types (Sdr's node definition).
_INPUT_TYPES = {
    "diffuseColor": "Color3f",
    "emissiveColor": "Color3f",
    "normal": "Normal3f",
    "occlusion": "Float",
    "roughness": "Float",
    "metallic": "Float",
    "opacity": "Float",
    "opacityThreshold": "Float",
    "useSpecularWorkflow": "Int",
}


def write_usd(path: Path, mesh: UsdMesh) -> list[UsdTexture]:
    """Write `mesh` as a USD stage at `path` (.usda text, .usdc crate); returns the textures it names."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

    g = mesh.geometry
    name = identifier(g.name)
    stage = Usd.Stage.CreateNew(str(path))
    if stage is None:
        raise JobError(f"{path.name}: USD could not create the stage")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, f"/{name}")
    stage.SetDefaultPrim(root.GetPrim())
    Usd.ModelAPI(root.GetPrim()).SetKind("component")

    # The mesh: triangles, vertex normals, the bake layout as `st`, the frames per face corner.
    geom = UsdGeom.Mesh.Define(stage, f"/{name}/geom")
    geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    geom.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(g.positions, np.float32)))
    geom.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(g.faces), 3, np.int32)))
    geom.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.ascontiguousarray(g.faces, np.int32).reshape(-1)))
    geom.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(g.normals, np.float32)))
    geom.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    lo, hi = g.positions.min(axis=0), g.positions.max(axis=0)
    geom.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
    primvars = UsdGeom.PrimvarsAPI(geom)
    _uv_set(primvars, "st", g.uv)
    if g.own_uv is not None:
        _uv_set(primvars, "st1", g.own_uv)
    if mesh.tangents is not None:
        corner_normals = g.normals[g.faces].reshape(-1, 3)
        tangent = mesh.tangents.reshape(-1, 4)
        binormal = np.cross(corner_normals, tangent[:, :3]) * tangent[:, 3:]
        for primvar, values in (("tangents", tangent[:, :3]), ("binormals", binormal)):
            pv = primvars.CreatePrimvar(primvar, Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying)
            pv.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(values, np.float32)))

    # The materials: the mesh's one, or one per texture set bound to a GeomSubset (family materialBind).
    textures: list[UsdTexture] = []
    binding = UsdShade.MaterialBindingAPI.Apply(geom.GetPrim())
    for item in mesh.materials:
        if item.name is None:
            material, found = _material(stage, f"/{name}/materials/{name}_mat", item)
            binding.Bind(material)
        else:
            material, found = _material(stage, f"/{name}/materials/{identifier(item.name)}", item)
            assert item.faces is not None
            indices = Vt.IntArray.FromNumpy(np.ascontiguousarray(item.faces, np.int32))
            subset = binding.CreateMaterialBindSubset(identifier(item.name), indices, UsdGeom.Tokens.face)
            UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)
        textures += found
    if any(item.name is not None for item in mesh.materials):
        binding.SetMaterialBindSubsetsFamilyType(UsdGeom.Tokens.partition)
    stage.GetRootLayer().Save()
    return textures


def _material(stage: Any, path: str, item: UsdMaterial) -> tuple[Any, list[UsdTexture]]:
    """A UsdPreviewSurface material at `path`: a reader of `st`, a UsdUVTexture per file; and its textures."""
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{material.GetPath()}/surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    reader = UsdShade.Shader.Define(stage, f"{material.GetPath()}/st_reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    st = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    for key, value in item.constants.items():
        surface.CreateInput(key, getattr(Sdf.ValueTypeNames, _INPUT_TYPES[key])).Set(value)
    nodes: dict[UsdTexture, Any] = {}
    for each in item.inputs:
        node = nodes.get(each.texture)
        if node is None:
            # Named by its file (a second reading of one file, with another scale or bias, numbered).
            node_name = identifier(Path(each.texture.file).stem)
            taken = {n.GetPrim().GetName() for n in nodes.values()}
            node_name = node_name if node_name not in taken else f"{node_name}_{len(nodes)}"
            node = nodes[each.texture] = _texture(stage, f"{material.GetPath()}/{node_name}", each.texture, st)
        channels = Sdf.ValueTypeNames.Float3 if each.output == "rgb" else Sdf.ValueTypeNames.Float
        source = node.CreateOutput(each.output, channels)
        surface.CreateInput(each.name, getattr(Sdf.ValueTypeNames, _INPUT_TYPES[each.name])).ConnectToSource(source)
    return material, list(nodes)


def _uv_set(primvars: Any, name: str, uv: np.ndarray) -> None:
    """A vertex-interpolated texCoord2f primvar."""
    from pxr import Sdf, UsdGeom, Vt

    pv = primvars.CreatePrimvar(name, Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    pv.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(uv, np.float32)))


def _texture(stage: Any, path: str, texture: UsdTexture, st: Any) -> Any:
    """A UsdUVTexture node reading `texture` at the `st` reader's coordinates (repeat wrap, as glTF's default)."""
    from pxr import Gf, Sdf, UsdShade

    node = UsdShade.Shader.Define(stage, path)
    node.CreateIdAttr("UsdUVTexture")
    file = node.CreateInput("file", Sdf.ValueTypeNames.Asset)
    file.Set(Sdf.AssetPath(texture.file))
    if texture.ocio is not None:
        file.GetAttr().SetColorSpace(texture.ocio)
    node.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(texture.colorspace)
    node.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
    for wrap in ("wrapS", "wrapT"):
        node.CreateInput(wrap, Sdf.ValueTypeNames.Token).Set("repeat")
    if texture.scale is not None:
        node.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*texture.scale))
    if texture.bias is not None:
        node.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*texture.bias))
    return node


def write_usdz(package: Path, layer: Path, name: str, textures: list[UsdTexture]) -> None:
    """A USDZ package at `package`: the stage's layer first (as `name`), then each texture under its asset
    path, stored uncompressed and 64-byte aligned (Sdf's zip writer, as usdzip writes them)."""
    import os
    import shutil
    import tempfile

    from pxr import Sdf

    # The zip entries carry their files' modification times (local time): copies dated 1980-01-01 (zip's
    # first day) keep the package's bytes the same from run to run in a time zone.
    with tempfile.TemporaryDirectory(prefix="texbake-usdz-") as scratch:
        writer = Sdf.ZipFileWriter.CreateNew(str(package))
        for i, (source, inside) in enumerate([(layer, name), *((t.source, t.file) for t in textures)]):
            copy = Path(scratch) / f"{i}{source.suffix}"
            shutil.copyfile(source, copy)
            os.utime(copy, (_ZIP_EPOCH, _ZIP_EPOCH))
            writer.AddFile(str(copy), inside)
        writer.Save()


_ZIP_EPOCH = 315532800 + 12 * 3600
"""1980-01-01 12:00 UTC: a time zip can hold in every time zone."""


def checker_report(path: Path) -> list[tuple[str, str]]:
    """What usdchecker reports for the stage or package at `path`: (`error` or `warning`, message) per
    finding, from every validator OpenUSD registers but the root-package-only one (usdchecker's default)."""
    from pxr import Usd, UsdValidation

    registry = UsdValidation.ValidationRegistry()
    validators = [
        v
        for v in registry.GetOrLoadAllValidators()
        if v.GetMetadata().name != "usdUtilsValidators:RootPackageValidator"
    ]
    stage = Usd.Stage.Open(str(path))
    found = UsdValidation.ValidationContext(validators).Validate(stage)
    kinds = {UsdValidation.ValidationErrorType.Error: "error", UsdValidation.ValidationErrorType.Warn: "warning"}
    return [(kinds[e.GetType()], e.GetErrorAsString()) for e in found if e.GetType() in kinds]
