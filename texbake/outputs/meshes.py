"""The output mesh with its bake UVs: OBJ + MTL (referencing the base color) and GLB (embedding the
maps its material uses, with the TANGENT frames the normal map was baked with)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake import targets
from texbake.io.atomic import OutputSet
from texbake.io.color import SRGB, as_rgb, convert
from texbake.io.formats import obj_material_file
from texbake.io.meshes import GlbMaps
from texbake.registry import registrar
from texbake.summary import MeshSummary, OutputInfo

if TYPE_CHECKING:
    from texbake.bake.maps import MapKind
    from texbake.outputs.encode import Coverage
    from texbake.outputs.maps import StoredMap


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

    def offer_pack(self, preset: str | None, stored: StoredMap, written: Path | None = None) -> None:
        """Take a glTF ORM pack (R occlusion, G roughness, B metallic) as metallic-roughness and occlusion."""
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
class MeshGeometry:
    """The output mesh in the bake layout, in the file's coordinates.

    Attributes
    ----------
    positions, normals : (V, 3) float
    faces : (F, 3) int
    uv : (V, 2) float
        The bake layout (v up).
    own_uv : (V, 2) float or None
        The mesh's own UVs at the same vertices, if it has any.
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    own_uv: np.ndarray | None


@dataclass(frozen=True)
class MeshFormat:
    """An output mesh format: its writer, and the files it writes besides its own (by suffix)."""

    write: Callable[[Path, dict[str, Path], MeshGeometry, Material, OutputSet, bool], None]
    """write(final, files, geometry, material, outputs, second_uv_set)."""
    companions: Callable[[bool], tuple[str, ...]] = lambda has_material: ()
    """companions(has_material) -> suffixes of the other files it writes (OBJ: its MTL, when a map fills a
    material slot in a file OBJ viewers read: `obj_material_file`)."""


MESH_FORMATS: dict[str, MeshFormat] = {}
"""Every `bake.mesh_formats` entry by name."""


mesh_format = registrar(MESH_FORMATS, MeshFormat)
"""@mesh_format(name, **options): register the decorated writer as output mesh format `name`."""


@mesh_format("obj", companions=lambda has_material: ("mtl",) if has_material else ())
def _obj(
    final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet, second_uv_set: bool
) -> None:
    """OBJ + MTL referencing the base-color map (OBJ holds one UV set: the bake's)."""
    from texbake.io.meshes import write_obj

    albedo = material.base_color_path
    texture = os.path.relpath(albedo, final.parent) if albedo else None
    mtl = files.get("mtl", final.with_suffix(".mtl"))
    # MTL's statements for the other maps: the tangent-space normals (`map_Bump -bm 1` or `norm`, as
    # `bake.obj_normal_map` says), `map_Ke` (emission), `map_d` (the base color's alpha, a cut-out).
    normal = "map_Bump -bm 1" if material.obj_normal_map == "map_Bump" else "norm"
    extra = {
        normal: material.files.get("normal"),
        "map_Ke": material.files.get("emissive"),
        "map_d": albedo if material.alpha else None,
    }
    mtl_maps = {k: os.path.relpath(v, final.parent) for k, v in extra.items() if v is not None}
    has_mtl = texture is not None or bool(mtl_maps)
    write_obj(
        outputs.path(final),
        g.positions,
        g.faces,
        g.uv,
        g.normals,
        texture,
        mtl_name=mtl.name,
        mtl_path=outputs.path(mtl) if has_mtl else None,
        mtl_maps=mtl_maps,
    )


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


def write_meshes(
    files: dict[str, Path],
    mesh: Any,
    layout: Any,
    material: Material,
    outputs: OutputSet,
    result: MeshSummary,
    second_uv_set: bool = False,
) -> None:
    """Write the mesh in each format of `files` ({format or companion suffix: path}, as the plan made it)."""
    # The output mesh keeps the file's coordinates (the placement is the engine's to apply).
    positions, normals = mesh.file_positions[layout.vertex_map], mesh.file_normals[layout.vertex_map]
    own_uv = None if mesh.uv is None else mesh.uv[layout.vertex_map]
    geometry = MeshGeometry(positions, normals, layout.faces, layout.uv, own_uv)
    for fmt, final in files.items():
        if fmt in MESH_FORMATS:  # companions are written by their format
            MESH_FORMATS[fmt].write(final, files, geometry, material, outputs, second_uv_set)
            result.outputs.append(OutputInfo(str(final), f"mesh:{fmt}", 0, 0, 0, "", None))
