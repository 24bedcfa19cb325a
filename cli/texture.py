"""`texbake texture render SPEC.yaml -o OUT`: a texture graph straight to an image."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import click

from texbake.cli.options import (
    FiniteFloat,
    handle_errors,
    json_option,
    parse_frames,
    quiet_option,
    set_threads,
    threads_option,
)

# Choices of `texture convert`, kept equal to the library's tables by tests/test_textures_convert.py
# (importing them here would load numpy and OIIO for `texbake --help`).
MIP_RULE_CHOICES = ("color", "normal", "data", "nearest")
CODEC_CHOICES = ("etc1s", "uastc", "bc1", "bc3", "bc4", "bc5", "bc6h", "bc7")
QUALITY_CHOICES = ("fast", "basic", "slow")
FILTER_CHOICES = ("box", "triangle", "gaussian", "catmull-rom", "mitchell", "lanczos3", "blackman-harris")
WRAP_CHOICES = ("clamp", "repeat", "mirror", "black")


def _size(text: str, option: str = "--size") -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)(?:x(\d+))?", text.strip())
    if not m:
        raise click.BadParameter(f"'{text}' is not N or WxH", param_hint=option)
    w = int(m.group(1))
    h = int(m.group(2) or w)
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise click.BadParameter(f"'{text}': each side must be 1..16384", param_hint=option)
    return w, h


@click.group()
def texture() -> None:
    """Work with texture graphs without a mesh."""


@texture.command()
@click.argument("spec", type=click.Path(dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output image (.exr, .png, .tif); {frame} for sequences.")
@click.option("--size", default="1024", help="N or WxH texels (default 1024).")
@click.option("--frames", default=None, help="Frame or range (1-24): renders with time = frame / fps.")
@click.option("--fps", type=FiniteFloat(min=1e-6), default=24.0, help="Frames per unit of texture time.")
@click.option("--pixel-type", type=click.Choice(["uint8", "uint16", "half", "float"]), default=None)
@click.option("--data", is_flag=True, help="Write values as they are (no sRGB encoding in integer files).")
@click.option(
    "--supersample",
    type=click.IntRange(1, 8),
    default=1,
    help="N: each texel is the mean of N x N samples (patterns already filter their edges by the texel).",
)
@json_option
@quiet_option
@threads_option
@handle_errors
def render(
    spec: str,
    output: str,
    size: str,
    frames: str | None,
    fps: float,
    pixel_type: str | None,
    data: bool,
    supersample: int,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """Render the texture in SPEC over the unit UV square.

    SPEC holds one texture node (a mapping with `type:`), or `textures:` with
    `render: NAME`. Color (3/4-channel) results written to 8/16-bit files are
    sRGB-encoded; one-channel results are written as data.
    """
    from texbake.config.loader import load_texture_file
    from texbake.errors import ConfigError
    from texbake.io.atomic import OutputSet
    from texbake.io.formats import OUTPUT_IMAGE_EXTENSIONS
    from texbake.pipeline.plan import check_command_output

    set_threads(threads)
    width, height = _size(size)
    frame_list = parse_frames(frames)
    if len(frame_list) > 1 and "{frame" not in output:
        raise ConfigError(f"--output '{output}': a frame range needs {{frame}} in the name")
    tex = load_texture_file(spec)
    kind = pixel_type or ("half" if output.lower().endswith(".exr") else "uint8")
    names = []
    for frame in frame_list:
        try:
            name = output.format(frame=frame if frame is not None else 0)
        except (KeyError, IndexError, ValueError, AttributeError) as exc:
            raise ConfigError(f"--output '{output}': bad placeholder ({exc}); only {{frame}} is known") from None
        check_command_output("--output", name, [spec, *map(str, tex.image_paths())], OUTPUT_IMAGE_EXTENSIONS)
        names.append(name)
    if kind in ("half", "float") and any(n.lower().endswith(".png") for n in names):
        raise ConfigError(f"--pixel-type {kind}: PNG stores uint8 or uint16 pixels")
    written = []
    with OutputSet() as outputs:
        for frame, name in zip(frame_list, names):
            written.append(
                _render_frame(tex, frame, fps, name, outputs.path(name), width, height, kind, data, supersample)
            )
            if not quiet and not as_json:
                click.echo(f"{name}: {width}x{height}x{written[-1]['channels']} {kind}")
    if as_json:
        click.echo(json.dumps(written, indent=2))


def _render_frame(
    tex: Any,
    frame: int | None,
    fps: float,
    name: str,
    tmp: Path,
    width: int,
    height: int,
    kind: str,
    data: bool,
    supersample: int = 1,
) -> dict[str, Any]:
    """Render one frame of a texture file into `tmp` (the temporary path of `name`)."""
    from texbake._version import __version__
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import INTEGER_TYPES, write_image
    from texbake.textures.render import render as render_texture

    time = 0.0 if frame is None else frame / fps
    image = render_texture(
        tex.node, width, height, named=tex.named, base_dir=tex.base_dir, time=time, supersample=supersample
    )
    colorspace = None
    if image.shape[2] >= 3 and not data:
        colorspace = SRGB if kind in INTEGER_TYPES else LINEAR
        image = convert(image, LINEAR, colorspace)
    write_image(
        tmp,
        image,
        pixel_type=kind,
        compression="zip" if name.lower().endswith(".exr") else None,
        colorspace=colorspace,
        metadata={"Software": f"texbake {__version__}"},
    )
    return {"path": name, "frame": frame, "width": width, "height": height, "channels": image.shape[2]}


@texture.command()
@click.argument("specs", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output PNG of the contact sheet.")
@click.option("--size", type=click.IntRange(16, 2048), default=256, help="Texels per side of each tile.")
@click.option("--columns", type=click.IntRange(min=1), default=6)
@threads_option
@handle_errors
def sheet(specs: tuple[str, ...], output: str, size: int, columns: int, threads: int | None) -> None:
    """Render each texture in SPECS and lay them out, labelled, on one contact sheet."""
    import numpy as np

    from texbake._version import __version__
    from texbake.config.loader import load_texture_file
    from texbake.io.atomic import OutputSet
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import write_image
    from texbake.pipeline.plan import check_command_output
    from texbake.textures.render import contact_sheet
    from texbake.textures.render import render as render_texture

    set_threads(threads)
    texs = [load_texture_file(spec) for spec in specs]
    reads = [str(p) for spec, tex in zip(specs, texs) for p in (spec, *tex.image_paths())]
    target = check_command_output("--output", output, reads, (".png",))
    tiles = []
    for spec, tex in zip(specs, texs):
        image = render_texture(tex.node, size, size, named=tex.named, base_dir=tex.base_dir)
        if image.shape[2] < 3:  # scalar: show as gray data
            image = np.repeat(np.clip(image[..., :1], 0, 1), 3, axis=2)
        else:
            image = np.clip(convert(image[..., :3], LINEAR, SRGB), 0, 1)
        tiles.append((Path(spec).stem, image))
    with OutputSet() as outputs:
        write_image(
            outputs.path(target),
            contact_sheet(tiles, columns),
            pixel_type="uint8",
            colorspace=SRGB,
            metadata={"Software": f"texbake {__version__}"},
        )
    click.echo(f"{output}: {len(tiles)} textures")


@texture.command("convert")
@click.argument("source", type=click.Path(dir_okay=False, path_type=str))
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output texture: .tx .exr .tif (tiled, MIP-mapped), .dds .ktx2 (GPU-compressed), .png .jpg .tga.",
)
@click.option(
    "--kind",
    type=click.Choice(MIP_RULE_CHOICES),
    default=None,
    help="How levels are filtered: color (linear light), normal (renormalized), data, nearest (IDs). "
    "Default: the map type texbake wrote, else color for RGB(A), data for 1-2 channels.",
)
@click.option(
    "--codec",
    type=click.Choice(CODEC_CHOICES),
    default=None,
    help="DDS/KTX2 codec; default bc7 / uastc for color, bc5 for DDS normals, bc4 for one channel, bc6h for HDR.",
)
@click.option("--quality", type=click.Choice(QUALITY_CHOICES), default="basic", help="Encoder effort.")
@click.option("--filter", "filtername", type=click.Choice(FILTER_CHOICES), default="lanczos3", help="MIP filter.")
@click.option("--wrap", type=click.Choice(WRAP_CHOICES), default="clamp", help="Wrap the filters see at the edges.")
@click.option("--tile", type=click.IntRange(8, 1024), default=64, help="Tile size of TX/EXR/TIFF textures.")
@click.option("--resize", default=None, help="N or WxH: resize first, by the data's rule (IDs point-sampled).")
@click.option("--no-mips", is_flag=True, help="Level 0 only.")
@click.option(
    "--alpha-cutoff",
    type=FiniteFloat(0.0, 1.0, min_open=True, max_open=True),
    default=None,
    help="Keep the alpha-test coverage at this cutoff in every level (cut-outs, foliage).",
)
@click.option("--colorspace", default=None, help="The source's color space (default: its tag, else sRGB / linear).")
@click.option("--colorconvert", default=None, help="Color space of a TX/EXR/TIFF color texture (default linear).")
@click.option("--zstd", type=click.IntRange(0, 22), default=18, help="Zstandard level of UASTC KTX2 (0: none).")
@click.option("--toksvig", default=None, help="Also write the roughness the normals' spread adds per level here.")
@click.option("--roughness", type=FiniteFloat(0.0, 1.0), default=0.0, help="Base roughness for --toksvig.")
@click.option("--constant-color-detect", is_flag=True, help="maketx: a constant image becomes a tiny texture.")
@click.option("--monochrome-detect", is_flag=True, help="maketx: an image with R = G = B becomes one channel.")
@click.option("--fixnan", is_flag=True, help="maketx: NaN and Inf texels replaced by their neighbours' mean.")
@click.option("--unpremult", is_flag=True, help="maketx: filter colors unassociated from alpha.")
@json_option
@quiet_option
@threads_option
@handle_errors
def convert_(
    source: str,
    output: str,
    kind: str | None,
    codec: str | None,
    quality: str,
    filtername: str,
    wrap: str,
    tile: int,
    resize: str | None,
    no_mips: bool,
    alpha_cutoff: float | None,
    colorspace: str | None,
    colorconvert: str | None,
    zstd: int,
    toksvig: str | None,
    roughness: float,
    constant_color_detect: bool,
    monochrome_detect: bool,
    fixnan: bool,
    unpremult: bool,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """Convert SOURCE to a MIP-mapped, tiled or GPU-compressed texture, filtered the way its data needs.

    A SOURCE naming a UDIM tile (`<UDIM>`, `%(UDIM)d`, `{udim}`, `<UVTILE>`) converts every tile of the set
    on disk into the tiles of OUTPUT, which names its tile too."""
    from texbake.errors import ConfigError
    from texbake.io.atomic import OutputSet
    from texbake.io.formats import TEXTURE_EXTENSIONS
    from texbake.outputs.containers import TextureSettings, describe
    from texbake.pipeline.convert import ConvertRequest, check, convert, load
    from texbake.pipeline.plan import check_command_output
    from texbake.udim import fill_tile, has_tile_token, tile_files

    set_threads(threads)
    if has_tile_token(source):
        if not has_tile_token(output):
            raise ConfigError(f"--output {output}: SOURCE is a UDIM set ({source}): name the tile here too (<UDIM>)")
        if toksvig:
            raise ConfigError("--toksvig: not for a UDIM set (convert its tiles one by one)")
        pairs = [(str(path), fill_tile(output, tile).format(udim=tile)) for tile, path in tile_files(source)]
        if not pairs:
            raise ConfigError(f"{source}: no tile of this UDIM set is there")
    else:
        if not Path(source).is_file():
            raise ConfigError(f"SOURCE '{source}' does not exist")
        pairs = [(source, output)]
    reads = [s for s, _ in pairs]
    for _, target in pairs:
        check_command_output("--output", target, reads, TEXTURE_EXTENSIONS)
    if toksvig:
        check_command_output("--toksvig", toksvig, [source, output], TEXTURE_EXTENSIONS)
    settings = TextureSettings(
        mips=not no_mips,
        codec=codec,
        quality=quality,
        filtername=filtername,
        wrap=wrap,
        tile=tile,
        alpha_cutoff=alpha_cutoff,
        zstd=zstd or None,
        colorspace=colorconvert,
        constant_color_detect=constant_color_detect,
        monochrome_detect=monochrome_detect,
        fixnan=fixnan,
        unpremult=unpremult,
        size=_size(resize, "--resize") if resize else None,
    )
    reports = []
    with OutputSet() as outputs:  # every tile of a set, or none; one tile's image in memory at a time
        for s, o in pairs:
            request = ConvertRequest(s, o, settings, kind, colorspace, toksvig, roughness)
            image = load(request)
            check(request, image)
            reports += convert(request, image, outputs)
    if as_json:
        click.echo(json.dumps(reports, indent=2))
    elif not quiet:
        for r in reports:
            click.echo(f"{r['path']}: {r['width']}x{r['height']}x{r['channels']} {r['kind']}, {describe(r)}")
