"""Config nodes of environment maps: conversions of files (`bake.envmaps`) and probes baked from the scene
(`bake.probes`), and the environment sources lights and texture nodes read."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, model_validator

from texbake.config.base import Seed, StrictModel
from texbake.config.inputs import EnvPath

# The names of texbake.envmap's registries (tests/test_registry.py keeps them equal).
ProjectionName = Literal[
    "latlong", "cube", "mirrorball", "angular", "dualparaboloid", "octahedral", "octahedral_equal_area"
]
LayoutName = Literal["faces", "hcross", "vcross", "strip", "vstrip", "envcube"]
ConventionName = Literal["opengl", "gltf", "threejs", "directx", "unity", "unreal"]
LatlongName = Literal["khronos", "oiio"]
FilterName = Literal["irradiance", "ggx", "sh9"]

# Probe sizes and sample counts a typo cannot push into hours.
MAX_ENV_SIZE = 8192


class EnvSourceSpec(StrictModel):
    """An environment map file and how it sits in the world (a bare path is shorthand for `{path: ...}`)."""

    path: EnvPath
    """The file (`{face}` for six cube faces, px nx py ny pz nz, or a dual paraboloid's front and back)."""

    projection: ProjectionName | None = None
    """Its projection; default: from its metadata, else its aspect ratio (2:1 lat-long, 4:3 / 3:4 cross,
    6:1 / 1:6 strip, 3:2 envcube). Square images need it named."""

    layout: LayoutName | None = None
    """Cube layout of a one-image cube (default: from the aspect ratio); `faces` with `{face}` in the path."""

    convention: ConventionName = "opengl"
    """Cube convention the file was made for (face orientation and handedness; docs/envmaps.md)."""

    up: Literal["y", "z"] = "y"
    """The world axis of the map's pole."""

    rotation: float = 0.0
    """Turns the map about its pole, degrees."""

    latlong: LatlongName | None = None
    """A lat-long file's orientation: `khronos` (+X at the center, as glTF's IBL tools, three.js and
    Blender read it) or `oiio` (+Z at the center, as OIIO, RenderMan, Filament and Godot read it); default: the
    job's target's (docs/targets.md)."""

    colorspace: str | None = None
    """Color space of the file (default: linear for float files, sRGB for 8/16-bit ones)."""


class EnvOutputSpec(StrictModel):
    """Where an environment map is written, in which projection, and the filtered maps beside it."""

    output: str
    """Output file (.exr, .hdr, .png, .tif): `{face}` for separate cube faces (px nx py ny pz nz);
    filters add `_irradiance`, `_sh9.json` and `_ggx.exr` to its stem."""

    projection: ProjectionName = "cube"
    """Output projection."""

    size: int = Field(default=256, ge=1, le=MAX_ENV_SIZE)
    """Face height in texels (a lat-long's is half its width)."""

    layout: LayoutName | None = None
    """Cube layout of the output (default: six files with `{face}` in the name, else a horizontal cross)."""

    convention: ConventionName | None = None
    """Cube convention of the output (default: the job's target's; KTX2 cubes always OpenGL's)."""

    latlong: LatlongName | None = None
    """Orientation of a lat-long output: `khronos` or `oiio` (default: the job's target's; docs/targets.md)."""

    filters: list[FilterName] = []
    """Filtered maps written beside it: `irradiance` (cosine-convolved map), `ggx` (prefiltered mip chain for
    split-sum IBL), `sh9` (irradiance spherical harmonics, JSON)."""

    irradiance_size: int = Field(default=32, ge=1, le=1024)
    """Face size of the irradiance map."""

    irradiance_method: Literal["sh9", "exact"] = "sh9"
    """Irradiance from the SH9 coefficients, or by brute-force cosine convolution."""

    ggx_samples: int = Field(default=1024, ge=1, le=65536)
    """Importance samples per texel of every GGX level."""

    roughness_mapping: Literal["linear", "quadratic", "filament", "unity"] | None = None
    """How GGX mip m of L maps to roughness r, t = m / (L - 1): linear r = t, quadratic r = t^2, filament
    t = r (2 - r), unity t = r (1.7 - 0.7 r); default: the job's target's (docs/targets.md)."""

    ggx_output: str | None = None
    """One file set per GGX level, `{level}` in the name (and `{face}`), instead of one MIP-mapped EXR."""

    clamp: float | None = Field(default=None, gt=0)
    """Limit every channel to this value before converting."""

    sun_threshold: float | None = Field(default=None, gt=0)
    """Take texels brighter than this (luminance) out as a sun, reported with its direction and irradiance."""

    @model_validator(mode="after")
    def _layout_is_for_cubes(self) -> EnvOutputSpec:
        if self.layout is not None and self.projection != "cube":
            raise ValueError(f"layout '{self.layout}' lays out cube faces, the projection is {self.projection}")
        if self.layout == "faces" and "{face}" not in self.output:
            raise ValueError(f"output '{self.output}': six cube faces need {{face}} in the name, or a one-image layout")
        return self


def _as_source(value: object) -> object:
    return {"path": value} if isinstance(value, str) else value


EnvSource = Annotated[EnvSourceSpec, BeforeValidator(_as_source)]


class EnvmapStep(EnvOutputSpec):
    """An environment map file converted (and filtered) as a step of the job."""

    input: EnvSource
    """The environment map to read."""


class ProbeSpec(EnvOutputSpec):
    """An environment probe ray-traced from a point of the job's scene: its meshes with their albedo and
    emission, and its lights, with the same path tracing as light maps."""

    at: tuple[float, float, float]
    """Where the probe sits, world units."""

    samples: int = Field(default=64, ge=1, le=65536)
    """Paths per probe texel (each through a jittered point of the texel)."""

    bounces: int = Field(default=2, ge=0, le=64)
    """Bounces after the first hit (0: the hits lit directly only)."""

    russian_roulette: int = Field(default=3, ge=1)
    """Bounce from which paths are randomly ended, with probability 1 - sqrt(throughput) (Cycles' rule;
    the survivors are weighted up)."""

    seed: Seed = 0
    """Seed of the paths' random numbers."""
