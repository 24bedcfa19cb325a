"""`texbake texture convert`: one image file to an engine- or renderer-ready texture file."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from texbake.errors import ConfigError, InputError
from texbake.io.atomic import OutputSet
from texbake.io.color import DATA, LINEAR, SRGB, colorspace_problem
from texbake.outputs.containers import TextureImage, TextureSettings, settings_problem, toksvig_levels, write_texture

# Float copies of level 0 a conversion holds at its peak (pixels, decoded, level chain, writer's buffer).
_COPIES = 6


@dataclass(frozen=True)
class ConvertRequest:
    """One conversion.

    Attributes
    ----------
    source, output : str
    kind : str or None
        MIP rule (color, normal, data, nearest); default: from the file's texbake metadata, else color
        for 3-4 channels and data for 1-2.
    colorspace : str or None
        The source's color space; default: the file's own tag, else sRGB for integer files and linear
        for float files.
    toksvig : str or None
        Also write the roughness a normal map's spread adds per level (Toksvig) to this file.
    roughness : float
        Base perceptual roughness for `toksvig`.
    """

    source: str
    output: str
    settings: TextureSettings
    kind: str | None = None
    colorspace: str | None = None
    toksvig: str | None = None
    roughness: float = 0.0
    ocio_config: str | None = None


def _rule(request: ConvertRequest, channels: int, metadata: dict[str, Any]) -> str:
    """The MIP rule of the source: asked for, else texbake's map type, else by channel count."""
    if request.kind:
        return request.kind
    from texbake.bake.maps import MAP_KINDS

    kind = MAP_KINDS.get(str(metadata.get("texbake:map", "")))
    return kind.rule() if kind else ("color" if channels >= 3 else "data")


def load(request: ConvertRequest) -> TextureImage:
    """The source image and how to filter it; every problem a ConfigError naming the file or option."""
    from texbake.io.images import read_image, read_info
    from texbake.io.nonfinite import policy
    from texbake.pipeline.budget import available_memory

    # An input that does not open, or would not fit, is refused before any work (exit 2, as `validate`).
    try:
        header = read_info(request.source)
        need = header.width * header.height * max(header.channels, 4) * 4 * _COPIES
        if need > available_memory():
            raise ConfigError(
                f"{request.source}: {header.width}x{header.height}x{header.channels} needs about "
                f"{need / 2**30:.1f} GiB to convert, this process may use {available_memory() / 2**30:.1f} GiB"
            )
        # NaN and Inf are refused, or with --fixnan repaired from their neighbours before any level is made.
        with policy("repair" if request.settings.fixnan else "refuse"):
            pixels, info = read_image(request.source, straight_alpha=True)
    except InputError as exc:
        raise ConfigError(str(exc)) from None
    rule = _rule(request, info.channels, info.metadata)
    if request.colorspace:
        problem = colorspace_problem(request.colorspace, request.ocio_config)
        if problem:
            raise ConfigError(f"--colorspace: {problem}")
    colorspace = request.colorspace or info.colorspace or (LINEAR if info.is_float else SRGB)
    if rule != "color":
        colorspace = DATA
    elif colorspace_problem(colorspace, request.ocio_config):
        colorspace = LINEAR if info.is_float else SRGB  # a tag the config does not know: the default
    # Normals in integer files are n * 0.5 + 0.5; in float files, as texbake writes them, n itself.
    encoded = not info.is_float or str(info.metadata.get("texbake:normal_encoding", "")) == "n*0.5+0.5"
    meta = {k: str(v) for k, v in info.metadata.items() if k.startswith("texbake:")}
    return TextureImage(np.asarray(pixels), colorspace, rule, encoded, meta, request.ocio_config)


def check(request: ConvertRequest, image: TextureImage) -> None:
    """Refuse settings the output cannot take (ConfigError naming the option)."""
    problem = settings_problem(request.output, image.pixels.shape[2], image.rule, request.settings)
    if problem:
        raise ConfigError(f"--output '{request.output}': {problem}")
    if request.toksvig and image.rule != "normal":
        raise ConfigError(f"--toksvig: {request.source} is not a normal map (give --kind normal if it is one)")


def convert(request: ConvertRequest, image: TextureImage, outputs: OutputSet) -> list[dict[str, Any]]:
    """Write the texture (and its Toksvig roughness) into `outputs`; one report per file."""
    h, w, c = image.pixels.shape
    w, h = request.settings.size or (w, h)
    info = write_texture(outputs.path(request.output), image, request.settings)
    reports = [{"path": request.output, "width": w, "height": h, "channels": c, "kind": image.rule, **info}]
    if request.toksvig:
        chain = toksvig_levels(image, request.settings, request.roughness)
        # The roughness levels are Toksvig's, not filtered roughness: each level is written as computed.
        rough = TextureImage(chain[0], DATA, "data", metadata={"texbake:map": "roughness"}, levels=tuple(chain))
        info = write_texture(outputs.path(request.toksvig), rough, request.settings)
        reports.append({"path": request.toksvig, "width": w, "height": h, "channels": 1, "kind": "toksvig", **info})
    return reports
