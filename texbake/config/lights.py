"""Light schema: the job's `lights:` list, each with a `type`.

Units: radiance L in W/(m^2 sr) (area lights, sky), intensity I in W/sr
(point, spot), irradiance E in W/m^2 (sun, measured perpendicular to it);
`color` multiplies them. Lengths are the mesh's units. Directions need not
be unit length. The sky's `up` is +Y by default (OBJ and glTF assets).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, model_validator

from texbake.config.base import Direction, StrictModel
from texbake.config.envmaps import LayoutName, ProjectionName
from texbake.config.inputs import EnvPath

Color = tuple[float, float, float]
Vec3 = tuple[float, float, float]


class Animated(StrictModel):
    """What every light has: keyframes of its values over time."""

    animate: list[dict[str, Any]] | None = None
    """Keyframes: `[{frame: 1, position: [0, 2, 0]}, {frame: 24, position: [2, 2, 0], intensity: 10}]`.
    At `bake.frame` (`texbake bake --frames`), each keyed value is interpolated linearly between the
    keys around that frame (held before the first and after the last); directions are renormalized.
    Numbers and vectors can be keyed (position, direction, intensity, irradiance, radiance, color, ...)."""

    @model_validator(mode="after")
    def _keys(self) -> Any:
        for i, key in enumerate(self.animate or ()):
            if not isinstance(key.get("frame"), (int, float)) or isinstance(key.get("frame"), bool):
                raise ValueError(f"animate[{i}]: each key needs a `frame` number")
            fields = set(key) - {"frame"}
            unknown = sorted(f for f in fields if f not in type(self).model_fields or f in ("type", "animate"))
            if unknown:
                raise ValueError(f"animate[{i}]: '{unknown[0]}' is not a value of a {getattr(self, 'type', '')} light")
            for f in fields:
                if isinstance(getattr(self, f), str) or getattr(self, f) is None:
                    raise ValueError(f"animate[{i}]: '{f}' cannot be keyed (only numbers and vectors)")
            # Each key's values must be valid values of the light.
            type(self).model_validate({**self.model_dump(exclude={"animate"}), **{f: key[f] for f in fields}})
        return self

    def at(self, frame: float) -> Any:
        """The light with its keyed values at `frame`."""
        keys = sorted(self.animate or (), key=lambda k: k["frame"])
        if not keys:
            return self
        values: dict[str, Any] = {}
        for field in sorted({f for k in keys for f in k if f != "frame"}):
            track = [(float(k["frame"]), k[field]) for k in keys if field in k]
            values[field] = _interpolate(track, frame)
            if field == "direction":  # keyed directions turn: renormalized
                v = np.asarray(values[field], dtype=np.float64)
                values[field] = tuple((v / (np.linalg.norm(v) or 1.0)).tolist())
        return type(self).model_validate({**self.model_dump(exclude={"animate"}), **values})


def _interpolate(track: list[tuple[float, Any]], frame: float) -> Any:
    """A keyed value at `frame`: linear between the keys around it, held outside them."""
    if frame <= track[0][0]:
        return track[0][1]
    if frame >= track[-1][0]:
        return track[-1][1]
    for (f0, v0), (f1, v1) in zip(track, track[1:]):
        if f0 <= frame <= f1:
            t = 0.0 if f1 == f0 else (frame - f0) / (f1 - f0)
            a, b = np.asarray(v0, dtype=np.float64), np.asarray(v1, dtype=np.float64)
            out = a + (b - a) * t
            return tuple(out.tolist()) if out.ndim else float(out)
    return track[-1][1]


class PointLight(Animated):
    """An isotropic point light."""

    type: Literal["point"]
    """Light type."""

    position: Vec3
    """Where it is."""

    intensity: float = Field(default=1.0, ge=0)
    """Radiant intensity, W/sr: irradiance I cos(theta) / r^2 at distance r."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


class SpotLight(PointLight):
    """A point light restricted to a cone, with a smooth edge."""

    type: Literal["spot"]  # type: ignore[assignment]  # narrows the parent's literal
    """Light type."""

    direction: Direction
    """The cone's axis."""

    angle: float = Field(default=45.0, gt=0, le=180)
    """Full cone angle in degrees: nothing outside it."""

    blend: float = Field(default=0.15, ge=0, le=1)
    """Share of the cone (from its edge inward) over which the light fades in."""


class SunLight(Animated):
    """A distant directional light (optionally a disc of finite angular size, for soft shadows)."""

    type: Literal["sun"]
    """Light type."""

    direction: Direction
    """Direction the light travels (from the sun toward the scene)."""

    irradiance: float = Field(default=1.0, ge=0)
    """Irradiance on a surface facing the sun, W/m^2."""

    angle: float = Field(default=0.0, ge=0, le=90)
    """Angular diameter in degrees (the real sun: 0.53); 0 gives hard shadows."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


class RectLight(Animated):
    """A one-sided rectangular area light; it emits toward edge_u x edge_v."""

    type: Literal["rect"]
    """Light type."""

    center: Vec3
    """Center of the rectangle."""

    edge_u: Vec3
    """One full edge vector."""

    edge_v: Vec3
    """The other full edge vector; the light faces edge_u x edge_v."""

    @model_validator(mode="after")
    def _area(self) -> RectLight:
        u, v = self.edge_u, self.edge_v
        cross = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        if max(abs(c) for c in cross) == 0.0:
            raise ValueError("edge_u and edge_v are parallel or zero: the rectangle has no area")
        return self

    radiance: float = Field(default=1.0, ge=0)
    """Emitted radiance, W/(m^2 sr)."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


class DiskLight(Animated):
    """A one-sided disc area light."""

    type: Literal["disk"]
    """Light type."""

    center: Vec3
    """Center of the disc."""

    normal: Direction
    """Side it emits toward."""

    radius: float = Field(gt=0)
    """Disc radius."""

    radiance: float = Field(default=1.0, ge=0)
    """Emitted radiance, W/(m^2 sr)."""

    color: Color = (1.0, 1.0, 1.0)
    """Linear RGB tint."""


class SkyLight(Animated):
    """Light from every direction: a constant color, a gradient, or an HDR latitude-longitude image."""

    type: Literal["sky"]
    """Light type."""

    color: Color = (1.0, 1.0, 1.0)
    """Constant radiance (or, with `horizon`, the zenith's), linear RGB, W/(m^2 sr)."""

    horizon: Color | None = None
    """Radiance at the horizon: the sky blends from it to `color` at the zenith."""

    ground: Color | None = None
    """Radiance below the horizon (default: the horizon's, or the constant color)."""

    image: EnvPath | None = None
    """HDR environment image (EXR/HDR) in any projection, importance-sampled; overrides the colors."""

    projection: ProjectionName | None = None
    """The image's projection (default: from its metadata or aspect ratio, as `texbake envmap` reads it)."""

    layout: LayoutName | None = None
    """Cube layout of a one-image cube (default: from the aspect ratio)."""

    colorspace: str | None = None
    """Color space of the image (default: linear for float files)."""

    strength: float = Field(default=1.0, ge=0)
    """Multiplies the sky's radiance."""

    up: Direction = (0.0, 1.0, 0.0)
    """The zenith direction."""

    rotation: float = 0.0
    """Turns the image about `up`, degrees: a direction d reads the unturned image at d turned by
    +rotation about `up` (right-hand rule)."""

    latlong: Literal["khronos", "oiio"] | None = None
    """A lat-long image's orientation: `khronos` (+X at the center, as Blender's world and glTF's IBL
    tools read it) or `oiio` (+Z at the center, as OIIO, RenderMan, Filament and Godot read it); default: the
    job's target's (docs/targets.md)."""


Light = Annotated[Union[PointLight, SpotLight, SunLight, RectLight, DiskLight, SkyLight], Field(discriminator="type")]
