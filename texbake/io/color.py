"""Color conversion through OpenColorIO: the only place PyOpenColorIO is imported.

The working space is scene-linear Rec.709 (`lin_rec709`). 8/16-bit images are
sRGB-encoded (`srgb_texture`) unless declared otherwise. The config is, in
order: an explicit file, `$OCIO`, OCIO's built-in default config.

OIIO's everyday names are accepted where the config lacks them (ALIASES): `linear`
(lin_rec709), `sRGB` (srgb_texture), `raw` (Raw), and `Rec709`: Rec.709 primaries with
the Rec.709 camera OETF, made as an OCIO color space (ExponentWithLinearTransform,
gamma 1/0.45, offset 0.099, to lin_rec709) when the config has lin_rec709 but no Rec709.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from texbake.errors import ConfigError

LINEAR = "lin_rec709"
SRGB = "srgb_texture"
DATA = "Raw"  # tag of data maps: never color-converted
BUILTIN_CONFIG = "ocio://default"


# OIIO's common color space names -> the names to look up instead, when the config has none of its own.
ALIASES = {"linear": LINEAR, "Linear": LINEAR, "sRGB": SRGB, "srgb": SRGB, "raw": DATA, "Raw": DATA, "rec709": "Rec709"}
REC709 = "Rec709"


@functools.lru_cache(maxsize=8)
def _config(source: str) -> Any:
    import PyOpenColorIO as ocio

    try:
        if source == BUILTIN_CONFIG:
            config = ocio.Config.CreateFromBuiltinConfig("default")
        else:
            config = ocio.Config.CreateFromFile(source)
    except (ocio.Exception, ocio.ExceptionMissingFile, UnicodeDecodeError, OSError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        named = f"$OCIO={source}" if source == os.environ.get("OCIO") else source  # the variable, when it named it
        raise ConfigError(f"{named}: cannot load OCIO config: {detail}") from None
    _add_rec709(config)
    return config


def _add_rec709(config: Any) -> None:
    """Give a config that has lin_rec709 but no `Rec709` the Rec.709 OETF space (OIIO's `Rec709`)."""
    import PyOpenColorIO as ocio

    if config.getColorSpace(REC709) is not None or config.getColorSpace(LINEAR) is None:
        return
    # The scene reference: the scene-referred space with no transform of its own.
    reference = next(
        (
            cs.getName()
            for cs in config.getColorSpaces()
            if cs.getReferenceSpaceType() == ocio.REFERENCE_SPACE_SCENE
            and not cs.isData()
            and cs.getTransform(ocio.COLORSPACE_DIR_TO_REFERENCE) is None
            and cs.getTransform(ocio.COLORSPACE_DIR_FROM_REFERENCE) is None
        ),
        None,
    )
    if reference is None:
        return
    decode = ocio.GroupTransform()
    decode.appendTransform(ocio.ExponentWithLinearTransform(gamma=[1 / 0.45] * 3 + [1.0], offset=[0.099] * 3 + [0.0]))
    decode.appendTransform(ocio.ColorSpaceTransform(src=LINEAR, dst=reference))
    space = ocio.ColorSpace(ocio.REFERENCE_SPACE_SCENE, REC709)
    space.setDescription("Rec.709 primaries, Rec.709 camera OETF (added by texbake as OIIO's Rec709)")
    space.setTransform(decode, ocio.COLORSPACE_DIR_TO_REFERENCE)
    config.addColorSpace(space)


def resolve(name: str, config: Any) -> str | None:
    """The config's own name for `name` (a name, an alias, or one of ALIASES), or None."""
    for candidate in (name, ALIASES.get(name)):
        if candidate is not None and (cs := config.getColorSpace(candidate)) is not None:
            return str(cs.getName())
    return None


def config_source(path: str | None = None) -> str:
    """The OCIO config to use: `path`, else `$OCIO`, else the built-in one."""
    return path or os.environ.get("OCIO") or BUILTIN_CONFIG


def colorspace_problem(name: str, config: str | None = None) -> str | None:
    """Why `name` is not a color space (or alias) of the OCIO config, or None; the config must load."""
    source = config_source(config)
    cfg = _config(source)
    if resolve(name, cfg) is not None:
        return None
    names = [cs.getName() for cs in cfg.getColorSpaces()]
    import difflib

    spellings = names + [a for cs in cfg.getColorSpaces() for a in cs.getAliases()] + list(ALIASES)
    close = difflib.get_close_matches(name, spellings, n=1, cutoff=0.5)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"unknown color space '{name}'{hint} (known: {', '.join(names)}; and OIIO's {', '.join(sorted(ALIASES))})"


@functools.lru_cache(maxsize=64)
def is_scene_linear(name: str, config: str | None = None) -> bool:
    """True when `name` is a scene-linear space by the config's own `encoding` (HDR color, no transfer curve)."""
    cfg = _config(config_source(config))
    real = resolve(name, cfg)
    space = cfg.getColorSpace(real) if real else None
    return space is not None and not space.isData() and space.getEncoding() == "scene-linear"


@functools.lru_cache(maxsize=64)
def _processor(source: str, src: str, dst: str) -> Any:
    import PyOpenColorIO as ocio

    config = _config(source)
    resolved = []
    for name in (src, dst):
        real = resolve(name, config)
        if real is None:
            names = [cs.getName() for cs in config.getColorSpaces()]
            raise ConfigError(f"unknown color space '{name}' in OCIO config '{source}' (known: {', '.join(names)})")
        resolved.append(real)
    try:
        return config.getProcessor(*resolved).getDefaultCPUProcessor()
    except ocio.Exception as exc:
        raise ConfigError(f"no OCIO conversion from '{src}' to '{dst}': {exc}") from None


def convert(pixels: np.ndarray, src: str, dst: str, config: str | None = None) -> np.ndarray:
    """Convert color channels from `src` to `dst`.

    Parameters
    ----------
    pixels : (..., C) float array
        C = 1 (gray), 2 (gray + alpha), 3 (RGB) or 4 (RGBA). Alpha is never converted.
    src, dst : str
        OCIO color space names or aliases.

    Returns
    -------
    (..., C) float32 array, a new array.
    """
    out = np.array(pixels, dtype=np.float32, copy=True, order="C")
    if src == dst:
        return out
    cpu = _processor(config_source(config), src, dst)
    channels = out.shape[-1]
    if channels == 3:
        _apply(cpu, out.reshape(-1, 3))  # in place: the copy above is contiguous
    elif channels > 3:
        rgb = np.ascontiguousarray(out[..., :3]).reshape(-1, 3)
        _apply(cpu, rgb)
        out[..., :3] = rgb.reshape(out.shape[:-1] + (3,))
    else:
        # Gray: convert as a neutral RGB triple and keep one channel.
        gray = np.repeat(out[..., :1].reshape(-1, 1), 3, axis=1)
        _apply(cpu, gray)
        out[..., 0] = gray[:, 0].reshape(out.shape[:-1])
    return out


# Pixels per OCIO call: cache-sized blocks, converted on every core (each pixel on its own: same result).
_BLOCK = 1 << 18


def _apply(cpu: Any, rgb: np.ndarray) -> None:
    """Run an OCIO CPU processor over (N, 3) contiguous float32 RGB in place, in blocks on all cores."""
    if len(rgb) <= _BLOCK:
        cpu.applyRGB(rgb)
        return
    from concurrent.futures import ThreadPoolExecutor

    blocks = [rgb[i : i + _BLOCK] for i in range(0, len(rgb), _BLOCK)]
    with ThreadPoolExecutor(max(1, len(os.sched_getaffinity(0)))) as pool:
        list(pool.map(cpu.applyRGB, blocks))


def as_rgb(values: np.ndarray) -> np.ndarray:
    """(..., C) values as (..., 3) RGB: the first three channels, or gray repeated (C < 3)."""
    return values[..., :3] if values.shape[-1] >= 3 else np.repeat(values[..., :1], 3, axis=-1)


def distinct_colors(n: int, soft: float = 0.0) -> np.ndarray:
    """(n, 3) linear RGB colors well apart in hue (golden-ratio steps); the same for the same index.

    `soft` in [0, 1) blends them toward white (pastels for previews).
    """
    h = (np.arange(n) * 0.618033988749895 + 0.1) % 1.0
    k = (np.array([5.0, 3.0, 1.0])[None, :] + h[:, None] * 6) % 6
    rgb = 1 - 0.75 * np.clip(np.minimum(k, 4 - k), 0, 1)
    return ((rgb**2.2) * (1 - soft) + soft).astype(np.float32)
