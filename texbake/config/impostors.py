"""Config nodes of impostors and billboards (`bake.impostors`): views of the job's meshes baked into atlases."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from texbake.config.base import Seed, StrictModel

ImpostorMap = Literal["albedo", "normal", "depth", "ao"]


class ImpostorSpec(StrictModel):
    """An impostor or billboard of the job's meshes: orthographic views from many directions, one atlas per map."""

    mesh: str | None = None
    """The mesh to view, by its name; default: every mesh of the job together (`{mesh}` is then the only
    mesh's name, or `scene`)."""

    layout: Literal["octahedral", "hemi_octahedral", "billboard"] = "octahedral"
    """Frame directions: an N x N octahedral grid over the sphere (Cigolle et al. 2014, as UE's
    ImpostorBaker and Amplify Impostors), over the upper hemisphere, or a billboard's side views."""

    frames: int = Field(default=12, ge=2, le=64)
    """Frames per side of the octahedral grid (N x N frames in all)."""

    frame_placement: Literal["vertices", "centers"] | None = None
    """Where frames sit on the octahedral square: on its grid's vertices, s = i / (N - 1) (Amplify
    Impostors, UE's ImpostorBaker: the corners and the hemi atlas's horizon are frames), or at cell centers,
    s = (i + 1/2) / N; default: the job's target's (docs/targets.md)."""

    billboard_views: Literal["sides", "single", "crossed"] = "sides"
    """Billboard frames: 8 side views around +Y and one from the top (a 3 x 3 atlas), one front view,
    or two crossed views (front and side)."""

    frame_size: int = Field(default=256, ge=8, le=4096)
    """Texels per side of each frame."""

    supersample: int = Field(default=2, ge=1, le=8)
    """Rays per pixel along each axis: alpha is their coverage."""

    maps: list[ImpostorMap] = ["albedo", "normal"]
    """Atlases to write: albedo (RGB, alpha = coverage), normal (world normal n/2 + 1/2, depth in alpha
    when `depth` is listed too), depth (alone: one channel), ao (ambient occlusion of the hits)."""

    normal_space: Literal["world", "view"] = "world"
    """Normals in world space, or in each frame's view space (x right, y up, z toward the camera)."""

    ao_samples: int = Field(default=32, ge=1, le=4096)
    """Rays per hit for the `ao` atlas."""

    seed: Seed = 0
    """Seed of the AO rays."""

    output: str
    """Atlas path template: `{map}` (albedo, normal, depth, ao) and `{mesh}` are filled; PNG (sRGB albedo,
    data otherwise) or EXR."""

    metadata: str | None = None
    """The JSON for the shader (frame directions and bases, bounds, depth scale); default: the output
    with `{map}` = `impostor` and a .json suffix."""

    mesh_output: str | None = None
    """Billboards: also write a GLB of quads textured with the albedo atlas (alpha-masked)."""

    @model_validator(mode="after")
    def _named_maps(self) -> ImpostorSpec:
        if len(self.maps) > 1 and "{map}" not in self.output:
            raise ValueError(f"output '{self.output}': several maps need {{map}} in the name")
        if self.mesh_output is not None and self.layout != "billboard":
            raise ValueError("mesh_output is written for billboards (layout: billboard)")
        if not self.maps:
            raise ValueError("maps: list at least one of albedo, normal, depth, ao")
        return self
