"""The light map: path-traced irradiance, radiosity, directional or SH L1 terms."""

from __future__ import annotations

import json
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from texbake.bake.maps import (
    BakeContext,
    Outputs,
    evaluate_surface,
    map_type,
)
from texbake.bake.surface import Surface
from texbake.config.base import Seed
from texbake.config.maps import MapOutput
from texbake.domains import Domain
from texbake.io.color import as_rgb


class LightmapMap(MapOutput):
    """Light map: irradiance from the job's lights, path-traced with bounces (linear HDR; EXR by default)."""

    type: Literal["lightmap"]
    """Map type."""

    target: Literal["texture", "vertices"] = "texture"
    """`vertices`: bake into the mesh's vertex colors instead of a texture (each vertex the area-weighted
    mean of samples over the faces around it, the same at every copy of a position), written with the
    mesh to `output`: `.ply` (8-bit sRGB vertex colors) or `.glb` (COLOR_0, linear 8-bit)."""

    samples: int = Field(default=64, ge=1, le=65536)
    """Paths per texel. Their starts are spread over the texel (stratified, as Cycles' baker jitters its
    samples), except where a wall standing on the surface hides part of it: the texel is the mean over
    the part of it that can be seen."""

    bounces: int = Field(default=2, ge=0, le=64)
    """Indirect bounces between surfaces (0: direct light only)."""

    russian_roulette: int = Field(default=3, ge=1)
    """Bounce from which paths are randomly ended, with probability 1 - sqrt(throughput) (Cycles' rule;
    the survivors are weighted up)."""

    output_quantity: Literal["irradiance", "radiosity", "directional", "sh_l1"] = "irradiance"
    """irradiance E (W/m^2), radiosity: the mesh's albedo times E, directional: E with the dominant
    direction map (`direction`, which it requires), or sh_l1: L1 spherical harmonics, the band-0 term E0
    in `output` and the band-1 terms in `sh_l1x`, `sh_l1y`, `sh_l1z` (which it requires), so that a
    surface of any unit normal n (world space; a normal-mapped one) receives E0 + n.x L1x + n.y L1y +
    n.z L1z (RGB each), as the SH light maps of Bakery and Godot store it."""

    composite: str | None = None
    """Name of a base texture the light map is multiplied with (as engines do), instead of the raw quantity."""

    exposure: float = 0.0
    """Stops: values are multiplied by 2^exposure before they are stored."""

    preview: str | None = None
    """Also write a display preview here (radiosity times 2^exposure, sRGB-encoded in PNG); placeholders as in `output`."""

    direction: str | None = None
    """Directional light map (as Unity's directional mode): also write the light's dominant incoming
    direction here, RGBA: the world-space unit vector (xyz * 0.5 + 0.5 in integer files, raw in float
    ones) and in A its directionality, |sum of E_i w_i| / sum of E_i (1: all light from one direction,
    0: evenly from all sides), so normal maps still shade under baked light. Placeholders as in `output`."""

    sh_l1x: str | None = None
    """SH L1 light map: also write its band-1 terms along world x here (RGB; EXR, as the values are signed
    HDR). E0 = pi Y00 L00 and L1x = (2 pi / 3) Y1 L11 of the incoming radiance L (Ramamoorthi and
    Hanrahan 2001), estimated from the paths' first directions; `denoise` leaves them as traced.
    Placeholders as in `output`."""

    sh_l1y: str | None = None
    """SH L1 band-1 terms along world y (see `sh_l1x`)."""

    sh_l1z: str | None = None
    """SH L1 band-1 terms along world z (see `sh_l1x`)."""

    extra_outputs: ClassVar[tuple[str, ...]] = ("preview", "direction", "sh_l1x", "sh_l1y", "sh_l1z")

    def domain(self) -> Domain:
        return Domain.HDR

    def channels(self) -> int:
        return 3

    def texture_names(self) -> dict[str, str]:
        return {"composite": self.composite} if self.composite is not None else {}

    @property
    def sh(self) -> bool:
        """Whether SH L1 terms are written."""
        return bool(self.sh_l1x or self.sh_l1y or self.sh_l1z)

    leak_threshold: float = Field(default=0.5, gt=0, le=1)
    """A texel whose first rays hit back faces more often than this sits inside geometry: it is invalid
    and filled from its valid neighbours."""

    @model_validator(mode="after")
    def _directional(self) -> LightmapMap:
        if self.output_quantity == "directional" and not self.direction:
            raise ValueError("output_quantity: directional needs `direction:`, the path of the direction map")
        terms = {"sh_l1x": self.sh_l1x, "sh_l1y": self.sh_l1y, "sh_l1z": self.sh_l1z}
        if self.output_quantity == "sh_l1" and not all(terms.values()):
            lacking = ", ".join(k for k, v in terms.items() if not v)
            raise ValueError(f"output_quantity: sh_l1 needs {lacking}, the paths of its band-1 terms")
        for key, path in terms.items():
            if path and not path.lower().endswith(".exr"):
                raise ValueError(f"{key} holds signed HDR values: write it as .exr, not {path!r}")
        if self.output_quantity == "sh_l1" and self.composite is not None:
            raise ValueError("composite multiplies one irradiance; sh_l1 writes terms, not an irradiance")
        return self

    denoise: bool = False
    """Denoise with Intel Open Image Denoise (PyPI pyoidn) when installed, guided by albedo and normal."""

    seed: Seed = 0
    """Seed of the paths' random numbers."""

    # What is made of the traced light and where it goes: entries differing in these alone share one
    # trace of the mesh. Every other setting, a new one too, is part of the trace's key.
    PRESENTATION: ClassVar[frozenset[str]] = frozenset(
        {
            "type",
            "output",
            "encoding",
            "pixel_type",
            "compression",
            "output_quantity",
            "composite",
            "exposure",
            "preview",
            "denoise",
            "direction",
            "sh_l1x",
            "sh_l1y",
            "sh_l1z",
        }
    )

    def transport_key(self) -> str:
        """The settings the light transport depends on (a JSON string): the trace is shared under it."""
        settings = self.model_dump(mode="json", exclude=set(self.PRESENTATION))
        return json.dumps({**settings, "directions": bool(self.direction), "sh": self.sh}, sort_keys=True)


# Light maps are linear HDR color: EXR keeps them linear, 8/16-bit previews are sRGB-encoded.
@map_type(
    "lightmap",
    LightmapMap,
    is_color=True,
    needs_rays=True,
    extras={"preview": "color", "direction": "data", "sh_l1x": "data", "sh_l1y": "data", "sh_l1z": "data"},
    material_slot=lambda spec: "lightmap",
    preview=lambda spec: "lightmap",
    margin_mode="adjacent_faces",
    warmup=({"samples": 2, "bounces": 1},),
)
def bake_lightmap_map(surface: Surface, ctx: BakeContext, spec: LightmapMap) -> Outputs:
    """Irradiance, radiosity or a composite with a base texture; (N, 3) linear HDR, plus validity."""
    from texbake.bake.ao import offset_normals
    from texbake.bake.denoise import denoise_lightmap
    from texbake.bake.lightmap import bake_lightmap

    assert ctx.scene is not None and ctx.face_normals is not None and ctx.shading is not None  # ray maps get all three
    # Entries that differ only in what they make of the light share one trace, kept per mesh under the
    # settings of the light transport (LightmapMap.transport_key).
    transport = spec.transport_key()
    if transport not in ctx.memo.traces:
        ctx.memo.traces[transport] = bake_lightmap(
            surface,
            ctx.scene,
            ctx.shading,
            offset_normals(surface, ctx.face_normals),
            ctx.job.lights,
            samples=spec.samples,
            bounces=spec.bounces,
            russian_roulette=spec.russian_roulette,
            leak_threshold=spec.leak_threshold,
            seed=spec.seed,
            directions=bool(spec.direction),
            sh=spec.sh,
            base_dir=ctx.base_dir,
            working=ctx.job.color.working_space,
            ocio=ctx.job.color.config,
            mesh=ctx.mesh,
        )
    result = ctx.memo.traces[transport]
    irradiance = result.irradiance
    if spec.denoise:
        irradiance = denoise_lightmap(irradiance, surface, result.valid)
    scale = 2.0**spec.exposure
    albedo = (
        as_rgb(evaluate_surface(ctx.albedo, surface, ctx))
        if (spec.preview or spec.output_quantity == "radiosity")
        else None
    )
    if spec.output_quantity == "sh_l1":
        values = result.sh[:, 0]  # the band-0 term E0
        if spec.denoise:
            values = denoise_lightmap(values, surface, result.valid)
    elif spec.composite is not None:
        values = irradiance * as_rgb(evaluate_surface(ctx.job.textures[spec.composite], surface, ctx))
    elif spec.output_quantity == "radiosity":
        values = irradiance * albedo
    else:
        values = irradiance
    out: Outputs = {"output": (values * scale).astype(np.float32), "valid": result.valid}
    if spec.preview:
        out["preview"] = (irradiance * albedo * scale).astype(np.float32)
    for axis, key in enumerate(("sh_l1x", "sh_l1y", "sh_l1z")):
        if getattr(spec, key):
            out[key] = (result.sh[:, 1 + axis] * scale).astype(np.float32)
    if spec.direction:
        # World direction and directionality; integer files hold the direction as n * 0.5 + 0.5.
        integer = not spec.direction.lower().endswith(".exr")  # extra outputs take their format's default type
        d = result.direction.astype(np.float32).copy()
        if integer:
            d[:, :3] = d[:, :3] * 0.5 + 0.5
        out["direction"] = d
    return out
