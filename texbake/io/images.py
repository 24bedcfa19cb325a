"""Image files through OpenImageIO: the only place OpenImageIO is imported.

OIIO reports errors through `has_error`/`geterror()` instead of raising; this
adapter turns every one into an exception that names the file. Arrays are
(H, W, C) with row 0 at the top of the image, as stored in files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from texbake.errors import InputError, JobError
from texbake.io import nonfinite

# Pixel type names in the config -> OIIO type names.
_OIIO_TYPES = {"uint8": "uint8", "uint16": "uint16", "half": "half", "float": "float"}
INTEGER_TYPES = ("uint8", "uint16")


@dataclass(frozen=True)
class ImageInfo:
    """What a file says about itself.

    Attributes
    ----------
    width, height, channels : int
    pixel_type : str
        OIIO type name of the stored pixels (uint8, uint16, half, float, ...).
    channel_names : tuple of str
    colorspace : str or None
        Color space the file declares (`oiio:ColorSpace`), if any.
    metadata : dict
        Every other attribute OIIO reads.
    """

    path: Path
    format_name: str
    width: int
    height: int
    channels: int
    pixel_type: str
    channel_names: tuple[str, ...]
    colorspace: str | None
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def is_float(self) -> bool:
        """True when the stored pixels are floating point (half, float, double)."""
        return self.pixel_type in ("half", "float", "double")


def _oiio() -> Any:
    import OpenImageIO as oiio

    return oiio


def _spec_info(path: Path, format_name: str, spec: Any) -> ImageInfo:
    metadata = {}
    for attr in spec.extra_attribs:
        try:
            metadata[attr.name] = attr.value
        except Exception:  # noqa: BLE001 - an attribute type python cannot show
            metadata[attr.name] = "<unreadable>"
    colorspace = metadata.pop("oiio:ColorSpace", None)
    return ImageInfo(
        path=path,
        format_name=format_name,
        width=spec.width,
        height=spec.height,
        channels=spec.nchannels,
        pixel_type=str(spec.format),
        channel_names=tuple(spec.channelnames),
        colorspace=colorspace,
        metadata=metadata,
    )


def read_info(path: str | Path) -> ImageInfo:
    """Header of an image file, without reading its pixels."""
    oiio = _oiio()
    p = Path(path)
    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        raise InputError(f"{p}: cannot open image: {oiio.geterror() or 'unknown format'}")
    try:
        return _spec_info(p, inp.format_name(), inp.spec())
    finally:
        inp.close()


def read_image(path: str | Path, straight_alpha: bool = False) -> tuple[np.ndarray, ImageInfo]:
    """Read the first subimage as float32 (`straight_alpha`: colors not multiplied by alpha, as stored
    in PNG and TIFF; OIIO's default associates them).

    Returns
    -------
    pixels : (H, W, C) float32
        Integer files are normalized to [0, 1]; values are as stored (no color conversion).
    info : ImageInfo
    """
    oiio = _oiio()
    p = Path(path)
    config = oiio.ImageSpec()
    if straight_alpha:
        config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(p), config)
    if inp is None:
        raise InputError(f"{p}: cannot open image: {oiio.geterror() or 'unknown format'}")
    try:
        info = _spec_info(p, inp.format_name(), inp.spec())
        pixels = inp.read_image(0, 0, 0, info.channels, "float")
        if pixels is None or inp.has_error:
            raise InputError(f"{p}: cannot read pixels: {inp.geterror()}")
    finally:
        inp.close()
    pixels = np.asarray(pixels, dtype=np.float32).reshape(info.height, info.width, info.channels)
    if info.is_float:  # NaN and Inf: refused, repaired or kept (texbake.io.nonfinite)
        pixels = nonfinite.checked(pixels, p)
    return pixels, info


def refuse_nonfinite(path: str | Path, pixels: np.ndarray) -> None:
    """A JobError when `pixels` hold NaN or Inf texbake would write (unless the run keeps them)."""
    if nonfinite.current() == "keep":
        return
    found = nonfinite.first_nonfinite(np.asarray(pixels))
    if found is not None:
        count, (x, y) = found
        raise JobError(f"{path}: would store {count} non-finite texel(s) (NaN or Inf), the first at x={x}, y={y}")


def channel_names(channels: int) -> tuple[str, ...]:
    """Conventional channel names for 1-4 channels."""
    return {1: ("Y",), 2: ("Y", "A"), 3: ("R", "G", "B"), 4: ("R", "G", "B", "A")}[channels]


def write_image(
    path: str | Path,
    pixels: np.ndarray,
    *,
    pixel_type: str,
    compression: str | None = None,
    colorspace: str | None = None,
    metadata: Mapping[str, str | int] | None = None,
) -> None:
    """Write an image file; OIIO converts float pixels to the stored type (atomicity: texbake.io.atomic).

    Parameters
    ----------
    pixels : (H, W, C) float array
        Row 0 is the top row. For integer types, values are clamped to [0, 1]
        and rounded to the nearest step.
    pixel_type : {'uint8', 'uint16', 'half', 'float'}
    compression : str, optional
        Passed to the writer (EXR: zip, piz, dwaa, ...).
    colorspace : str, optional
        Recorded as `oiio:ColorSpace` (PNG writers also tag sRGB files).
    metadata : dict of str
        Extra string attributes (texbake version, config hash, ...).
    """
    oiio = _oiio()
    p = Path(path)
    data = np.ascontiguousarray(pixels, dtype=np.float32)
    if data.ndim == 2:
        data = data[..., None]
    refuse_nonfinite(p, data)
    height, width, channels = data.shape
    spec = oiio.ImageSpec(width, height, channels, _OIIO_TYPES[pixel_type])
    spec.channelnames = channel_names(channels)
    if compression:
        spec.attribute("compression", compression)
    if colorspace:
        spec.attribute("oiio:ColorSpace", colorspace)
    # No write time: the same pixels give the same bytes.
    spec.attribute("DateTime", "")
    if channels in (2, 4):
        # texbake's alpha is straight (unassociated): OIIO would otherwise divide colors by it in PNG and TIFF.
        spec.attribute("oiio:UnassociatedAlpha", 1)
    _write(p, spec, data, metadata)


def _write(p: Path, spec: Any, data: np.ndarray, metadata: Mapping[str, str | int] | None) -> None:
    """Write (H, W, C) float32 `data` to `p` with OIIO's writer for its extension, `spec` plus `metadata`
    as attributes, and check the file reads back whole."""
    oiio = _oiio()
    for key, value in (metadata or {}).items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(p))
    if out is None:
        oiio.geterror()  # clear OIIO's global error: it names no more than the extension
        raise JobError(f"{p}: no image writer for '{p.suffix}' files")
    if not out.open(str(p), spec):
        raise JobError(f"{p}: cannot write image: {out.geterror()}")
    ok = out.write_image(data)
    ok = out.close() and ok
    if not ok:
        raise JobError(f"{p}: cannot write image: {out.geterror()}")
    _verify_written(p, data.shape[0])


def write_layers(
    path: str | Path,
    layers: Sequence[tuple[str, Sequence[str], np.ndarray, str]],
    *,
    compression: str | None = None,
    metadata: Mapping[str, str | int] | None = None,
) -> None:
    """Write a single-part EXR whose channels are named layers (`albedo.R`, `N.X`, ...), as Nuke, Houdini
    and OIIO group them by prefix.

    Parameters
    ----------
    layers : list of (name, channel names, (H, W, C) float pixels, pixel type 'half' or 'float')
        One entry per layer, all of one size; a layer's channels are stored as `name.channel`.
    """
    oiio = _oiio()
    p = Path(path)
    names = [f"{name}.{c}" for name, channels, _, _ in layers for c in channels]
    formats = [_OIIO_TYPES[pixel_type] for _, channels, _, pixel_type in layers for _ in channels]
    data = np.ascontiguousarray(np.concatenate([pixels for _, _, pixels, _ in layers], axis=2), dtype=np.float32)
    refuse_nonfinite(p, data)
    height, width, count = data.shape
    spec = oiio.ImageSpec(width, height, count, oiio.FLOAT)
    spec.channelnames = tuple(names)
    spec.channelformats = tuple(formats)
    if compression:
        spec.attribute("compression", compression)
    spec.attribute("DateTime", "")  # no write time: the same pixels give the same bytes
    _write(p, spec, data, metadata)


def texture_hints(top: np.ndarray, software: str | None = None) -> dict[str, str]:
    """What maketx records of a texture's level 0 (H, W, C), which OIIO's ImageCache and TextureSystem read:
    `oiio:SHA-1` (duplicate textures are loaded once), `oiio:AverageColor`, `oiio:ConstantColor` (one color),
    and a `Software` naming OpenImageIO first, without which the ImageCache ignores the other three
    (imagecache.cpp: `from_maketx`)."""
    oiio = _oiio()
    data = np.ascontiguousarray(top, dtype=np.float32)
    flat = data.reshape(-1, data.shape[-1])
    mean = flat.astype(np.float64).mean(axis=0)
    hints = {
        "oiio:SHA-1": oiio.ImageBufAlgo.computePixelHashSHA1(oiio.ImageBuf(data)),
        "oiio:AverageColor": ",".join(f"{v:.9g}" for v in mean),
    }
    if (flat == flat[0]).all():
        hints["oiio:ConstantColor"] = ",".join(f"{v:.9g}" for v in flat[0])
    # TIFF keeps them as maketx writes them: `key=value` words of the ImageDescription.
    return {
        **hints,
        "ImageDescription": " ".join(f"{k}={v}" for k, v in hints.items()),
        "Software": f"OpenImageIO {oiio.__version__}" + (f" ({software})" if software else ""),
    }


def write_mipmapped(
    path: str | Path,
    levels: list[np.ndarray],
    *,
    pixel_type: str = "half",
    metadata: dict[str, str] | None = None,
    tile: int = 64,
    sha1: bool = False,
) -> None:
    """Write a tiled, MIP-mapped file (OpenEXR, or TIFF/.tx) with the given levels, finest first, each half the last.

    sha1 : bool
        Record what maketx records (texture_hints): level 0's `oiio:SHA-1`, `oiio:AverageColor` and, for
        one color, `oiio:ConstantColor`.
    levels : list of (H, W, C) float arrays, row 0 at the top. OpenEXR's chain halves each side
        (rounding down, at least 1) until both are 1; levels missing at its end are box averages of
        the last given.
    """
    levels = list(levels)
    for level in levels:
        refuse_nonfinite(path, level)
    while max(levels[-1].shape[:2]) > 1:
        last = levels[-1]
        fy, fx = (2 if last.shape[0] > 1 else 1), (2 if last.shape[1] > 1 else 1)
        h, w = last.shape[0] // fy, last.shape[1] // fx
        levels.append(last[: fy * h, : fx * w].reshape(h, fy, w, fx, -1).mean(axis=(1, 3)))
    oiio = _oiio()
    p = Path(path)
    out = oiio.ImageOutput.create("tiff" if p.suffix.lower() == ".tx" else str(p))  # .tx: maketx's tiled TIFF
    mode_next = "AppendMIPLevel" if out is not None and out.supports("mipmap") else "AppendSubimage"
    # TIFF holds the levels as subimages (as maketx writes them), read back as MIP levels of one texture.
    if out is None or not (out.supports("mipmap") or out.supports("multiimage") and out.supports("tiles")):
        oiio.geterror()
        raise JobError(f"{p}: '{p.suffix}' files cannot hold MIP levels (write .exr, or name levels with {{level}})")
    attributes = dict(metadata or {})
    if sha1:
        attributes.update(texture_hints(levels[0], attributes.get("Software")))
    for i, level in enumerate(levels):
        data = np.ascontiguousarray(level, dtype=np.float32)
        height, width, channels = data.shape
        spec = oiio.ImageSpec(width, height, channels, _OIIO_TYPES[pixel_type])
        spec.channelnames = channel_names(channels)
        spec.tile_width = spec.tile_height = tile
        spec.attribute("compression", "zip")
        spec.attribute("textureformat", "Plain Texture")  # OIIO's EXR writer makes MIP levels only for textures
        spec.attribute("openexr:roundingmode", 0)
        spec.attribute("DateTime", "")
        for key, value in attributes.items():
            spec.attribute(key, value)
        mode = "Create" if i == 0 else mode_next
        if not out.open(str(p), spec, mode) or not out.write_image(data):
            msg = out.geterror()
            out.close()
            raise JobError(f"{p}: cannot write MIP level {i}: {msg}")
    if not out.close():
        raise JobError(f"{p}: cannot write image: {out.geterror()}")
    del out
    # Whole when its last level reads back (OpenEXR writes levels in order).
    inp = oiio.ImageInput.open(str(p))
    whole = inp is not None and inp.seek_subimage(0, len(levels) - 1)
    whole = whole and inp.read_image(0, len(levels) - 1, 0, -1, "float") is not None
    if inp is not None:
        inp.geterror()
        inp.close()
    oiio.geterror()
    if not whole:
        raise JobError(f"{p}: cannot write image: the file came out truncated (disk full or file size limit?)")


def make_texture(
    path: str | Path,
    pixels: np.ndarray,
    *,
    pixel_type: str,
    tile: int = 64,
    options: Mapping[str, str | int] | None = None,
    metadata: Mapping[str, str] | None = None,
) -> int:
    """A tiled, MIP-mapped texture by OIIO's make_texture (what maketx and `oiiotool --otex` run).

    Parameters
    ----------
    pixels : (H, W, C) float
        Level 0, row 0 at the top; maketx filters every level from it.
    options : dict
        maketx's configuration attributes (`maketx:filtername`, `wrapmodes`, ...).

    Returns
    -------
    int
        MIP levels written.
    """
    oiio = _oiio()
    p = Path(path)
    data = np.ascontiguousarray(pixels, dtype=np.float32)
    refuse_nonfinite(p, data)
    height, width, channels = data.shape
    src = oiio.ImageBuf(oiio.ImageSpec(width, height, channels, "float"))
    src.set_pixels(oiio.ROI(0, width, 0, height), data)
    src.specmod().channelnames = channel_names(channels)
    if channels in (2, 4):
        src.specmod().alpha_channel = channels - 1
    config = oiio.ImageSpec(width, height, channels, _OIIO_TYPES[pixel_type])
    config.tile_width = config.tile_height = tile
    config.attribute("DateTime", "")
    attributes = {**(options or {}), **(metadata or {})}
    attributes.update(texture_hints(data, str(attributes.get("Software", "")) or None))
    for key, value in attributes.items():
        config.attribute(key, value)
    if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, src, str(p), config):
        raise JobError(f"{p}: cannot make texture: {oiio.geterror()}")
    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        raise JobError(f"{p}: cannot write image: {oiio.geterror()}")
    count = 0
    while inp.seek_subimage(0, count):
        count += 1
    whole = inp.read_image(0, count - 1, 0, -1, "float") is not None
    inp.geterror()
    inp.close()
    oiio.geterror()
    if not whole:
        raise JobError(f"{p}: cannot write image: the file came out truncated (disk full or file size limit?)")
    return count


# The last 12 bytes of every whole PNG: the IEND chunk.
_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _verify_written(path: Path, height: int) -> None:
    """Make sure the file is whole: OIIO's writers can miss a failed write (a full disk, a file-size
    limit) and report success on a truncated file.

    PNG must end with its IEND chunk; other formats must give back their last scanline.
    """
    oiio = _oiio()
    if path.suffix.lower() == ".png":
        with path.open("rb") as f:
            f.seek(0, 2)
            whole = f.tell() >= len(_PNG_END) and (f.seek(-len(_PNG_END), 2) or True) and f.read() == _PNG_END
    else:
        inp = oiio.ImageInput.open(str(path))
        whole = inp is not None
        if inp is not None:
            whole = inp.read_scanline(height - 1, 0, "float") is not None and not inp.has_error
            inp.geterror()
            inp.close()
        oiio.geterror()
    if not whole:
        raise JobError(f"{path}: cannot write image: the file came out truncated (disk full or file size limit?)")


def downsample_half(pixels: np.ndarray) -> np.ndarray:
    """The next mip level: (H, W, C) -> (ceil(H/2), ceil(W/2), C), box-filtered by OIIO."""
    height, width = pixels.shape[:2]
    return resize(pixels, max(1, (width + 1) // 2), max(1, (height + 1) // 2), "box")


RESIZE_FILTERS = ("box", "triangle", "gaussian", "catmull-rom", "mitchell", "lanczos3", "blackman-harris")
"""OIIO filters `resize` takes (by OIIO's names)."""


def resize(pixels: np.ndarray, width: int, height: int, filtername: str = "lanczos3") -> np.ndarray:
    """OIIO's ImageBufAlgo.resize of an (H, W, C) image to width x height with a named filter.

    Texels beyond the edges are OIIO's (clamped); callers pad the image first for other wraps.
    """
    oiio = _oiio()
    h0, w0, channels = pixels.shape
    src = oiio.ImageBuf(oiio.ImageSpec(w0, h0, channels, "float"))
    src.set_pixels(oiio.ROI(0, w0, 0, h0), np.ascontiguousarray(pixels, dtype=np.float32))
    dst = oiio.ImageBufAlgo.resize(src, filtername=filtername, roi=oiio.ROI(0, width, 0, height, 0, 1, 0, channels))
    if dst.has_error:
        raise JobError(f"resize to {width}x{height}: {dst.geterror()}")
    return np.asarray(dst.get_pixels("float"), dtype=np.float32).reshape(height, width, channels)


def resample_to(pixels: np.ndarray, width: int, height: int, interpolate: bool = True) -> np.ndarray:
    """OIIO's ImageBufAlgo.resample of an (H, W, C) image to width x height (bilinear)."""
    oiio = _oiio()
    h0, w0, channels = pixels.shape
    src = oiio.ImageBuf(oiio.ImageSpec(w0, h0, channels, "float"))
    src.set_pixels(oiio.ROI(0, w0, 0, h0), np.ascontiguousarray(pixels, dtype=np.float32))
    dst = oiio.ImageBufAlgo.resample(src, interpolate=interpolate, roi=oiio.ROI(0, width, 0, height, 0, 1, 0, channels))
    if dst.has_error:
        raise JobError(f"resample to {width}x{height}: {dst.geterror()}")
    return np.asarray(dst.get_pixels("float"), dtype=np.float32).reshape(height, width, channels)


def fit_text(text: str, width: int, size: int = 16) -> str:
    """`text` shortened with an ellipsis until OIIO draws it within `width` pixels at `size`."""
    oiio = _oiio()

    def fits(t: str) -> bool:
        roi = oiio.ImageBufAlgo.text_size(t, size, "")
        return not roi.defined or roi.width <= width

    if fits(text):
        return text
    lo, hi = 0, len(text)  # the longest prefix that fits with "..." after it
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(text[:mid] + "...") else (lo, mid - 1)
    return text[:lo] + "..."


def draw_text(
    pixels: np.ndarray, labels: list[tuple[int, int, str]], size: int = 16, color=(1.0, 1.0, 1.0)
) -> np.ndarray:
    """A copy of an (H, W, 3) image with each (x, y, text) drawn by OIIO (baseline at row y), in one pass."""
    oiio = _oiio()
    height, width, channels = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(width, height, channels, "float"))
    buf.set_pixels(oiio.ROI(0, width, 0, height), np.ascontiguousarray(pixels, dtype=np.float32))
    for x, y, text in labels:
        if not oiio.ImageBufAlgo.render_text(buf, x, y, text, size, "", tuple(color[:channels])):
            raise JobError(f"cannot draw text '{text}': {buf.geterror()}")
    return np.asarray(buf.get_pixels("float"), dtype=np.float32).reshape(height, width, channels)
