"""Light schema: what every light shares, and the table of light types' config models.

Each light type is one module in texbake/raytrace/kinds/ (its model and its sampler), registered
here (texbake.raytrace.lights.light_type); `texbake.config.schema.job_model` makes the union of
`lights:` from the table.

Units: radiance L in W/(m^2 sr) (area lights, sky), intensity I in W/sr
(point, spot), irradiance E in W/m^2 (sun, measured perpendicular to it);
`color` multiplies them. Lengths are the mesh's units. Directions need not
be unit length. The sky's `up` is +Y by default (OBJ and glTF assets).
"""

from __future__ import annotations

from typing import Any, get_args

import numpy as np
from pydantic import model_validator

from texbake.config.base import StrictModel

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


LIGHT_MODELS: dict[str, type[Animated]] = {}
"""Every light type's config model by its `type:` name, in the order they registered."""


def register_model(name: str, model: type[Animated]) -> None:
    """Make `model` the config of light type `name` (its `type` field must be `Literal[name]`)."""
    if get_args(model.model_fields["type"].annotation) != (name,):
        raise TypeError(f"{model.__name__}.type must be Literal[{name!r}] to register as light type {name!r}")
    LIGHT_MODELS[name] = model
