"""Environment maps on disk: projections and cube layouts detected or given, read into EnvMaps and written.

Cube layouts (faces always in OpenGL's orientation, texbake.envmap.projections):
- faces: six files, `{face}` in the path standing for px nx py ny pz nz;
- hcross (4:3):  +Y above; -X +Z +X -Z across; -Y below;
- vcross (3:4):  +Y; -X +Z +X; -Y; -Z turned 180 degrees at the bottom;
- strip (6:1):   +X -X +Y -Y +Z -Z left to right; vstrip (1:6) top to bottom;
- envcube (3:2): OIIO's maketx --envcube layout: +X +Y +Z over -X -Y -Z.
A dual paraboloid is two files (`{face}`: front back) or one 2:1 image, front on the left.
Detection from the aspect ratio follows cmgen: 2:1 lat-long, 4:3 / 3:4 crosses, 6:1 / 1:6 strips,
3:2 envcube; square images need the projection named (mirror ball, angular, octahedral are all 1:1).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from texbake.config.inputs import FACE_NAMES, PARABOLOID_NAMES, source_files
from texbake.envmap.image import EnvMap
from texbake.envmap.projections import PROJECTIONS, get, oriented
from texbake.errors import ConfigError, InputError
from texbake.io import nonfinite
from texbake.io.atomic import OutputSet
from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import read_image, write_image

# Cube layouts in one image: (columns, rows) and, per face, (column, row, quarter turns).
CUBE_LAYOUTS: dict[str, tuple[tuple[int, int], tuple[tuple[int, int, int], ...]]] = {
    "hcross": ((4, 3), ((2, 1, 0), (0, 1, 0), (1, 0, 0), (1, 2, 0), (1, 1, 0), (3, 1, 0))),
    "vcross": ((3, 4), ((2, 1, 0), (0, 1, 0), (1, 0, 0), (1, 2, 0), (1, 1, 0), (1, 3, 2))),
    "strip": ((6, 1), tuple((i, 0, 0) for i in range(6))),
    "vstrip": ((1, 6), tuple((0, i, 0) for i in range(6))),
    "envcube": ((3, 2), ((0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0), (2, 0, 0), (2, 1, 0))),
}
LAYOUTS = ("faces", *CUBE_LAYOUTS)
_BY_ASPECT = {(4, 3): "hcross", (3, 4): "vcross", (6, 1): "strip", (1, 6): "vstrip", (3, 2): "envcube"}


@dataclass(frozen=True)
class EnvSource:
    """How to read an environment file: None fields are detected."""

    path: str
    projection: str | None = None
    layout: str | None = None
    colorspace: str | None = None
    latlong: str = "khronos"
    """A lat-long file's orientation (texbake.envmap.projections.LATLONG_ORIENTATIONS)."""


def _face_paths(path: str, names: tuple[str, ...]) -> list[Path]:
    return [Path(path.replace("{face}", n)) for n in names]


def _read(path: Path, colorspace: str | None, ocio: str | None, working: str = LINEAR) -> np.ndarray:
    """(H, W, 1 or 3) pixels of one file in the working space: gray for 1-2 channels, else its first three
    (alpha dropped)."""
    pixels, info = read_image(path)
    pixels = np.ascontiguousarray(pixels[..., :1] if pixels.shape[2] <= 2 else pixels[..., :3])
    negative = int((pixels < 0).sum())
    if negative:
        # Radiance is never negative (a file's negatives are noise or a bad conversion): 0, with a warning.
        pixels = np.maximum(pixels, 0.0)
        nonfinite.note(path, f"{negative} negative radiance value(s) clamped to 0")
    src = colorspace or info.colorspace or (LINEAR if info.is_float else SRGB)
    return convert(pixels, src, working, ocio) if src != working else pixels


def _detect_layout(width: int, height: int, metadata: dict, path: Path) -> str | None:
    """The cube layout of one image, or None when neither metadata nor aspect ratio tells it."""
    try:
        return _detect(width, height, metadata, path)[1]
    except ConfigError:
        return None


def _detect(width: int, height: int, metadata: dict, path: Path) -> tuple[str, str | None]:
    """(projection, cube layout) of one image from its metadata, else its aspect ratio."""
    if str(metadata.get("texbake:projection", "")) in PROJECTIONS:
        name = str(metadata["texbake:projection"])
        return name, (str(metadata.get("texbake:layout")) or None) if name == "cube" else None
    fmt = str(metadata.get("textureformat", ""))
    if fmt == "LatLong Environment":
        return "latlong", None
    if fmt == "CubeFace Environment":
        return "cube", "envcube"
    if width == 2 * height:
        return "latlong", None
    for (a, b), layout in _BY_ASPECT.items():
        if width * b == height * a:
            return "cube", layout
    if width == height:
        raise ConfigError(
            f"{path}: a square image may be a mirror ball, an angular map or an octahedral map: name its projection"
        )
    raise ConfigError(
        f"{path}: a {width}x{height} image is no environment layout texbake knows "
        "(2:1 lat-long, 4:3 or 3:4 cross, 6:1 or 1:6 strip, 3:2 envcube)"
    )


def _no_layout(path: Path, w: int, h: int, layout: str | None) -> str:
    if layout is None:
        return f"{path}: a {w}x{h} image is no cube layout texbake knows: name its layout ({', '.join(CUBE_LAYOUTS)})"
    return f"{path}: cube layout '{layout}' is not one image (choose from {', '.join(CUBE_LAYOUTS)})"


def unpack_cube(image: np.ndarray, layout: str, path: Path | str = "") -> np.ndarray:
    """(6, S, S, C) faces from one image in a cube layout."""
    (cols, rows), places = CUBE_LAYOUTS[layout]
    h, w, _ = image.shape
    if w * rows != h * cols or w % cols:
        raise ConfigError(f"{path}: a {w}x{h} image is no {layout} layout ({cols}:{rows} of square faces)")
    size = w // cols
    faces = [np.rot90(image[r * size : (r + 1) * size, c * size : (c + 1) * size], -turns) for c, r, turns in places]
    return np.ascontiguousarray(np.stack(faces), np.float32)


def pack_cube(faces: np.ndarray, layout: str) -> np.ndarray:
    """One (rows * S, cols * S, C) image of the six faces (F, S, S, C) in a cube layout (black elsewhere)."""
    (cols, rows), places = CUBE_LAYOUTS[layout]
    _, size, _, c = faces.shape
    out = np.zeros((rows * size, cols * size, c), np.float32)
    for face, (col, row, turns) in zip(faces, places):
        out[row * size : (row + 1) * size, col * size : (col + 1) * size] = np.rot90(face, turns)
    return out


@dataclass(frozen=True)
class _Plan:
    """What a source's headers say: its projection, cube layout, border sampling and files."""

    projection: str
    layout: str | None
    border: bool
    files: list[Path]


def _plan(source: EnvSource) -> _Plan:
    """Open the source's headers and refuse what cannot be read as the map it says (or seems) it is."""
    from texbake.io.images import read_info

    proj = get(source.projection) if source.projection else None
    paths = [Path(p) for p in source_files(source.path, proj.name if proj else None)]
    for p in paths:
        if not p.is_file():
            raise InputError(f"{p}: no such environment map")
    infos = [read_info(p) for p in paths]
    if len(paths) > 1:
        sizes = {(i.width, i.height) for i in infos}
        if len(sizes) != 1 or any(w != h for w, h in sizes):
            raise InputError(f"{source.path}: the {len(paths)} face images must be square and of one size")
        return _Plan("cube" if len(paths) == 6 else "dualparaboloid", None, False, paths)
    path, info = paths[0], infos[0]
    w, h = info.width, info.height
    layout = source.layout
    if proj is None:
        name, layout = _detect(w, h, info.metadata, path)
        proj = PROJECTIONS[name]
    if proj.name == "cube":
        layout = source.layout or layout or _detect_layout(w, h, info.metadata, path)
        if layout not in CUBE_LAYOUTS:
            raise ConfigError(_no_layout(path, w, h, layout))
        (cols, rows), _ = CUBE_LAYOUTS[layout]
        if w * rows != h * cols or w % cols:
            raise ConfigError(f"{path}: a {w}x{h} image is no {layout} layout ({cols}:{rows} of square faces)")
    elif proj.name == "dualparaboloid":
        if w != 2 * h:
            raise ConfigError(f"{path}: a dual paraboloid in one image is 2:1 (front left, back right), not {w}x{h}")
    elif w != h * proj.aspect:
        raise ConfigError(f"{path}: a {proj.name} map is {proj.aspect}:1, this image is {w}x{h}")
    border = proj.name == "latlong" and str(info.metadata.get("oiio:sampleborder", "0")) == "1"
    return _Plan(proj.name, layout, border, paths)


def check_source(source: EnvSource) -> None:
    """Refuse, from the files' headers only, what `read_envmap` would refuse."""
    _plan(source)


def read_envmap(
    source: EnvSource, frame: np.ndarray | None = None, ocio: str | None = None, working: str = LINEAR
) -> EnvMap:
    """An environment file as an EnvMap (in the working space), its projection and layout given or detected;
    `frame` takes world directions to the file's frame (a lat-long's is then turned to its orientation)."""
    plan = _plan(source)
    frame = oriented(np.eye(3) if frame is None else frame, plan.projection, source.latlong)
    images = [_read(p, source.colorspace, ocio, working) for p in plan.files]
    if len(images) > 1:
        return EnvMap(plan.projection, np.stack(images), frame)
    image = images[0]
    if plan.projection == "cube":
        assert plan.layout is not None
        return EnvMap("cube", unpack_cube(image, plan.layout, plan.files[0]), frame)
    if plan.projection == "dualparaboloid":
        h = image.shape[0]
        return EnvMap("dualparaboloid", np.stack([image[:, :h], image[:, h:]]), frame)
    return EnvMap(plan.projection, image[None].copy(), frame, border=plan.border)


def write_ktx2_cube(chain: list[EnvMap], path: str, outputs: OutputSet) -> list[str]:
    """A KTX2 cube map of `chain`'s levels (finest first; cube maps in OpenGL's convention, as KTX2 and
    Vulkan define cube faces), through the OutputSet; returns the final name."""
    from texbake.io.ktx2 import cube_ktx2_bytes

    for env in chain:
        if env.projection != "cube":
            raise ConfigError(f"{path}: a KTX2 environment map is a cube map; the projection is {env.projection}")
    levels = [np.asarray(env.cell_centered().faces, np.float32) for env in chain]
    from texbake.io.images import refuse_nonfinite

    for level in levels:
        refuse_nonfinite(path, level.reshape(-1, level.shape[2], level.shape[3]))
    outputs.path(path).write_bytes(cube_ktx2_bytes(levels))
    return [path]


def encoded(pixels: np.ndarray, suffix: str, ocio: str | None = None) -> tuple[np.ndarray, str, str]:
    """(pixels, pixel type, color space) to store: float files linear (half), 8/16-bit files sRGB-encoded."""
    suffix = suffix.lower()
    if suffix in (".exr",):
        return pixels, "half", LINEAR
    if suffix in (".hdr",):
        return pixels, "float", LINEAR
    pixel_type = "uint16" if suffix in (".tif", ".tiff") else "uint8"
    return np.clip(convert(np.maximum(pixels, 0.0), LINEAR, SRGB, ocio), 0.0, 1.0), pixel_type, SRGB


ONE_IMAGE_LAYOUT = "hcross"
"""The layout of a cube written to one file whose name has no `{face}` and that names no layout."""


def cube_layout(path: str, layout: str | None) -> str:
    """The layout a cube written to `path` gets: the one named, else six files with `{face}` in the
    name, else ONE_IMAGE_LAYOUT in one image (so `-o sky.exr` works without options)."""
    if layout is not None:
        return layout
    return "faces" if "{face}" in path else ONE_IMAGE_LAYOUT


def output_paths(env: EnvMap, path: str, layout: str | None) -> list[str]:
    """Final file names `write_envmap` makes of `path`."""
    if path.lower().endswith(".ktx2"):
        if env.projection != "cube":
            raise ConfigError(f"{path}: a KTX2 environment map is a cube map; the projection is {env.projection}")
        return [path]  # one KTX2 cube holds all six faces
    layout = cube_layout(path, layout) if env.projection == "cube" else layout
    if env.projection == "cube" and layout == "faces":
        if "{face}" not in path:
            raise ConfigError(
                f"{path}: six cube faces need {{face}} in the output name (or a layout: {', '.join(CUBE_LAYOUTS)})"
            )
        return [str(p) for p in _face_paths(path, FACE_NAMES)]
    if env.projection == "dualparaboloid" and "{face}" in path:
        return [str(p) for p in _face_paths(path, PARABOLOID_NAMES)]
    return [path]


def images_of(env: EnvMap, path: str, layout: str | None) -> list[tuple[str, np.ndarray]]:
    """(final name, (H, W, C) image) of every file the map is stored as."""
    finals = output_paths(env, path, layout)
    if env.projection == "cube" and (cube := cube_layout(path, layout)) != "faces":
        return [(finals[0], pack_cube(env.faces, cube))]
    if len(finals) == len(env.faces):
        return list(zip(finals, env.faces))
    return [(finals[0], np.concatenate(list(env.faces), axis=1))]


def write_envmap(
    env: EnvMap,
    path: str,
    outputs: OutputSet,
    layout: str | None = None,
    ocio: str | None = None,
    metadata: dict[str, str] | None = None,
) -> list[str]:
    """Write the map (through the OutputSet: whole or not at all); returns the final names. A `.ktx2` name
    is a KTX2 cube map (half-float RGBA, OpenGL's face table)."""
    if path.lower().endswith(".ktx2"):
        return write_ktx2_cube([env], path, outputs)
    written = []
    images = images_of(env, path, layout)
    for final, image in images:
        pixels, pixel_type, space = encoded(image, Path(final).suffix, ocio)
        meta = dict(metadata or {})
        if len(images) == 1:
            # What the file holds, for texbake to read it back without guessing (square maps need it).
            meta["texbake:projection"] = env.projection
            if env.projection == "cube":
                meta["texbake:layout"] = layout or ""
        write_image(
            outputs.path(final),
            pixels,
            pixel_type=pixel_type,
            colorspace=space,
            compression="zip" if pixel_type == "half" else None,
            metadata=meta,
        )
        written.append(final)
    return written
