"""MaterialX documents of an output mesh's material (the `materialx` wheel, ASWF's own library): a
`gltf_pbr` surface shader and a `surfacematerial`, fed by `image` nodes that read the baked maps.

Conventions (MaterialX 1.39 specification and its standard library): texture coordinates are the
geometry's default `texcoord` (v up, as the bake layout and USD's `st`); an image's `colorspace` is
the file's OCIO space (`srgb_texture`, `lin_rec709`), data files have none; a tangent-space normal
map enters `normalmap` as n * 0.5 + 0.5 (its `in`), so a file holding raw or DirectX normals is
remapped first; a texel's `scale`/`bias` (roughness = 1 - smoothness) is a `multiply` and an `add`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from texbake.errors import JobError

MTLX_EXTRA = 'MaterialX output needs the materialx wheel: pip install "texbake[mtlx]"'

# gltf_pbr's inputs for UsdPreviewSurface's names.
_GLTF_PBR = {
    "diffuseColor": ("base_color", "color3"),
    "opacity": ("alpha", "float"),
    "normal": ("normal", "vector3"),
    "emissiveColor": ("emissive", "color3"),
    "occlusion": ("occlusion", "float"),
    "roughness": ("roughness", "float"),
    "metallic": ("metallic", "float"),
}
_CHANNEL = {"r": 0, "g": 1, "b": 2, "a": 3}


@dataclass(frozen=True)
class MtlxInput:
    """A gltf_pbr input fed by a channel of an image file (texel * scale + bias).

    Attributes
    ----------
    name : str
        UsdPreviewSurface's name (`diffuseColor`, `normal`, ...): texbake.outputs.meshes.SurfaceInput.
    file : str
        The file, relative to the document (`<UDIM>` kept).
    colorspace : str or None
        The file's OCIO space; None for data.
    channels : int
        Channels of the file.
    output : str
        `rgb`, `r`, `g`, `b` or `a`.
    scale, bias : (4,) tuple or None
    """

    name: str
    file: str
    colorspace: str | None
    channels: int
    output: str
    scale: tuple[float, float, float, float] | None = None
    bias: tuple[float, float, float, float] | None = None


def mtlx_available() -> bool:
    """True when the MaterialX Python package (the `mtlx` extra) is installed."""
    import importlib.util

    return importlib.util.find_spec("MaterialX") is not None


@dataclass(frozen=True)
class MtlxMaterial:
    """A material of a document: its name, the inputs its maps feed, its constant inputs."""

    name: str
    inputs: Sequence[MtlxInput]
    constants: dict[str, float]


def write_mtlx(path: Path, materials: Sequence[MtlxMaterial]) -> None:
    """Write `materials` as one MaterialX document at `path`; it must pass MaterialX's own validate()."""
    import MaterialX as mx

    doc = mx.createDocument()
    for material in materials:
        _add_material(doc, mx.createValidName(material.name), material.inputs, material.constants)
    library = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), library)
    doc.setDataLibrary(library)
    valid, message = doc.validate()
    if not valid:
        raise JobError(f"{path.name}: MaterialX finds the document invalid: {message.strip().splitlines()[0]}")
    mx.writeToXmlFile(doc, str(path))


def _add_material(doc: Any, name: str, inputs: Sequence[MtlxInput], constants: dict[str, float]) -> None:
    """Material `name`: a gltf_pbr surface (SR_name) fed by a node graph (NG_name) reading the maps."""
    graph = doc.addNodeGraph(f"NG_{name}")
    shader = doc.addNode("gltf_pbr", f"SR_{name}", "surfaceshader")
    images: dict[tuple[str, str], Any] = {}
    for item in inputs:
        target, kind = _GLTF_PBR[item.name]
        if item.name == "normal" and item.scale == _ENCODED[0] and item.bias == _ENCODED[1]:
            # A file of n * 0.5 + 0.5 (green up) is what `normalmap` takes: no remap.
            value = _normalmap(graph, _image(graph, images, replace(item, scale=None, bias=None), "vector3"))
        elif item.name == "normal":
            value = _normal(graph, _image(graph, images, item, "vector3"))
        else:
            value = _channel(graph, _image(graph, images, item, None), item, kind)
        out = graph.addOutput(f"{target}_out", kind)
        out.setConnectedNode(value)
        shader.addInput(target, kind).setConnectedOutput(out)
    if "opacityThreshold" in constants:
        shader.addInput("alpha_mode", "integer").setValue(1)  # glTF's MASK
        shader.addInput("alpha_cutoff", "float").setValue(float(constants["opacityThreshold"]))
    elif any(i.name == "opacity" for i in inputs):
        shader.addInput("alpha_mode", "integer").setValue(2)  # glTF's BLEND
    material = doc.addMaterialNode(name, shader)
    material.setName(name)


def _image(graph: Any, images: dict[tuple[str, str], Any], item: MtlxInput, kind: str | None) -> Any:
    """The graph's image node of a file (one per file and type), its values scaled and biased."""
    kind = kind or {1: "float", 2: "vector2", 3: "color3", 4: "color4"}[item.channels]
    if kind == "color3" and item.colorspace is None:
        kind = "vector3"  # data: no color space, no color type
    if kind == "color4" and item.colorspace is None:
        kind = "vector4"
    key = (item.file, kind)
    if key in images:
        node = images[key]
    else:
        import MaterialX as mx

        stem = mx.createValidName(Path(item.file).name.split(".")[0])
        taken = {n.getName() for n in images.values()}  # one file read as two types gets two nodes
        node = graph.addNode("image", stem if stem not in taken else f"{stem}_{kind}", kind)
        file = node.addInput("file", "filename")
        file.setValueString(item.file)
        if item.colorspace is not None:
            file.setColorSpace(item.colorspace)
        images[key] = node
    if item.scale is None:
        return node
    scaled_key = (item.file, f"{kind} {item.scale} {item.bias}")
    if scaled_key in images:
        return images[scaled_key]
    # texel * scale + bias, in the image's own type (vector3 for a normal map's xyz).
    width = {"float": 1, "vector2": 2, "vector3": 3, "color3": 3, "vector4": 4, "color4": 4}[kind]
    scale = ", ".join(f"{v:g}" for v in item.scale[:width])
    bias = ", ".join(f"{v:g}" for v in (item.bias or (0.0, 0.0, 0.0, 0.0))[:width])
    multiply = graph.addNode("multiply", f"{node.getName()}_scaled", kind)
    multiply.addInput("in1", kind).setConnectedNode(node)
    multiply.addInput("in2", kind).setValueString(scale)
    add = graph.addNode("add", f"{node.getName()}_biased", kind)
    add.addInput("in1", kind).setConnectedNode(multiply)
    add.addInput("in2", kind).setValueString(bias)
    images[scaled_key] = add
    return add


def _channel(graph: Any, node: Any, item: MtlxInput, kind: str) -> Any:
    """The input's channel of a node's output: the node for `rgb` (as `kind`), else an extract."""
    source = node.getType()
    if item.output == "rgb":
        if source in ("color4", "vector4"):
            convert = graph.addNode("convert", f"{node.getName()}_rgb", kind)
            convert.addInput("in", source).setConnectedNode(node)
            return convert
        if source != kind:
            convert = graph.addNode("convert", f"{node.getName()}_{kind}", kind)
            convert.addInput("in", source).setConnectedNode(node)
            return convert
        return node
    if source == "float":
        return node
    extract = graph.addNode("extract", f"{_GLTF_PBR[item.name][0]}_from_{item.output}", "float")
    extract.addInput("in", source).setConnectedNode(node)
    extract.addInput("index", "integer").setValue(_CHANNEL[item.output])
    return extract


def _normal(graph: Any, value: Any) -> Any:
    """Tangent-space normals in [-1, 1] (raw or DirectX files, remapped) into `normalmap`, which takes
    them as n * 0.5 + 0.5."""
    half = graph.addNode("multiply", "normal_encode_scale", "vector3")
    half.addInput("in1", "vector3").setConnectedNode(value)
    half.addInput("in2", "float").setValue(0.5)
    encoded = graph.addNode("add", "normal_encode_bias", "vector3")
    encoded.addInput("in1", "vector3").setConnectedNode(half)
    encoded.addInput("in2", "float").setValue(0.5)
    return _normalmap(graph, encoded)


def _normalmap(graph: Any, encoded: Any) -> Any:
    """MaterialX's tangent-space `normalmap` of n * 0.5 + 0.5 values: the world-space normal gltf_pbr takes."""
    mapped = graph.addNode("normalmap", "normal_map", "vector3")
    mapped.addInput("in", "vector3").setConnectedNode(encoded)
    return mapped


# The scale and bias of a file holding n * 0.5 + 0.5 (texbake.outputs.meshes.Material.surface).
_ENCODED = ((2.0, 2.0, 2.0, 1.0), (-1.0, -1.0, -1.0, 0.0))
