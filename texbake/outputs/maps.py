"""One map output from baked values to a file in the job's output set."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from texbake.bake.maps import BakeContext, MapKind
from texbake.domains import (
    GPU_EXTENSIONS,
    UNORM,
    Domain,
    Encoding,
    StorageProblem,
    default_codec,
    default_pixel_type,
    file_storage,
    plan,
)
from texbake.errors import JobError
from texbake.io.atomic import OutputSet
from texbake.io.color import DATA
from texbake.io.images import write_image
from texbake.outputs.containers import GPU_FORMATS, TextureImage, TextureSettings, format_of, settings_of, write_texture
from texbake.outputs.encode import (
    Coverage,
    Pad,
    encode,
    finish,
    margin_mode,
    margin_texels,
    output_colorspace,
    output_domain,
    resolve,
)
from texbake.summary import OutputInfo
from texbake.targets import float_vectors


@dataclass(frozen=True)
class StoredMap:
    """A map output ready to write.

    Attributes
    ----------
    info : OutputInfo
        The file it becomes.
    linear : (H, W, C) float
        The values before encoding (working space), at the output resolution.
    stored : (H, W, C) float
        What the file holds (encoded, filled, padded), before quantization.
    compression : str or None
        EXR compression.
    metadata : dict
        File attributes (how to decode the values, which map and mesh it is).
    texture : TextureSettings or None
        Written as an engine-ready texture (MIP-mapped, tiled or GPU-compressed) with these settings.
    rule : str
        How its MIP levels are filtered (texbake.outputs.mips).
    ocio_config : str or None
    domain : Domain
        The value domain of what it holds (texbake.domains).
    normal_encoded : bool
        Unit vectors are stored as n * 0.5 + 0.5.
    """

    info: OutputInfo
    linear: np.ndarray
    stored: np.ndarray
    compression: str | None
    metadata: dict[str, str]
    texture: TextureSettings | None = None
    rule: str = "data"
    ocio_config: str | None = None
    domain: Domain = Domain.UNIT
    normal_encoded: bool = False


def seam_pad(ctx: BakeContext, unit: str | None = None) -> Pad | None:
    """The `adjacent_faces` margin of the context's mesh in its layout (texbake.bake.padding), or None
    when the context has no texel-to-face image (a texture baked without a Surface). `unit`: the image
    holds unit vectors, stored `raw` or as `n*0.5+0.5`."""
    from texbake.bake.padding import adjacent_faces

    faces_at, layout = ctx.faces_at, ctx.layout
    if faces_at is None or layout is None:
        return None
    positions, corner_vertex, across = ctx.seams()
    return lambda image, covered, margin: adjacent_faces(
        image, covered, margin, faces_at, layout.uv, layout.faces, corner_vertex, positions, unit, across
    )


def finish_map(
    image: np.ndarray,
    valid: np.ndarray | None,
    coverage: Coverage,
    kind: MapKind,
    spec: Any,
    key: str,
    final: Path,
    ctx: BakeContext,
    metadata: dict[str, str],
) -> StoredMap:
    """Resolve, encode, fill and pad output `key` of a map, to be written as `final`.

    Parameters
    ----------
    image : (factor H, factor W, C) float
        Baked values on the Surface's grid.
    valid : (factor H, factor W) bool, optional
        Texels whose values count (texels inside geometry do not).
    """
    template = spec.output if key == "output" else getattr(spec, key)
    domain = output_domain(kind, spec, key)
    # `pixel_type` is the main output's; extra outputs take their format's default.
    pixel_type = (spec.pixel_type if key == "output" else None) or default_pixel_type(template, domain)
    label = spec.type if key == "output" else key
    linear, sources = resolve(image, coverage, valid)
    storing = storage_plan(spec, key, final, domain, pixel_type, linear.shape[-1], ctx)
    stored, decode = encode(linear, kind, spec, key, pixel_type, storing, ctx)
    bake = ctx.job.bake
    unit = storing.vectors or None
    pad = seam_pad(ctx, unit) if margin_mode(bake, kind, spec, key) == "adjacent_faces" else None
    stored = finish(
        stored,
        sources,
        coverage,
        kind.background if key == "output" else 0.0,
        margin_texels(bake, kind, spec),
        pad,
        bake.fill,
        storing.vectors,
    )
    if key == "output" and getattr(spec, "coverage_alpha", False) and final.suffix.lower() == ".exr":
        stored = np.concatenate([stored, coverage.share()[..., None].astype(stored.dtype)], axis=2)
    colorspace = output_colorspace(kind, spec, key, pixel_type, ctx.job.color.working_space)
    height, width = coverage.texels.shape
    info = OutputInfo(str(final), label, width, height, stored.shape[2], pixel_type, colorspace)
    compression = spec.compression if final.suffix.lower() == ".exr" else None
    attributes = {**metadata, "texbake:map": label, **decode}
    if (
        stored.shape[2] == 4
        and key == "output"
        and getattr(spec, "coverage_alpha", False)
        and final.suffix.lower() == ".exr"
    ):
        attributes["texbake:alpha"] = "coverage"
    if key == "output":
        attributes["texbake:domain"] = domain.value
    encoding = spec.encoding if key == "output" else None
    texture = settings_of(encoding) if encoding or format_of(final) in GPU_FORMATS else None
    if (
        texture is not None
        and texture.alpha_cutoff is None
        and getattr(spec, "opacity", None)
        and spec.alpha_mode == "mask"
    ):
        texture = replace(texture, alpha_cutoff=spec.alpha_cutoff)  # a cut-out's levels keep its coverage
    rule = kind.rule() if key == "output" else ("normal" if kind.extras.get(key) == "unit_vector" else "data")
    return StoredMap(
        info,
        linear,
        stored,
        compression,
        attributes,
        texture,
        rule,
        ctx.job.color.config,
        domain,
        storing.vectors == UNORM,
    )


def storage_plan(
    spec: Any, key: str, final: Path, domain: Domain, pixel_type: str, channels: int, ctx: BakeContext
) -> Encoding:
    """How output `key` of a map goes into its file (texbake.domains.plan); a JobError where it would lose
    data (validate refuses these before any work)."""
    codec = None
    if final.suffix.lower() in GPU_EXTENSIONS:
        asked = spec.encoding.codec if key == "output" and spec.encoding is not None else None
        codec = asked or default_codec(final.suffix.lower(), domain, channels)
    storage = file_storage(final, pixel_type, codec)
    try:
        return plan(
            domain,
            storage,
            channels,
            float_vectors=float_vectors(spec, ctx.job.target),
            self_describing=key != "output" or spec.self_describing(),
        )
    except StorageProblem as exc:
        raise JobError(f"{final.name}: {spec.type if key == 'output' else key} map: {exc}") from None


def write_map(stored: StoredMap, outputs: OutputSet) -> Path:
    """Write a finished map into the job's output set; returns the temporary file it went to."""
    path = outputs.path(stored.info.path)
    if stored.texture is not None:
        image = TextureImage(
            stored.stored,
            stored.info.colorspace or DATA,
            stored.rule,
            stored.normal_encoded,
            stored.metadata,
            stored.ocio_config,
            domain=stored.domain,
            pixel_type=stored.info.pixel_type,
        )
        write_texture(path, image, stored.texture)
        return path
    write_image(
        path,
        stored.stored,
        pixel_type=stored.info.pixel_type,
        compression=stored.compression,
        colorspace=stored.info.colorspace,
        metadata=stored.metadata,
    )
    return path
