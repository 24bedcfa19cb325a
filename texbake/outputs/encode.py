"""Baked per-texel values to the pixels a file stores.

Order, per output: average supersamples (weighted by coverage and validity), encode (OCIO for color,
the map type's integer encoding for data), fill texels inside geometry from valid neighbours, and pad
the charts by `margin` texels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from texbake.bake.maps import BakeContext, MapKind
from texbake.bake.padding import dilate, pull_push, renormalized
from texbake.domains import UNORM, Domain, Encoding
from texbake.io.color import DATA, SRGB, convert
from texbake.io.images import INTEGER_TYPES


@dataclass(frozen=True)
class Coverage:
    """Which texels a mesh covers, at the bake's (supersampled) and the output's resolution.

    Attributes
    ----------
    samples : (factor H, factor W) bool
        Texels of the supersampled Surface.
    texels : (H, W) bool
        Output texels with any covered sample.
    factor : int
        Supersamples per axis.
    """

    samples: np.ndarray
    texels: np.ndarray
    factor: int

    def share(self) -> np.ndarray:
        """(H, W) float32 the share of each output texel's samples that are covered."""
        h, w = self.texels.shape
        f = self.factor
        return self.samples.reshape(h, f, w, f).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)

    @staticmethod
    def of(mask: np.ndarray, factor: int) -> Coverage:
        h, w = mask.shape[0] // factor, mask.shape[1] // factor
        return Coverage(mask, np.asarray(mask.reshape(h, factor, w, factor).any(axis=(1, 3))), factor)


def output_domain(kind: MapKind, spec: Any, key: str) -> Domain:
    """The value domain of output `key`: the map's own for its main output, else its extra's kind."""
    if key == "output":
        return spec.domain()
    return {"unit_vector": Domain.VECTOR, "color": Domain.COLOR}.get(kind.extras.get(key, "data"), Domain.UNIT)


def is_color(kind: MapKind, key: str) -> bool:
    """True when output `key` of a map of `kind` is color-managed."""
    return kind.is_color if key == "output" else kind.extras.get(key) == "color"


def output_colorspace(kind: MapKind, spec: Any, key: str, pixel_type: str, working: str) -> str:
    """Color space a file is tagged with; data is `Raw` (PNGs get no sRGB/gAMA chunks)."""
    if not is_color(kind, key):
        return DATA
    explicit = spec.declared_colorspace() if key == "output" else None
    if explicit:
        return explicit
    return SRGB if pixel_type in INTEGER_TYPES else working


def encode(
    values: np.ndarray, kind: MapKind, spec: Any, key: str, pixel_type: str, encoding: Encoding, ctx: BakeContext
) -> tuple[np.ndarray, dict[str, str]]:
    """Values (..., C) as they are stored in the file, and the attributes that say how to decode them.

    Color is converted from the working space to the output color space (OCIO). Data is never
    color-converted; the storage plan (texbake.domains) says the rest: unit vectors n * 0.5 + 0.5
    or raw, signed data remapped into [0, 1] by the map type's own rule (positions to the mesh's
    bounds, heights to their range, curvature around 0.5).
    """
    working = ctx.job.color.working_space
    if is_color(kind, key):
        colorspace = output_colorspace(kind, spec, key, pixel_type, working)
        return convert(values, working, colorspace, ctx.job.color.config), {}
    if encoding.vectors:
        stored = values * 0.5 + 0.5 if encoding.vectors == UNORM else values
        return stored, {"texbake:normal_encoding": encoding.vectors}
    if encoding.remap and key == "output" and kind.integer_encoding is not None:
        return kind.integer_encoding(values, spec, ctx)
    return values, {}


def resolve(image: np.ndarray, coverage: Coverage, valid: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Average a (factor H, factor W, C) image down to (H, W, C), weighted by coverage (and validity).

    Returns the image and the (H, W) mask of texels with valid samples (the fill's sources).
    """
    weight = coverage.samples.astype(np.float32) if valid is None else coverage.samples * valid
    factor = coverage.factor
    if factor == 1:
        return image, weight > 0
    h, w = image.shape[0] // factor, image.shape[1] // factor
    wsum = weight.reshape(h, factor, w, factor).sum(axis=(1, 3))
    total = (image * weight[..., None]).reshape(h, factor, w, factor, -1).sum(axis=(1, 3))
    return total / np.maximum(wsum, 1e-30)[..., None], wsum > 0


# Texels a denoised light map's margin adds for the denoiser's window (OIDN reads about this far).
DENOISE_WINDOW = 8

Pad = Callable[[np.ndarray, np.ndarray, int], np.ndarray]
"""pad(image, covered, margin) -> the image with its charts padded by `margin` texels."""


def margin_texels(bake: Any, kind: MapKind | None = None, spec: Any = None) -> int:
    """The margin in texels: `bake.margin`, or for `auto` 2^(margin_mips - 1) (a texel of MIP level
    margin_mips - 1 spans that many), plus the denoiser's window for a denoised light map."""
    if bake.margin != "auto":
        return int(bake.margin)
    margin = 2 ** (bake.margin_mips - 1)
    if getattr(spec, "denoise", False):
        margin += DENOISE_WINDOW
    return margin


def margin_mode(bake: Any, kind: MapKind, spec: Any, key: str) -> str:
    """How an output's margin is filled: `bake.margin_mode`, or for `auto` its map type's choice.

    Tangent-space normals stay `extend` under `auto`: across a UV seam the tangent frames differ, so
    the other side's values would mean other directions.
    """
    if bake.margin_mode != "auto":
        return str(bake.margin_mode)
    if getattr(spec, "space", None) == "tangent" and key == "output":
        return "extend"
    return kind.margin_mode if key in ("output", "bent_normal") else "extend"


def finish(
    stored: np.ndarray,
    sources: np.ndarray,
    coverage: Coverage,
    background: float,
    margin: int,
    pad: Pad | None = None,
    fill: str = "background",
    vectors: str = "",
) -> np.ndarray:
    """The stored (H, W, C) image with the background outside the charts, texels inside geometry filled
    smoothly from the valid ones (`sources`, pull-push), the charts padded by `margin` texels (by `pad`,
    default the nearest texel extended), and with `fill` "pull_push" every texel beyond the margin
    filled smoothly. `vectors`: how the image stores unit vectors (its first three channels), if it does
    (texbake.domains.Encoding.vectors)."""
    covered = coverage.texels
    stored[~covered] = background
    if not np.array_equal(sources, covered):
        # Texels inside geometry take a smooth fill from the valid ones around them (pull-push: no streaks);
        # unit vectors, renormalized.
        inside = covered & ~sources
        stored[inside] = pull_push(stored, sources)[inside]
        if vectors:
            stored[inside, :3] = renormalized(stored[inside, :3], encoded=vectors == UNORM)
    padded = dilate(stored, covered, margin) if pad is None else pad(stored, covered, margin)
    if fill == "pull_push" and not covered.all():
        reach = dilate(covered[..., None].astype(np.float32), covered, margin)[..., 0] > 0.5
        padded = pull_push(padded, reach)
    return padded
