"""Bakers: per-texel values of each map type, and how they are stored.

A baker is `bake_x(surface, ctx, spec) -> (N, C) float32` in working units
(scene-linear color, object-space vectors). Encoding for a file (sRGB for
color maps, n * 0.5 + 0.5 for normals, bounds-normalized positions) happens
in `encode`, separately, so float outputs keep the raw values.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from texbake.bake.surface import Surface
from texbake.config.schema import AlbedoMap, Job, MapSpec, NormalMap, PositionMap
from texbake.io.color import SRGB, convert
from texbake.io.images import INTEGER_TYPES
from texbake.io.meshes import Mesh
from texbake.textures.graph import Samples, evaluate

# Texels evaluated at once by texture graphs: bounds their temporaries.
CHUNK = 1 << 20


@dataclass(frozen=True)
class BakeContext:
    """What bakers may read besides the Surface."""

    mesh: Mesh
    job: Job
    base_dir: Path
    face_dposition: np.ndarray
    """(F, 6) per-face position change per texel step (dP/dx, dP/dy)."""


def bake_albedo(surface: Surface, ctx: BakeContext, spec: AlbedoMap) -> np.ndarray:
    """Base color: the named texture graph at each texel; (N, C) linear."""
    return evaluate_surface(ctx.job.textures[spec.texture], surface, ctx)


def evaluate_surface(node: object, surface: Surface, ctx: BakeContext) -> np.ndarray:
    """A texture graph on every texel of a Surface, in chunks; (N, C) float32."""
    # One texel step: u grows by 1/W to the right, v falls by 1/H downwards.
    step = np.array([[1.0 / surface.width, 0.0, 0.0, -1.0 / surface.height]])
    parts = []
    for chunk in surface.chunks(CHUNK):
        samples = Samples(
            uv=chunk.uv,
            position=chunk.position,
            normal=chunk.normal,
            duv=step,
            dposition=ctx.face_dposition[chunk.face],
            base_dir=ctx.base_dir,
            named=dict(ctx.job.textures),
            working_space=ctx.job.color.working_space,
            ocio_config=ctx.job.color.config,
        )
        parts.append(evaluate(node, samples).astype(np.float32))  # type: ignore[arg-type]
    if not parts:
        return np.zeros((0, 3), np.float32)
    return np.concatenate(parts)


def bake_position(surface: Surface, ctx: BakeContext, spec: PositionMap) -> np.ndarray:
    """Object-space position; (N, 3)."""
    return surface.position


def bake_normal(surface: Surface, ctx: BakeContext, spec: NormalMap) -> np.ndarray:
    """Object-space unit normal; (N, 3)."""
    return surface.normal


@dataclass(frozen=True)
class MapKind:
    """A map type: its baker and whether it holds color (color-managed) or data."""

    bake: Callable[[Surface, BakeContext, MapSpec], np.ndarray]
    is_color: bool


MAP_KINDS: dict[str, MapKind] = {
    "albedo": MapKind(bake_albedo, is_color=True),  # type: ignore[arg-type]
    "position": MapKind(bake_position, is_color=False),  # type: ignore[arg-type]
    "normal": MapKind(bake_normal, is_color=False),  # type: ignore[arg-type]
}


def default_pixel_type(output: str) -> str:
    """uint8 for PNG/TIFF, half for EXR."""
    return "half" if output.lower().endswith(".exr") else "uint8"


def output_colorspace(spec: MapSpec, pixel_type: str, working: str) -> str | None:
    """Color space a map's file is written in; None for data maps."""
    if not MAP_KINDS[spec.type].is_color:
        return None
    explicit = getattr(spec, "colorspace", None)
    if explicit:
        return explicit
    return SRGB if pixel_type in INTEGER_TYPES else working


def encode(
    values: np.ndarray, spec: MapSpec, pixel_type: str, ctx: BakeContext, ocio_config: str | None
) -> np.ndarray:
    """Per-texel values as they are stored in the file.

    Color maps are converted from the working space to the output color space
    (OCIO). Data maps are never color-converted; in integer files normals are
    n * 0.5 + 0.5 and positions are normalized to the mesh's bounding box.
    """
    integer = pixel_type in INTEGER_TYPES
    working = ctx.job.color.working_space
    if MAP_KINDS[spec.type].is_color:
        dst = output_colorspace(spec, pixel_type, working)
        assert dst is not None
        return convert(values, working, dst, ocio_config)
    if not integer:
        return values
    if isinstance(spec, NormalMap):
        return values * 0.5 + 0.5
    if isinstance(spec, PositionMap):
        lo, hi = ctx.mesh.bounds
        extent = np.where(hi > lo, hi - lo, 1.0)
        return ((values - lo) / extent).astype(np.float32)
    return values
