"""Wrap modes: what lies outside an image (the sampling kernels apply them; texbake.textures.sampling)."""

from __future__ import annotations

from enum import Enum


class Wrap(str, Enum):  # noqa: UP042 - str(Wrap.X) stays as it was
    """What lies outside the image along one axis."""

    REPEAT = "repeat"
    MIRROR = "mirror"
    CLAMP = "clamp"
    BORDER = "border"
