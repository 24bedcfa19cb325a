"""The output mesh with its bake UVs: OBJ + MTL (referencing the base color) and GLB (embedding the
maps its material uses, with the TANGENT frames the normal map was baked with)."""

from __future__ import annotations

import os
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


def write_meshes(
    files: dict[str, Path],
    mesh: Any,
    layout: Any,
    material: Material,
    outputs: OutputSet,
    result: MeshSummary,
    second_uv_set: bool = False,
) -> None:
    """Write the mesh in each format of `files` ({"obj": path, "mtl": path, "glb": path}).

    With `second_uv_set`, the GLB keeps the mesh's own UVs as TEXCOORD_0 and carries the bake layout as
    TEXCOORD_1.
    """
    from texbake.io.meshes import to_object, write_glb, write_obj

    # The output mesh keeps the file's coordinates (the placement is the engine's to apply).
    positions, normals = to_object(mesh, mesh.positions[layout.vertex_map], mesh.normals[layout.vertex_map])
    assert positions is not None and normals is not None
    for fmt, final in files.items():
        if fmt == "mtl":
            continue  # written with the OBJ
        if fmt == "obj":
            albedo = material.base_color_path
            texture = os.path.relpath(albedo, final.parent) if albedo else None
            mtl = files.get("mtl", final.with_suffix(".mtl"))
            write_obj(
                outputs.path(final), positions, layout.faces, layout.uv, normals, texture,
                mtl_name=mtl.name, mtl_path=outputs.path(mtl) if texture else None,
            )  # fmt: skip
        else:
            # With a normal map: its MikkTSpace frames as TANGENT (three.js and others do not compute them).
            two_sets = second_uv_set and mesh.uv is not None
            write_glb(
                outputs.path(final), positions, layout.faces, mesh.uv[layout.vertex_map] if two_sets else layout.uv,
                normals, material.base_color, uv1=layout.uv if two_sets else None, normal_rgb8=material.normal,
                tangents=material.tangents,
            )  # fmt: skip
        result.outputs.append(OutputInfo(str(final), f"mesh:{fmt}", 0, 0, 0, "", None))
