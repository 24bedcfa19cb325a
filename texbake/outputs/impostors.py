"""Impostor atlases to files: images (albedo sRGB-encoded in 8/16-bit files, everything else data), the
shader's JSON, and a billboard's GLB of quads."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from texbake.bake.impostors import ImpostorAtlas
from texbake.io.atomic import OutputSet
from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import write_image
from texbake.io.meshes import write_glb


def _pixel_type(path: str) -> str:
    suffix = Path(path).suffix.lower()
    return "half" if suffix == ".exr" else "uint16" if suffix in (".tif", ".tiff") else "uint8"


def write_atlas(
    name: str, image: np.ndarray, path: str, outputs: OutputSet, working: str = LINEAR, ocio: str | None = None
) -> None:
    """One atlas: `albedo` RGB encoded to sRGB in integer files (alpha linear), other maps as data."""
    pixel_type = _pixel_type(path)
    data = np.asarray(image, np.float32)
    colorspace = None
    if name == "albedo":
        rgb = convert(np.ascontiguousarray(data[..., :3]), working, SRGB if pixel_type != "half" else LINEAR, ocio)
        data = np.concatenate([np.clip(rgb, 0, None), data[..., 3:]], axis=2)
        colorspace = SRGB if pixel_type != "half" else LINEAR
    if pixel_type != "half":
        data = np.clip(data, 0.0, 1.0)
    write_image(
        outputs.path(path),
        data,
        pixel_type=pixel_type,
        colorspace=colorspace,
        compression="zip" if pixel_type == "half" else None,
    )


def write_metadata(atlas: ImpostorAtlas, layout: str, files: dict[str, str], path: str, outputs: OutputSet) -> None:
    """The shader's JSON: frame directions and bases, bounds, depth scale, and the atlas files."""
    doc = atlas.metadata(layout)
    doc["atlases"] = {name: Path(p).name for name, p in files.items()}
    outputs.path(path).write_text(json.dumps(doc, indent=1) + "\n")


def billboard_quads(atlas: ImpostorAtlas) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(positions, faces, uv, normals) of one quad per frame: through the bounds' center, facing the frame's
    direction, 2R wide, showing the frame (uv v up, into the atlas)."""
    cols, rows = atlas.grid
    r = atlas.radius
    positions: list[np.ndarray] = []
    uv: list[tuple[float, float]] = []
    normals: list[np.ndarray] = []
    faces: list[tuple[int, int, int]] = []
    for k, (d, (right, up, _)) in enumerate(zip(atlas.directions, atlas.bases)):
        row, col = divmod(k, cols)
        u0, v0 = col / cols, 1.0 - (row + 1) / rows
        base = len(positions)
        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):  # counterclockwise seen from the frame's camera
            positions.append(atlas.center + r * (a * right + b * up))
            uv.append((u0 + (a + 1) / 2 / cols, v0 + (b + 1) / 2 / rows))
            normals.append(d)
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(positions), np.array(faces), np.array(uv), np.array(normals)


def write_billboard_glb(
    atlas: ImpostorAtlas, path: str, outputs: OutputSet, working: str = LINEAR, ocio: str | None = None
) -> None:
    """A GLB of the billboard's quads, textured with the albedo atlas, alpha-masked (cutoff 0.5) and double-sided."""
    image = atlas.maps["albedo"]
    rgb = np.clip(convert(np.ascontiguousarray(image[..., :3]), working, SRGB, ocio), 0, 1)
    rgba = np.round(np.concatenate([rgb, image[..., 3:]], axis=2) * 255).astype(np.uint8)
    positions, faces, uv, normals = billboard_quads(atlas)
    write_glb(outputs.path(path), positions, faces, uv, normals, rgba, alpha_cutoff=0.5)
