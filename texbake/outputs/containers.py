"""Engine-ready texture files: MIP-mapped, tiled, GPU-compressed. One registered writer per file format.

A texture is written in three steps, whatever the format:
1. its stored values are decoded to values that may be filtered (sRGB -> scene-linear for color,
   n * 0.5 + 0.5 -> unit vectors for normals);
2. the MIP chain is made by the map's rule (texbake.outputs.mips);
3. every level is encoded for the file (8-bit color as sRGB, HDR color linear, data as it is) and the
   format's writer stores it.

Formats (TEXTURE_FORMATS, by file extension):
- `tx`, and `exr`/`tif` with mips: tiled and MIP-mapped for offline renderers, by OIIO's make_texture
  (maketx) for data and scene-linear color; maketx filters what the file stores, so display-encoded
  (8-bit sRGB) color, normals and IDs get texbake's own chain;
- `dds`: BCn blocks (DX10 header);
- `ktx2`: Basis Universal (etc1s, uastc) or BCn blocks;
- `image`: any other OIIO format (PNG, TIFF, JPEG, TGA, ...): level 0, or every level in tiled TIFF.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from texbake.domains import CODEC_STORAGE, Domain, StorageProblem, default_codec, plan
from texbake.errors import JobError
from texbake.io.blocks import BLOCK_CODECS, QUALITY, compress_levels
from texbake.io.color import DATA, LINEAR, SRGB, convert, is_scene_linear
from texbake.io.dds import dds_bytes
from texbake.io.images import INTEGER_TYPES
from texbake.io.ktx2 import BASIS_CODECS, basis_ktx2_bytes, block_ktx2_bytes
from texbake.outputs.mips import MIP_RULES, WRAPS, mip_chain, resample, toksvig_roughness
from texbake.registry import registrar
from texbake.threads import workers

CODECS = (*BASIS_CODECS, *BLOCK_CODECS)
"""Every GPU codec by name."""


@dataclass(frozen=True)
class TextureSettings:
    """How a texture file is made (`encoding:` of a map, or `texbake texture convert`'s options).

    Attributes
    ----------
    mips : bool
        Write the whole MIP chain (formats that hold one).
    codec : str or None
        GPU codec for DDS/KTX2 (CODECS); None picks by the data: bc7 / uastc for color, bc5 for
        normals in DDS, bc4 for one channel, bc6h for HDR color.
    quality : str
        Encoder effort: fast, basic or slow.
    filtername : str
        OIIO filter for the MIP levels (lanczos3, box, ...).
    wrap : str
        How levels are filtered across the edges: clamp, repeat, mirror or black (WRAPS).
    tile : int
        Tile size of TX/EXR/TIFF textures.
    alpha_cutoff : float or None
        Alpha-test cutoff whose coverage every level keeps.
    zstd : int or None
        Zstandard level of UASTC KTX2 files (None: none).
    colorspace : str or None
        Color space of a TX/EXR color texture (maketx --colorconvert); default scene-linear.
    constant_color_detect, monochrome_detect, fixnan, unpremult : bool
        maketx's options of the same names (fixnan: NaNs replaced by their 3x3 neighbourhood's mean).
    size : (width, height) or None
        Resize level 0 first, by the data's rule (`texbake texture convert --resize`).
    """

    mips: bool = True
    codec: str | None = None
    quality: str = "basic"
    filtername: str = "lanczos3"
    wrap: str = "clamp"
    tile: int = 64
    alpha_cutoff: float | None = None
    zstd: int | None = 18
    colorspace: str | None = None
    constant_color_detect: bool = False
    monochrome_detect: bool = False
    fixnan: bool = False
    unpremult: bool = False
    size: tuple[int, int] | None = None


@dataclass(frozen=True)
class TextureImage:
    """A texture's level 0 and how to read it.

    Attributes
    ----------
    pixels : (H, W, C) float
        Stored values, row 0 at the top.
    colorspace : str
        Their color space (texbake.io.color names; `Raw` for data).
    rule : str
        MIP rule (color, normal, data, nearest).
    normal_encoded : bool
        Normals are stored as n * 0.5 + 0.5 (integer files) rather than as n.
    metadata : dict
        File attributes (TX/EXR/TIFF/PNG keep them).
    ocio_config : str or None
    levels : tuple of (h, w, C) float
        Precomputed MIP levels, finest first (level 0 = `pixels`), stored as they are instead of filtered.
    domain : Domain or None
        The value domain (texbake.domains); default: from `rule` (normal: tangent-space vectors).
    pixel_type : str or None
        Pixel type of TX / TIFF / EXR files; default: by the data (uint8, half for HDR).
    """

    pixels: np.ndarray
    colorspace: str
    rule: str
    normal_encoded: bool = True
    metadata: dict[str, str] = field(default_factory=dict)
    ocio_config: str | None = None
    levels: tuple[np.ndarray, ...] = ()
    domain: Domain | None = None
    pixel_type: str | None = None

    def value_domain(self) -> Domain:
        """Its value domain: the one given, else the rule's (scene-linear color is HDR)."""
        if self.domain is not None:
            return self.domain
        if self.rule == "color":
            hdr = self.colorspace != DATA and is_scene_linear(self.colorspace, self.ocio_config)
            return Domain.HDR if hdr else Domain.COLOR
        return {"normal": Domain.TANGENT_VECTOR, "nearest": Domain.ID}.get(self.rule, Domain.UNIT)


@dataclass(frozen=True)
class TextureFormat:
    """A texture file format: its writer and what it can hold."""

    write: Callable[[Path, TextureImage, TextureSettings], dict[str, str]]
    """write(path, image, settings) -> facts for the summary (codec, levels, color space)."""
    extensions: tuple[str, ...]
    codecs: tuple[str, ...] = ()


GPU_FORMATS = ("tx", "dds", "ktx2")
"""Formats that are textures by nature: a map written to one is MIP-mapped without asking."""

TEXTURE_FORMATS: dict[str, TextureFormat] = {}
"""Every texture file format by name."""

texture_format = registrar(TEXTURE_FORMATS, TextureFormat)
"""@texture_format(name, extensions=..., codecs=...): register the decorated writer as format `name`."""


def settings_of(encoding: Any) -> TextureSettings:
    """TextureSettings from a map's `encoding:` (a config TextureEncoding), or the defaults for None."""
    if encoding is None:
        return TextureSettings()
    return TextureSettings(
        mips=encoding.mips,
        codec=encoding.codec,
        quality=encoding.quality,
        filtername=encoding.filter,
        wrap=encoding.wrap,
        tile=encoding.tile,
        alpha_cutoff=encoding.alpha_cutoff,
        zstd=encoding.zstd,
    )


def format_of(path: str | Path) -> str:
    """The texture format a file name asks for (`image` for every plain OIIO format)."""
    suffix = Path(path).suffix.lower()
    for name, fmt in TEXTURE_FORMATS.items():
        if suffix in fmt.extensions:
            return name
    return "image"


def pick_codec(fmt: str, image: TextureImage, settings: TextureSettings) -> str:
    """The codec a DDS/KTX2 file gets: the one asked for, else by its value domain (texbake.domains), and
    a JobError where the codec would lose the values (object-space normals in BC5, IDs in BCn, ...)."""
    channels = image.pixels.shape[2]
    codec = settings.codec or default_codec(f".{fmt}", image.value_domain(), channels)
    try:
        plan(image.value_domain(), CODEC_STORAGE[codec], channels)
    except StorageProblem as exc:
        raise JobError(f"codec '{codec}': {exc}") from None
    return codec


def settings_problem(path: str | Path, channels: int, rule: str, settings: TextureSettings) -> str | None:
    """What is wrong with writing a texture of `channels` channels to `path` with `settings`, or None."""
    from texbake.io.ktx2 import BASIS_EXTRA, basis_available

    fmt = format_of(path)
    codecs = TEXTURE_FORMATS[fmt].codecs if fmt in TEXTURE_FORMATS else ()
    if settings.codec in BASIS_CODECS and not basis_available():
        return f"{BASIS_EXTRA}, or choose a BCn codec (--codec bc7)"
    if settings.codec and settings.codec not in codecs:
        allowed = f"'{fmt}' files take {', '.join(codecs)}" if codecs else f"'{Path(path).suffix}' files take no codec"
        return f"codec '{settings.codec}' cannot be written to {Path(path).name}: {allowed}"
    if rule not in MIP_RULES:
        return f"unknown MIP rule '{rule}' (choose from {', '.join(MIP_RULES)})"
    if settings.wrap not in WRAPS:
        return f"unknown wrap '{settings.wrap}' (choose from {', '.join(WRAPS)})"
    if settings.quality not in QUALITY:
        return f"unknown quality '{settings.quality}' (choose from {', '.join(QUALITY)})"
    if settings.codec == "bc4" and channels > 1 or settings.codec == "bc5" and channels > 3:
        return f"codec '{settings.codec}' stores {BLOCK_CODECS[settings.codec].channels} channel(s), the map has {channels}"
    if settings.alpha_cutoff is not None and channels not in (2, 4):
        return f"alpha_cutoff needs an alpha channel; the map has {channels} channel(s)"
    return None


# -- Decode, filter, encode ----------------------------------------------------------------------------


def _decoded(image: TextureImage) -> np.ndarray:
    """Level 0 as values that may be filtered: linear color, unit normals, data as stored."""
    pixels = np.asarray(image.pixels, np.float32)
    if image.rule == "color" and image.colorspace != DATA:
        return convert(pixels, image.colorspace, LINEAR, image.ocio_config)
    if image.rule == "normal":
        n = pixels.copy()
        if image.normal_encoded:
            n[..., :3] = n[..., :3] * 2.0 - 1.0
        length = np.linalg.norm(n[..., :3], axis=-1, keepdims=True)
        n[..., :3] = np.where(length > 1e-8, n[..., :3] / np.maximum(length, 1e-8), [0.0, 0.0, 1.0])
        return n
    return pixels


def _encoded(level: np.ndarray, image: TextureImage, colorspace: str, unorm: bool) -> np.ndarray:
    """A filtered level as the file stores it: color in `colorspace`, normals as n * 0.5 + 0.5 if `unorm`."""
    if image.rule == "color" and image.colorspace != DATA:
        return level if colorspace == LINEAR else convert(level, LINEAR, colorspace, image.ocio_config)
    if image.rule == "normal" and unorm:
        out = level.copy()
        out[..., :3] = out[..., :3] * 0.5 + 0.5
        return out
    return level


def levels(
    image: TextureImage, settings: TextureSettings, colorspace: str, unorm: bool | None = None
) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """Every level as stored in `colorspace` (color) or as data, finest first, and the normals' lengths.

    Normals are stored as n * 0.5 + 0.5 when `unorm` (files of unsigned values always), raw when not;
    None keeps the input's own encoding.
    """
    if image.levels:
        return list(image.levels if settings.mips else image.levels[:1]), None
    top = _decoded(image)
    if settings.size and settings.size != (top.shape[1], top.shape[0]):
        top = resample(top, settings.size, image.rule, filtername=settings.filtername, wrap=settings.wrap)
    chain, lengths = mip_chain(
        top,
        image.rule,
        filtername=settings.filtername,
        wrap=settings.wrap,
        count=None if settings.mips else 1,
        alpha_cutoff=settings.alpha_cutoff,
    )
    keep = image.normal_encoded if unorm is None else unorm
    return [_encoded(level, image, colorspace, keep) for level in chain], lengths


def toksvig_levels(image: TextureImage, settings: TextureSettings, roughness: float | np.ndarray) -> list[np.ndarray]:
    """The roughness chain a normal map's spread widens (Toksvig), (h, w, 1) per level."""
    if image.rule != "normal":
        raise JobError("Toksvig roughness needs a normal map (kind normal)")
    top = _decoded(image)
    if settings.size and settings.size != (top.shape[1], top.shape[0]):
        # Resized as data (not renormalized): the spread the resize averages away counts from level 0.
        top = resample(top, settings.size, "data", filtername=settings.filtername, wrap=settings.wrap)
    _, lengths = mip_chain(
        top, "normal", filtername=settings.filtername, wrap=settings.wrap, count=None if settings.mips else 1
    )
    return [r[..., None] for r in toksvig_roughness(lengths or [], roughness)]


# -- Formats -------------------------------------------------------------------------------------------


def _gpu_levels(image: TextureImage, settings: TextureSettings, codec: str) -> tuple[list[np.ndarray], bool]:
    """Levels for a GPU codec and whether they are sRGB: 8-bit color is stored sRGB, HDR linear."""
    hdr = BLOCK_CODECS[codec].hdr if codec in BLOCK_CODECS else False
    srgb = image.rule == "color" and image.colorspace != DATA and not hdr
    colorspace = SRGB if srgb else LINEAR
    chain, _ = levels(image, settings, colorspace, unorm=True)  # GPU blocks hold [0, 1]
    if codec == "bc5" and image.rule == "normal":
        chain = [level[..., :2] for level in chain]  # X and Y; shaders rebuild Z
    return chain, srgb


@texture_format("dds", extensions=(".dds",), codecs=tuple(BLOCK_CODECS))
def _dds(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """DDS of BCn blocks."""
    codec = pick_codec("dds", image, settings)
    chain, srgb = _gpu_levels(image, settings, codec)
    blocks = compress_levels(chain, codec, settings.quality, workers())
    h, w = chain[0].shape[:2]
    _write_bytes(path, dds_bytes(blocks, w, h, codec, srgb))
    return {"codec": codec, "levels": str(len(chain)), "transfer": "sRGB" if srgb else "linear"}


@texture_format("ktx2", extensions=(".ktx2",), codecs=CODECS)
def _ktx2(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """KTX2 of Basis Universal (etc1s, uastc) or BCn blocks."""
    codec = pick_codec("ktx2", image, settings)
    chain, srgb = _gpu_levels(image, settings, codec)
    h, w = chain[0].shape[:2]
    if codec in BASIS_CODECS:
        rgba = [_rgba8(level) for level in chain]
        data = basis_ktx2_bytes(rgba, codec, srgb, settings.quality, settings.zstd, workers())
    else:
        blocks = compress_levels(chain, codec, settings.quality, workers())
        data = block_ktx2_bytes(blocks, w, h, codec, srgb, color=image.value_domain() in (Domain.COLOR, Domain.HDR))
    _write_bytes(path, data)
    return {"codec": codec, "levels": str(len(chain)), "transfer": "sRGB" if srgb else "linear"}


def _rgba8(level: np.ndarray) -> np.ndarray:
    """(h, w, C) [0, 1] values as (h, w, 4) uint8: gray spread over RGB, alpha opaque if missing."""
    q = (np.clip(level, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    c = q.shape[2]
    out = np.full(q.shape[:2] + (4,), 255, np.uint8)
    out[..., :3] = q[..., :3] if c >= 3 else q[..., :1]
    if c in (2, 4):
        out[..., 3] = q[..., c - 1]
    return out


@texture_format("tx", extensions=(".tx",))
def _tx(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """Tiled MIP-mapped TIFF by OIIO's make_texture (maketx)."""
    return _offline(path, image, settings)


@texture_format("exr", extensions=(".exr",))
def _exr(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """OpenEXR: tiled and MIP-mapped by make_texture with mips, else a scanline image."""
    if not settings.mips:
        return _plain(path, image, settings)
    return _offline(path, image, settings)


@texture_format("image", extensions=())
def _image(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """Any other OIIO format: level 0 (PNG, JPEG, TGA), or tiled MIP-mapped TIFF with mips."""
    if settings.mips and path.suffix.lower() in (".tif", ".tiff"):
        return _offline(path, image, settings)
    return _plain(path, image, replace(settings, mips=False))


def _plain(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """Level 0 through write_image, in the input's own encoding."""
    from texbake.io.images import write_image

    integer = path.suffix.lower() in (".png", ".jpg", ".jpeg", ".tga", ".bmp", ".webp", ".tif", ".tiff")
    colorspace = _stored_space(image, settings, integer)
    pixel_type = image.pixel_type if image.pixel_type and not integer else ("uint8" if integer else "half")
    chain, _ = levels(image, replace(settings, mips=False), colorspace, unorm=True if integer else None)
    tag = colorspace if image.rule == "color" else DATA
    write_image(path, chain[0], pixel_type=pixel_type, colorspace=tag, metadata=image.metadata)
    return {"codec": "", "levels": "1", "transfer": tag}


def _stored_space(image: TextureImage, settings: TextureSettings, integer: bool) -> str:
    """Color space color is stored in: the one asked for, else sRGB in integer files, linear in float ones."""
    if image.colorspace == DATA or image.rule != "color":
        return DATA
    return settings.colorspace or (SRGB if integer else LINEAR)


def _offline(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """TX / EXR / TIFF textures. maketx filters what the file stores, so it makes the levels of data and
    of scene-linear color; display-encoded color (8-bit sRGB), normals and IDs get texbake's chain."""
    hdr = image.rule == "color" and is_scene_linear(image.colorspace, image.ocio_config)
    exr = path.suffix.lower() == ".exr"
    if image.pixel_type is not None and not (exr and image.pixel_type in INTEGER_TYPES):
        pixel_type = image.pixel_type  # as the map asks (EXR holds no integer texels)
    else:
        pixel_type = "uint8" if not exr and not hdr and settings.colorspace is None else "half"
    integer = pixel_type in INTEGER_TYPES
    colorspace = _stored_space(image, settings, integer)
    unorm = True if integer else None  # integer files hold n * 0.5 + 0.5; float ones keep the input's
    tag = colorspace if image.rule == "color" else DATA
    started = time.time()
    display = image.rule == "color" and colorspace != DATA and not is_scene_linear(colorspace, image.ocio_config)
    if image.rule in ("normal", "nearest") or display or image.levels:
        from texbake.io.images import write_mipmapped

        chain, _ = levels(image, settings, colorspace, unorm)
        meta = {**image.metadata, "wrapmodes": _wrapmodes(settings.wrap), "oiio:ColorSpace": tag}
        write_mipmapped(path, chain, pixel_type=pixel_type, metadata=meta, tile=settings.tile, sha1=True)
        count = len(chain)
    else:
        from texbake.io.images import make_texture

        chain, _ = levels(image, replace(settings, mips=False), colorspace, unorm)
        options: dict[str, str | int] = {
            "maketx:filtername": settings.filtername,
            "maketx:constant_color_detect": int(settings.constant_color_detect),
            "maketx:monochrome_detect": int(settings.monochrome_detect),
            "maketx:fixnan": "box3" if settings.fixnan else "none",
            "maketx:unpremult": int(settings.unpremult),
            "wrapmodes": _wrapmodes(settings.wrap),
            "oiio:ColorSpace": tag,
        }
        count = make_texture(
            path, chain[0], pixel_type=pixel_type, tile=settings.tile, options=options, metadata=image.metadata
        )
    _fix_timestamps(path, started)
    return {"codec": "", "levels": str(count), "transfer": tag}


def _wrapmodes(wrap: str) -> str:
    """OIIO's `wrapmodes` attribute for a wrap name."""
    name = {"clamp": "clamp", "repeat": "periodic", "mirror": "mirror", "black": "black"}[wrap]
    return f"{name},{name}"


_TIMESTAMP = re.compile(rb"\d{4}:\d\d:\d\d \d\d:\d\d:\d\d")


def _fix_timestamps(path: Path, started: float) -> None:
    """Blank the write time OIIO's TIFF writer stamps on lower MIP levels (DateTime, XMP CreateDate).

    The same pixels then give the same bytes. Only stamps of this write's seconds are touched, replaced
    by the same number of characters (TIFF tags point at them by offset).
    """
    if path.suffix.lower() not in (".tx", ".tif", ".tiff"):
        return
    ended = time.time()
    stamps = {
        time.strftime("%Y:%m:%d %H:%M:%S", time.localtime(t)).encode() for t in range(int(started) - 1, int(ended) + 2)
    }
    data = path.read_bytes()
    fixed = _TIMESTAMP.sub(lambda m: b"0000:00:00 00:00:00" if m.group(0) in stamps else m.group(0), data)
    if fixed != data:
        path.write_bytes(fixed)


def _write_bytes(path: Path, data: bytes) -> None:
    """Write a file as it is (atomicity is the caller's: texbake.io.atomic)."""
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise JobError(f"{path}: cannot write: {exc.strerror or exc}") from None


def write_texture(path: Path, image: TextureImage, settings: TextureSettings) -> dict[str, str]:
    """Write `image` to `path` in the format its extension names; returns the summary's facts."""
    from texbake.io.images import refuse_nonfinite

    refuse_nonfinite(path, image.pixels)  # no format gets NaN or Inf (GPU encoders make garbage of them)
    return TEXTURE_FORMATS[format_of(path)].write(path, image, settings)


def describe(info: dict[str, str]) -> str:
    """One line of facts about a written texture (codec, levels, transfer)."""
    parts = [info["codec"]] if info.get("codec") else []
    parts.append(f"{info['levels']} level{'s' if info['levels'] != '1' else ''}")
    parts.append(info.get("transfer", ""))
    return ", ".join(p for p in parts if p)
