"""The output mesh with its bake UVs, in every format of `bake.mesh_formats`: the material its maps and
packs fill, the geometry, and the table of formats (each one module of texbake.outputs.formats: OBJ + MTL,
GLB embedding the maps, USD reading the map files)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake import targets
from texbake.io.atomic import OutputSet
from texbake.io.color import SRGB, as_rgb, convert
from texbake.io.formats import obj_material_file
from texbake.io.meshes import GlbMaps, MeshGeometry
from texbake.io.usd import Vec4
from texbake.registry import registrar
from texbake.summary import MeshSummary, OutputInfo

if TYPE_CHECKING:
    from texbake.bake.maps import MapKind
    from texbake.outputs.encode import Coverage
    from texbake.outputs.maps import StoredMap


@dataclass(frozen=True)
class SlotFile:
    """A written map file that fills a material slot, and how its values decode.

    Attributes
    ----------
    path : Path
        Its final path.
    written : Path
        Where its bytes are now (the temporary file, or the cache's copy): what a package copies.
    colorspace : str or None
        The OCIO space of its values (texbake.io.color.DATA for data).
    pixel_type : str
    normal_encoded : bool
        Unit vectors stored as n * 0.5 + 0.5 (else raw, in a float file).
    convention : str or None
        A normal map's green axis: `opengl` (+Y up) or `directx`.
    channels : int
    roles : tuple of str
        A pack's role of each channel, R first (`occlusion`, `roughness`, `smoothness`, `metallic`...).
    """

    path: Path
    written: Path
    colorspace: str | None
    pixel_type: str
    normal_encoded: bool = False
    convention: str | None = None
    channels: int = 3
    roles: tuple[str, ...] = ()


@dataclass(frozen=True)
class SurfaceInput:
    """A PBR surface input fed by a channel of a map file: texel * scale + bias, per channel.

    Attributes
    ----------
    name : str
        UsdPreviewSurface's name of the input: `diffuseColor`, `opacity`, `normal` (tangent space, +Y up,
        in [-1, 1] after scale and bias), `emissiveColor`, `occlusion`, `roughness`, `metallic`.
    file : SlotFile
    output : str
        `rgb`, `r`, `g`, `b` or `a`.
    scale, bias : (4,) tuple or None
    """

    name: str
    file: SlotFile
    output: str
    scale: Vec4 | None = None
    bias: Vec4 | None = None


@dataclass
class Material:
    """The maps an output mesh's material uses: the first of each slot a bake writes.

    Attributes
    ----------
    base_color_path : Path or None
        The base-color map's file (OBJ's MTL references it).
    base_color : (H, W, 3 or 4) uint8 or None
        sRGB base color (and straight alpha with `opacity`), padded: what a GLB embeds.
    normal : (H, W, 3) uint8 or None
        Tangent-space normal map, n * 0.5 + 0.5, green up (glTF's convention).
    tangents : (F, 3, 4) float or None
        The MikkTSpace frames the normal map was baked with (a GLB's TANGENT).
    alpha : (mode, cutoff) or None
        How the base color's alpha is used: ("mask", cutoff) or ("blend", cutoff).
    maps : GlbMaps
        Occlusion, metallic-roughness, emission, the light map and KTX2 sources.
    """

    base_color_path: Path | None = None
    base_color: np.ndarray | None = None
    normal: np.ndarray | None = None
    tangents: np.ndarray | None = None
    alpha: tuple[str, float] | None = None
    maps: GlbMaps = field(default_factory=GlbMaps)
    files: dict[str, Path] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)
    """Per slot, the settings of the map that fills it (_content_key)."""
    obj_normal_map: str = "map_Bump"
    """The MTL statement of the normal map (`bake.obj_normal_map`)."""
    slot_files: dict[str, list[SlotFile]] = field(default_factory=dict)
    """Every file written of each slot (and `pack`), in the order written: what a USD material reads."""

    def offer(
        self,
        kind: MapKind,
        spec: Any,
        key: str,
        stored: StoredMap,
        coverage: Coverage,
        ctx: Any,
        written: Path | None = None,
    ) -> None:
        """Take a map output for its material slot, if the slot is still free (`written`: the file it
        went to, whose KTX2 bytes a GLB embeds)."""
        slot = kind.material_slot(spec) if key == "output" else None
        if slot is not None and written is not None:
            info = stored.info
            convention = (
                (spec.normal_convention or targets.value("normal_y", ctx.job.target)) if slot == "normal" else None
            )
            self.slot_files.setdefault(slot, []).append(
                SlotFile(
                    Path(info.path),
                    written,
                    info.colorspace,
                    info.pixel_type,
                    stored.normal_encoded,
                    convention,
                    info.channels,
                )
            )
        # For the OBJ's MTL: files a viewer reads; normals encoded n * 0.5 + 0.5 (integer files).
        if slot in ("normal", "emissive") and obj_material_file(slot, stored.info.path, stored.info.pixel_type):
            self.files.setdefault(slot, Path(stored.info.path))
        color = ctx.job.color
        from texbake.outputs.encode import margin_texels

        if slot in _GLTF_SLOTS:
            # The slot's first Basis KTX2 of the same map as its 8-bit image (which may come from a PNG listed
            # before it): the same settings but for the file written.
            same = self.sources.setdefault(slot, _content_key(spec))
            if same == _content_key(spec):
                self._ktx2(_GLTF_SLOTS[slot], written)

        margin = margin_texels(ctx.job.bake)
        if slot == "normal" and self.normal is None:
            convention = spec.normal_convention or targets.value("normal_y", ctx.job.target)
            self.normal = _normal8(stored.stored, stored.normal_encoded, convention)
            self.tangents = ctx.tangent_frames()[0]
        elif slot == "base_color" and self.base_color is not None:
            # OBJ viewers read PNG, JPEG, TGA and TIFF: the MTL names such a file where there is one.
            if _gpu_file(self.base_color_path) and not _gpu_file(Path(stored.info.path)):
                self.base_color_path = Path(stored.info.path)
        elif slot == "base_color":
            self.base_color_path = Path(stored.info.path)
            self.base_color = _srgb8(stored.linear, coverage.texels, margin, color.working_space, color.config)
            if getattr(spec, "opacity", None):
                self.alpha = (spec.alpha_mode, spec.alpha_cutoff)
        elif slot == "emissive" and self.maps.emissive is None:
            rgb = as_rgb(stored.linear)
            # Emission above 1 goes into KHR_materials_emissive_strength: the texture keeps its hue.
            strength = max(1.0, float(rgb[coverage.texels].max(initial=0.0)))
            self.maps.emissive = _srgb8(
                rgb / np.float32(strength), coverage.texels, margin, color.working_space, color.config
            )
            self.maps.emissive_strength = strength
        elif slot == "occlusion" and self.maps.occlusion is None:
            self.maps.occlusion = _uint8(as_rgb(stored.stored))  # AO as stored: filled, padded, in R
        elif slot == "lightmap" and self.maps.lightmap is None:
            exposure = float(getattr(spec, "exposure", 0.0))
            lit = as_rgb(stored.linear) * np.float32(2.0**exposure)
            self.maps.lightmap = _srgb8(lit, coverage.texels, margin, color.working_space, color.config)
            self.maps.lightmap_exposure = exposure

    def surface(self, readable: Callable[[SlotFile], bool]) -> tuple[list[SurfaceInput], dict[str, float]]:
        """The surface inputs the slots' first `readable` files feed, and the constant inputs
        (`opacityThreshold` of a cut-out): what USD's and MaterialX's materials read."""
        inputs: list[SurfaceInput] = []
        constants: dict[str, float] = {}

        def first(slot: str) -> SlotFile | None:
            return next((f for f in self.slot_files.get(slot, ()) if readable(f)), None)

        if (base := first("base_color")) is not None:
            inputs.append(SurfaceInput("diffuseColor", base, "rgb"))
            if self.alpha is not None and base.channels == 4:
                inputs.append(SurfaceInput("opacity", base, "a"))
                if self.alpha[0] == "mask":
                    constants["opacityThreshold"] = float(self.alpha[1])
        if (normal := first("normal")) is not None:
            # Normals +Y up in [-1, 1]: n * 0.5 + 0.5 files scale by 2 and bias by -1, DirectX's green flipped.
            flip = -1.0 if normal.convention == "directx" else 1.0
            encoded = normal.normal_encoded
            scale: Vec4 | None = (2.0, 2.0 * flip, 2.0, 1.0) if encoded else (1.0, flip, 1.0, 1.0)
            bias: Vec4 | None = (-1.0, -flip, -1.0, 0.0) if encoded else (0.0, 0.0, 0.0, 0.0)
            if not encoded and flip > 0:
                scale = bias = None  # raw +Y up normals are read as they are
            inputs.append(SurfaceInput("normal", normal, "rgb", scale, bias))
        if (emissive := first("emissive")) is not None:
            inputs.append(SurfaceInput("emissiveColor", emissive, "rgb"))
        if (occlusion := first("occlusion")) is not None:
            inputs.append(SurfaceInput("occlusion", occlusion, "r"))
        taken = {i.name for i in inputs}
        for pack in (f for f in self.slot_files.get("pack", ()) if readable(f)):
            # A pack's channels by role; smoothness is read as roughness = 1 - smoothness (scale -1, bias 1).
            roles = dict(zip("rgba", pack.roles))
            fills = {"roughness" if role == "smoothness" else role for role in roles.values()}
            if not fills & {"occlusion", "roughness", "metallic"} - taken:
                continue  # nothing the surface still lacks
            k = [-1.0 if roles.get(c) == "smoothness" else 1.0 for c in "rgba"]
            o = [1.0 if roles.get(c) == "smoothness" else 0.0 for c in "rgba"]
            smooth = "smoothness" in roles.values()
            pack_scale: Vec4 | None = (k[0], k[1], k[2], k[3]) if smooth else None
            pack_bias: Vec4 | None = (o[0], o[1], o[2], o[3]) if smooth else None
            for channel, role in roles.items():
                name = "roughness" if role == "smoothness" else role
                if name in ("occlusion", "roughness", "metallic") and name not in taken:
                    inputs.append(SurfaceInput(name, pack, channel, pack_scale, pack_bias))
                    taken.add(name)
        return inputs, constants

    def offer_pack(
        self, preset: str | None, stored: StoredMap, written: Path | None = None, roles: tuple[str, ...] = ()
    ) -> None:
        """Take a glTF ORM pack (R occlusion, G roughness, B metallic) as metallic-roughness and occlusion,
        and any pack whose channels have `roles` (PackSpec.channels) for USD's material."""
        if written is not None and roles:
            info = stored.info
            self.slot_files.setdefault("pack", []).append(
                SlotFile(
                    Path(info.path), written, info.colorspace, info.pixel_type, channels=info.channels, roles=roles
                )
            )
        if preset not in ("gltf_orm", "unreal_orm") or self.maps.metallic_roughness is not None:
            return
        orm = _uint8(stored.stored[..., :3])
        self.maps.metallic_roughness = orm
        self.maps.occlusion = orm  # the same image: glTF reads occlusion from R
        self.maps.ktx2.pop("occlusionTexture", None)
        self._ktx2("metallicRoughnessTexture", written)
        self._ktx2("occlusionTexture", written)

    def _ktx2(self, slot: str, written: Path | None) -> None:
        """Keep a slot's KTX2 file for KHR_texture_basisu when it is Basis Universal (the extension's format)
        and the slot has none yet."""
        if written is None or written.suffix.lower() != ".ktx2" or slot in self.maps.ktx2:
            return
        from texbake.io.ktx2 import read_header

        data = written.read_bytes()
        if read_header(data).vk_format == 0:
            self.maps.ktx2[slot] = data


def _content_key(spec: Any) -> str:
    """A map's settings but for how its file is written: two entries with one key hold the same values."""
    import json

    keep = {k: v for k, v in spec.model_dump().items() if k not in ("output", "encoding", "pixel_type", "compression")}
    return json.dumps(keep, sort_keys=True, default=str)


# texbake's material slots -> glTF's texture slots.
_GLTF_SLOTS = {
    "normal": "normalTexture",
    "base_color": "baseColorTexture",
    "emissive": "emissiveTexture",
    "occlusion": "occlusionTexture",
}


def _gpu_file(path: Path | None) -> bool:
    """True for texture files an OBJ viewer does not read (DDS, KTX2, TX)."""
    return path is not None and path.suffix.lower() in (".dds", ".ktx2", ".tx")


def _srgb8(linear: np.ndarray, covered: np.ndarray, margin: int, working: str, config: str | None) -> np.ndarray:
    """A (H, W, C) linear image as padded 8-bit sRGB RGB (RGBA with 4 channels, alpha as it is): what a GLB embeds."""
    from texbake.bake.padding import dilate

    image = convert(linear if linear.shape[-1] == 4 else as_rgb(linear), working, SRGB, config)
    image[~covered] = 0.0
    image = dilate(image, covered, margin)
    return _uint8(image)


def _normal8(image: np.ndarray, normal_encoded: bool, convention: str) -> np.ndarray:
    """A stored tangent-space normal map (H, W, 3) as glTF embeds it: 8-bit n * 0.5 + 0.5, green up."""
    encoded = image if normal_encoded else image * 0.5 + 0.5
    if convention == "directx":
        encoded = encoded.copy()
        encoded[..., 1] = 1.0 - encoded[..., 1]
    return _uint8(encoded[..., :3])


def _uint8(image: np.ndarray) -> np.ndarray:
    """[0, 1] values as the nearest 8-bit steps (what a GLB embeds)."""
    return (np.clip(image, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


@dataclass(frozen=True)
class TextureSet:
    """A texture set of the output mesh: its material's name, its faces, the material its maps filled.

    Attributes
    ----------
    name : str or None
        The material it is baked for; None: the mesh's one set (every face, material `baked`).
    faces : (K,) int64
        Its faces, ascending.
    material : Material
    """

    name: str | None
    faces: np.ndarray
    material: Material

    @property
    def material_name(self) -> str:
        """The name the mesh files give its material."""
        return "baked" if self.name is None else self.name


@dataclass(frozen=True)
class MeshFormat:
    """An output mesh format: its writer, its file's suffix, and the files it writes besides its own."""

    write: Callable[[Path, dict[str, Path], MeshGeometry, list[TextureSet], OutputSet, bool], None]
    """write(final, files, geometry, texture sets, outputs, second_uv_set): one material per set."""
    companions: Callable[[bool], tuple[str, ...]] = lambda has_material: ()
    """companions(has_material) -> suffixes of the other files it writes (OBJ: its MTL, when a map fills a
    material slot in a file OBJ viewers read: `obj_material_file`)."""
    suffix: str | None = None
    """The file's suffix, without the dot; default: the format's name."""


MESH_FORMATS: dict[str, MeshFormat] = {}
"""Every `bake.mesh_formats` entry by name (filled by texbake.outputs.formats when variants load)."""


mesh_format = registrar(MESH_FORMATS, MeshFormat)
"""@mesh_format(name, **options): register the decorated writer as output mesh format `name`."""


def write_meshes(
    files: dict[str, Path],
    mesh: Any,
    layout: Any,
    sets: list[TextureSet],
    outputs: OutputSet,
    result: MeshSummary,
    second_uv_set: bool = False,
) -> None:
    """Write the mesh in each format of `files` ({format or companion suffix: path}, as the plan made it),
    with a material per texture set of `sets`."""
    # The output mesh keeps the file's coordinates (the placement is the engine's to apply).
    positions, normals = mesh.file_positions[layout.vertex_map], mesh.file_normals[layout.vertex_map]
    own_uv = None if mesh.uv is None else mesh.uv[layout.vertex_map]
    geometry = MeshGeometry(mesh.name, positions, normals, layout.faces, layout.uv, own_uv)
    for fmt, final in files.items():
        if fmt in MESH_FORMATS:  # companions are written by their format
            MESH_FORMATS[fmt].write(final, files, geometry, sets, outputs, second_uv_set)
            result.outputs.append(OutputInfo(str(final), f"mesh:{fmt}", 0, 0, 0, "", None))
