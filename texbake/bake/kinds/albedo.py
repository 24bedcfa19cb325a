"""The albedo map: base color from a texture graph, or transferred from a high mesh's own colors."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from texbake.bake.maps import (
    TRANSFER_EXTRAS,
    BakeContext,
    Outputs,
    evaluate_surface,
    high_mesh,
    map_type,
    transfer_match,
    with_miss,
)
from texbake.bake.surface import Surface
from texbake.config.inputs import ImagePath
from texbake.config.maps import MapOutput, Transfer
from texbake.domains import Domain
from texbake.io.color import as_rgb


class AlbedoMap(MapOutput, Transfer):
    """Base color: a texture evaluated at every texel (a color map)."""

    type: Literal["albedo"]
    """Map type."""

    texture: str | None = None
    """Name of a node under `textures:`; without it the base color is transferred from `source`."""

    source_texture: ImagePath | None = None
    """Transfer: the high mesh's base-color image (sampled at its own UVs), when its file does not name one.
    Without it: the texture its material names, else its vertex colors."""

    colorspace: str | None = None
    """OCIO color space written to the file; default: sRGB for integer pixel types, linear for float."""

    opacity: str | None = None
    """Name of a node under `textures:` whose value (its first channel) is the alpha: the map is written
    as RGBA with straight alpha (a fence's cut-out, the edge of a leaf or a cloud)."""

    alpha_mode: Literal["mask", "blend"] = "mask"
    """How the output mesh's material uses the alpha: `mask` (alpha test at `alpha_cutoff`; MIP levels
    keep the share of texels that pass) or `blend` (transparency)."""

    alpha_cutoff: float = Field(default=0.5, gt=0, lt=1)
    """Alpha-test cutoff of `mask`."""

    material: Literal["base_color", "emissive", "none"] = "base_color"
    """The output mesh material's slot this map fills: base color, emission, or none."""

    def texture_names(self) -> dict[str, str]:
        names = {"texture": self.texture} if self.texture is not None else {}
        return names | ({"opacity": self.opacity} if self.opacity is not None else {})

    def source_need(self) -> str | None:
        return "'texture' or a 'source' mesh" if self.texture is None else None

    def takes_source(self) -> bool:
        return self.texture is None  # with a texture it evaluates that

    def declared_colorspace(self) -> str | None:
        return self.colorspace

    def domain(self) -> Domain:
        return Domain.COLOR

    def channels(self) -> int:
        return 3 if self.opacity is None else 4

    @model_validator(mode="after")
    def _one_source(self) -> AlbedoMap:
        if self.texture is not None and self.source is not None:
            raise ValueError("give 'texture' or 'source', not both")
        return self


@map_type(
    "albedo",
    AlbedoMap,
    is_color=True,
    extras=TRANSFER_EXTRAS,
    material_slot=lambda spec: None if spec.material == "none" else spec.material,
    preview=lambda spec: "albedo" if spec.material == "base_color" else None,
)
def bake_albedo(surface: Surface, ctx: BakeContext, spec: AlbedoMap) -> Outputs:
    """Base color: the named texture graph at each texel, or a high mesh's own colors; (N, C) linear,
    (N, 4) RGB + straight alpha with `opacity`."""
    outputs = _albedo(surface, ctx, spec)
    if spec.opacity is None:
        return outputs

    alpha = np.clip(evaluate_surface(ctx.job.textures[spec.opacity], surface, ctx)[:, :1], 0.0, 1.0)
    return {**outputs, "output": np.concatenate([as_rgb(outputs["output"]), alpha], axis=1).astype(np.float32)}


def _albedo(surface: Surface, ctx: BakeContext, spec: AlbedoMap) -> Outputs:
    """The albedo's colors without opacity."""
    if spec.source is None:
        return {"output": evaluate_surface(ctx.job.textures[spec.texture], surface, ctx)}  # type: ignore[index]  # validated: the name is defined
    from dataclasses import replace

    from texbake.bake.transfer import transfer_albedo
    from texbake.io.images import read_image

    high = high_mesh(ctx, spec).mesh
    if spec.source_texture is not None:
        high = replace(high, texture=read_image(ctx.base_dir / spec.source_texture)[0])
    m = transfer_match(surface, ctx, spec)
    return with_miss({"output": transfer_albedo(high, m, ctx.job.color.working_space, ctx.job.color.config)}, spec, m)
