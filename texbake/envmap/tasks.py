"""Environment-map work as the CLI and job steps run it: read, convert, filter, write (whole or not at all).

File names: the converted map goes to `output` (`{face}` for a cube's six faces or a dual paraboloid's
two); filters add to its stem: `_irradiance` (a cosine-convolved map, same projection and layout),
`_sh9.json` (the coefficients), `_ggx` (the GGX chain: one KTX2 cube beside a .ktx2 output, the chain as
its mips; else one MIP-mapped EXR, cube faces in a strip unless
a one-image layout is given; or, with `{level}` in `ggx_output`, one file set per level).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from texbake.envmap import filters
from texbake.envmap.files import (
    EnvSource,
    encoded,
    images_of,
    output_paths,
    read_envmap,
    write_envmap,
    write_ktx2_cube,
)
from texbake.envmap.image import EnvMap
from texbake.envmap.projections import CONVENTIONS, PROJECTIONS, face_shape, frame, get
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet
from texbake.io.color import DATA, LINEAR
from texbake.io.images import write_image, write_mipmapped
from texbake.process import raise_if_stopped

FILTERS = ("irradiance", "ggx", "sh9")
# Files an environment map is written as (the SH9 coefficients are JSON).
EXTENSIONS = (".exr", ".hdr", ".png", ".tif", ".tiff", ".ktx2")


@dataclass(frozen=True)
class EnvOutput:
    """Where and how a map is written, and which filtered maps go beside it.

    Attributes
    ----------
    output : file name (`{face}` for separate faces)
    projection : target projection (projections.PROJECTIONS)
    size : face height in texels (a lat-long's is half its width)
    layout : cube layout in one image (files.CUBE_LAYOUTS) or `faces`
    convention : cube convention (projections.CONVENTIONS)
    filters : any of `irradiance`, `ggx`, `sh9`
    roughness_mapping : GGX level to roughness (filters.ROUGHNESS_MAPPINGS)
    irradiance_units : `E/pi` or `E` (texbake.targets, `irradiance`)
    """

    output: str
    projection: str = "cube"
    size: int = 256
    layout: str | None = None
    convention: str = "opengl"
    filters: tuple[str, ...] = ()
    irradiance_size: int = 32
    irradiance_method: str = "sh9"
    ggx_samples: int = 1024
    roughness_mapping: str = "linear"
    irradiance_units: str = "E/pi"
    ggx_output: str | None = None
    clamp: float | None = None
    sun_threshold: float | None = None
    latlong: str = "khronos"


def load(
    path: str,
    projection: str | None = None,
    layout: str | None = None,
    up: str | tuple[float, float, float] = "y",
    rotation: float = 0.0,
    convention: str = "opengl",
    colorspace: str | None = None,
    ocio: str | None = None,
    working: str = LINEAR,
    latlong: str = "khronos",
) -> EnvMap:
    """An environment file placed in texbake's world (its pole on `up`: `y`, `z` or a direction; turned
    `rotation` degrees about it; a lat-long in the `latlong` orientation), in the working space."""
    frame_ = frame(up, rotation, convention)
    return read_envmap(EnvSource(path, projection, layout, colorspace, latlong), frame_, ocio, working)


def _beside(path: str, suffix: str, ext: str | None = None) -> str:
    p = Path(path)
    return str(p.with_name(p.stem + suffix + (ext or p.suffix)))


def _one_file(path: str) -> str:
    """`path` with `{face}` (and the separator before it) taken out: the name of a file for all faces."""
    return re.sub(r"[_.\-]?\{face\}", "", path)


def _probe(spec: EnvOutput) -> EnvMap:
    proj = get(spec.projection)
    return EnvMap(proj.name, np.zeros((proj.faces, 1, proj.aspect, 1), np.float32))


def _ggx_files(spec: EnvOutput) -> list[list[str]]:
    """Per level, its files (all levels in one file: one list)."""
    if spec.ggx_output is None:
        one = ".ktx2" if spec.output.lower().endswith(".ktx2") else ".exr"  # beside a KTX2 cube, a KTX2 chain
        return [[_beside(_one_file(spec.output), "_ggx", one)]]
    if spec.ggx_output.lower().endswith(".ktx2") and "{level}" not in spec.ggx_output:
        return [[spec.ggx_output]]  # one KTX2 cube, the chain as its mips
    if "{level}" not in spec.ggx_output:
        raise ConfigError(f"ggx_output '{spec.ggx_output}': name the levels with {{level}}")
    levels = int(np.log2(spec.size)) + 1
    return [
        output_paths(_probe(spec), spec.ggx_output.replace("{level}", str(lv)), spec.layout) for lv in range(levels)
    ]


def planned_files(spec: EnvOutput) -> list[str]:
    """Every file `process` writes for `spec`, known before any work (validate's output checks use it)."""
    probe = _probe(spec)
    for name in (spec.output, spec.ggx_output):
        if name is not None and Path(name).suffix.lower() not in EXTENSIONS:
            raise ConfigError(f"'{name}': unsupported format '{Path(name).suffix}' (valid: {', '.join(EXTENSIONS)})")
    if spec.layout is not None and spec.projection != "cube":
        raise ConfigError(f"layout '{spec.layout}' is for cube maps, not {spec.projection}")
    ktx2 = [n for n in (spec.output, spec.ggx_output) if n is not None and n.lower().endswith(".ktx2")]
    if ktx2 and not np.array_equal(CONVENTIONS[spec.convention], np.eye(3)):
        raise ConfigError(
            f"'{ktx2[0]}': KTX2 cube maps follow OpenGL's and Vulkan's face table; convention "
            f"'{spec.convention}' is for other files (use opengl)"
        )
    if ktx2 and spec.projection != "cube":
        raise ConfigError(f"'{ktx2[0]}': a KTX2 environment map is a cube map; the projection is {spec.projection}")
    files = list(output_paths(probe, spec.output, spec.layout))
    for name in spec.filters:
        if name not in FILTERS:
            raise ConfigError(f"unknown filter '{name}' (choose from {', '.join(FILTERS)})")
        if name == "sh9":
            files.append(_beside(_one_file(spec.output), "_sh9", ".json"))
        elif name == "irradiance":
            files += output_paths(probe, _beside(spec.output, "_irradiance"), spec.layout)
        else:
            check_ggx_size(spec.size)
            files += [f for level in _ggx_files(spec) for f in level]
    return list(dict.fromkeys(files))


# Float copies of an output map a conversion holds at its peak (the map, its bordered copy, the encoded
# copy, the writer's buffer), 3 channels of 4 bytes: measured 3.7 (peak RSS of `envmap convert` at face
# sizes 1024 and 2048: 0.61 and 1.40 GB).
_COPIES, _TEXEL_BYTES = 4, 12


def memory_needed(spec: EnvOutput) -> int:
    """Bytes a conversion of `spec` needs at its peak (its map, and the GGX chain and irradiance map)."""
    faces, h, w = face_shape(get(spec.projection), spec.size)
    texels = faces * h * w
    if "ggx" in spec.filters:
        texels += 6 * spec.size * spec.size * 4 // 3  # the chain: a cube and its mips
    if "irradiance" in spec.filters:
        texels += faces * spec.irradiance_size * spec.irradiance_size * (w // h)
    return texels * _TEXEL_BYTES * _COPIES


def check_memory(spec: EnvOutput, option: str, available: int) -> None:
    """Refuse, before any work, a conversion whose estimate exceeds `available` bytes, naming `option`."""
    need = memory_needed(spec)
    if need > available:
        faces, h, w = face_shape(get(spec.projection), spec.size)
        raise ConfigError(
            f"{option} {spec.size}: a {w}x{h} {spec.projection} map ({faces} face(s)) needs about "
            f"{need / 2**30:.1f} GiB, this process may use {available / 2**30:.1f} GiB"
        )


def check_ggx_size(size: int) -> None:
    """A GGX chain halves its cube down to 1 texel: its face size must be a power of two."""
    if size & (size - 1):
        raise ConfigError(
            f"size {size}: a GGX chain needs a power-of-two face size (e.g. {1 << (size.bit_length() - 1)})"
        )


def process(env: EnvMap, spec: EnvOutput, outputs: OutputSet, ocio: str | None = None) -> dict[str, Any]:
    """Convert `env` as `spec` says and apply its filters; returns a report (files, SH9, sun)."""
    planned_files(spec)
    report: dict[str, Any] = {"files": []}
    if spec.sun_threshold is not None:
        env, sun = filters.extract_sun(env, spec.sun_threshold)
        report["sun"] = None if sun is None else sun.__dict__
    if spec.clamp is not None:
        env = filters.clamp(env, spec.clamp)
    target = frame("y", 0.0, spec.convention, spec.projection, spec.latlong)
    report["files"] += write_envmap(
        env.convert(spec.projection, spec.size, target), spec.output, outputs, spec.layout, ocio
    )
    for name in spec.filters:
        raise_if_stopped()
        if name == "sh9":
            doc = sh9_document(env, spec.irradiance_units)
            report["sh9"] = doc["radiance"]
            path = _beside(_one_file(spec.output), "_sh9", ".json")
            outputs.path(path).write_text(json.dumps(doc, indent=1) + "\n")
            report["files"].append(path)
        elif name == "irradiance":
            irr = filters.irradiance_map(
                env, spec.projection, spec.irradiance_size, spec.irradiance_method, target, spec.irradiance_units
            )
            report["files"] += write_envmap(irr, _beside(spec.output, "_irradiance"), outputs, spec.layout, ocio)
        else:
            report["files"] += _write_ggx(env, spec, target, outputs, ocio)
    return report


def sh9_document(env: EnvMap, irradiance_units: str = "E/pi") -> dict[str, Any]:
    """The SH9 JSON every command writes: basis, frame, units, radiance and irradiance coefficients (9, C)."""
    coefficients = filters.sh9(env)
    scale = 1.0 / np.pi if irradiance_units == "E/pi" else 1.0
    return {
        "basis": "real spherical harmonics l <= 2, Ramamoorthi & Hanrahan 2001 order: 00, 1-1, 10, 11, 2-2, 2-1, 20, 21, 22",
        "frame": "texbake world: right-handed, +Y up",
        "irradiance_units": irradiance_units,
        "radiance": coefficients.tolist(),
        "irradiance": (coefficients * filters.COSINE_LOBE[:, None] * scale).tolist(),
    }


def _write_ggx(env: EnvMap, spec: EnvOutput, target: np.ndarray, outputs: OutputSet, ocio: str | None) -> list[str]:
    chain = filters.ggx_chain(
        env.convert("cube", spec.size, target), spec.size, spec.ggx_samples, spec.roughness_mapping
    )
    if spec.projection != "cube":
        chain = [c.convert(spec.projection, max(spec.size >> i, 1), target) for i, c in enumerate(chain)]
    path = _ggx_files(spec)[0][0] if spec.ggx_output is None else spec.ggx_output
    return write_ggx_chain(chain, path, outputs, spec.layout, spec.convention, spec.roughness_mapping, ocio)


def write_ggx_chain(
    chain: list[EnvMap],
    path: str,
    outputs: OutputSet,
    layout: str | None = None,
    convention: str = "opengl",
    mapping: str = "linear",
    ocio: str | None = None,
) -> list[str]:
    """Write a GGX chain: one MIP-mapped EXR (cube faces in a strip unless a one-image `layout` is given),
    or, with `{level}` in `path`, each level's files. Returns the final names."""
    roughness = [filters.roughness_of(i, len(chain), mapping) for i in range(len(chain))]
    if "{level}" in path:
        return [
            f
            for i, c in enumerate(chain)
            for f in write_envmap(c, path.replace("{level}", str(i)), outputs, layout, ocio)
        ]
    if Path(path).suffix.lower() == ".ktx2":
        return write_ktx2_cube(chain, path, outputs)  # the chain as the cube's mips, as glTF-Sample-Viewer loads it
    if Path(path).suffix.lower() != ".exr":
        raise ConfigError(
            f"'{path}': a MIP-mapped chain is an .exr or a .ktx2 cube; name levels with {{level}} otherwise"
        )
    one = (layout if layout not in (None, "faces") else "strip") if chain[0].projection == "cube" else None
    levels = [encoded(images_of(c, path, one)[0][1], ".exr")[0] for c in chain]
    # OpenEXR's chain runs down to 1 x 1 of the whole strip, past the chain's last level (whose faces are
    # 1 x 1): those extra levels mix faces; `texbake:chain_levels` says how many levels are the chain's.
    meta = {
        "texbake:roughness": ",".join(f"{r:.6g}" for r in roughness),
        "texbake:projection": chain[0].projection,
        "texbake:layout": one or "",
        "texbake:convention": convention,
        "texbake:chain_levels": str(len(chain)),
    }
    write_mipmapped(outputs.path(path), levels, metadata=meta)
    return [path]


def write_lut(path: str, size: int, samples: int, outputs: OutputSet, rows: str = "roughness_down") -> str:
    """The split-sum BRDF LUT (R scale, G bias, B 0) as data (no sRGB tags): EXR float, 16-bit PNG/TIFF;
    `rows` as filters.brdf_lut (the target's `brdf_lut_rows`)."""
    lut = filters.brdf_lut(size, samples, rows)
    rgb = np.concatenate([lut, np.zeros_like(lut[..., :1])], axis=2)
    suffix = Path(path).suffix.lower()
    pixel_type = "float" if suffix in (".exr", ".hdr") else "uint16" if suffix in (".png", ".tif", ".tiff") else "uint8"
    meta = {"texbake:map": "brdf_lut", "texbake:rows": rows}
    write_image(outputs.path(path), rgb, pixel_type=pixel_type, colorspace=DATA, metadata=meta)
    return path


def describe(env: EnvMap) -> dict[str, Any]:
    """What a map holds: projection, size, faces, channels, mean radiance and the brightest texel."""
    src = env.cell_centered()
    omega = src.solid_angles()
    mean = (src.faces * omega[..., None]).reshape(-1, src.channels).sum(0) / omega.sum()
    return {
        "projection": env.projection,
        "faces": len(env.faces),
        "size": env.size,
        "width": int(env.faces.shape[2]),
        "channels": env.channels,
        "border_sampled": env.border,
        "mean_radiance": [float(x) for x in mean],
        "max": float(src.faces.max()),
        "projections": list(PROJECTIONS),
    }
