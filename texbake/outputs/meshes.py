"""The output mesh with its bake UVs: OBJ + MTL (referencing the base color) and GLB (embedding the
maps its material uses, with the TANGENT frames the normal map was baked with)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from texbake.bake.maps import MapKind
from texbake.bake.padding import dilate
from texbake.io.atomic import OutputSet
from texbake.io.color import SRGB, as_rgb, convert
from texbake.io.images import INTEGER_TYPES
from texbake.outputs.encode import Coverage
from texbake.outputs.maps import StoredMap
from texbake.registry import registrar
from texbake.summary import MeshSummary, OutputInfo


@dataclass
class Material:
    """The maps an output mesh's material uses: the first of each slot a bake writes.

    Attributes
    ----------
    base_color_path : Path or None
        The base-color map's file (OBJ's MTL references it).
    base_color : (H, W, 3) uint8 or None
        sRGB base color, padded: what a GLB embeds.
    normal : (H, W, 3) uint8 or None
        Tangent-space normal map, n * 0.5 + 0.5, green up (glTF's convention).
    tangents : (F, 3, 4) float or None
        The MikkTSpace frames the normal map was baked with (a GLB's TANGENT).
    """

    base_color_path: Path | None = None
    base_color: np.ndarray | None = None
    normal: np.ndarray | None = None
    tangents: np.ndarray | None = None

    def offer(self, kind: MapKind, spec: Any, key: str, stored: StoredMap, coverage: Coverage, ctx: Any) -> None:
        """Take a map output for its material slot, if the slot is still free."""
        slot = kind.material_slot(spec) if key == "output" else None
        if slot == "normal" and self.normal is None:
            self.normal = _normal8(stored.stored, stored.info.pixel_type, spec.normal_convention)
            self.tangents = ctx.tangent_frames()[0]
        elif slot == "base_color" and self.base_color is None:
            color = ctx.job.color
            self.base_color_path = Path(stored.info.path)
            self.base_color = _srgb8(
                stored.linear, coverage.texels, ctx.job.bake.margin, color.working_space, color.config
            )


def _srgb8(linear: np.ndarray, covered: np.ndarray, margin: int, working: str, config: str | None) -> np.ndarray:
    """A (H, W, C) linear image as padded 8-bit sRGB RGB: what a GLB embeds."""
    image = convert(as_rgb(linear), working, SRGB, config)
    image[~covered] = 0.0
    image = dilate(image, covered, margin)
    return _uint8(image)


def _normal8(image: np.ndarray, pixel_type: str, convention: str) -> np.ndarray:
    """A stored tangent-space normal map (H, W, 3) as glTF embeds it: 8-bit n * 0.5 + 0.5, green up."""
    encoded = image if pixel_type in INTEGER_TYPES else image * 0.5 + 0.5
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
    companions: Callable[[bool], tuple[str, ...]] = lambda has_base_color: ()
    """companions(has_base_color) -> suffixes of the other files it writes (OBJ: its MTL)."""


MESH_FORMATS: dict[str, MeshFormat] = {}
"""Every `bake.mesh_formats` entry by name."""


mesh_format = registrar(MESH_FORMATS, MeshFormat)
"""@mesh_format(name, **options): register the decorated writer as output mesh format `name`."""


@mesh_format("obj", companions=lambda has_base_color: ("mtl",) if has_base_color else ())
def _obj(final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet,
         second_uv_set: bool) -> None:  # fmt: skip
    """OBJ + MTL referencing the base-color map (OBJ holds one UV set: the bake's)."""
    from texbake.io.meshes import write_obj

    albedo = material.base_color_path
    texture = os.path.relpath(albedo, final.parent) if albedo else None
    mtl = files.get("mtl", final.with_suffix(".mtl"))
    write_obj(
        outputs.path(final), g.positions, g.faces, g.uv, g.normals, texture,
        mtl_name=mtl.name, mtl_path=outputs.path(mtl) if texture else None,
    )  # fmt: skip


@mesh_format("glb")
def _glb(final: Path, files: dict[str, Path], g: MeshGeometry, material: Material, outputs: OutputSet,
         second_uv_set: bool) -> None:  # fmt: skip
    """Binary glTF embedding the material's maps; with a normal map, its MikkTSpace frames as TANGENT
    (three.js and others do not compute them). `second_uv_set`: the mesh's own UVs stay TEXCOORD_0 and
    the bake layout is TEXCOORD_1."""
    from texbake.io.meshes import write_glb

    own = g.own_uv if second_uv_set else None
    write_glb(
        outputs.path(final), g.positions, g.faces, g.uv if own is None else own, g.normals, material.base_color,
        uv1=None if own is None else g.uv, normal_rgb8=material.normal, tangents=material.tangents,
    )  # fmt: skip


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
