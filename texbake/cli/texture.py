"""`texbake texture render SPEC.yaml -o OUT`: a texture graph straight to an image."""

from __future__ import annotations

import json
import re

import click

from texbake.cli.options import handle_errors, json_option, quiet_option, set_threads, threads_option


def _frames(text: str | None) -> list[int | None]:
    if text is None:
        return [None]
    m = re.fullmatch(r"(-?\d+)(?:-(-?\d+))?", text.strip())
    if not m:
        raise click.BadParameter(f"'{text}' is not a frame or a range like 1-24", param_hint="--frames")
    first, last = int(m.group(1)), int(m.group(2) or m.group(1))
    if last < first:
        raise click.BadParameter(f"'{text}': the range ends before it starts", param_hint="--frames")
    return list(range(first, last + 1))


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)(?:x(\d+))?", text.strip())
    if not m:
        raise click.BadParameter(f"'{text}' is not N or WxH", param_hint="--size")
    w = int(m.group(1))
    h = int(m.group(2) or w)
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise click.BadParameter(f"'{text}': each side must be 1..16384", param_hint="--size")
    return w, h


@click.group()
def texture() -> None:
    """Work with texture graphs without a mesh."""


@texture.command()
@click.argument("spec", type=click.Path(dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output image (.exr, .png, .tif); {frame} for sequences.")
@click.option("--size", default="1024", help="N or WxH texels (default 1024).")
@click.option("--frames", default=None, help="Frame or range (1-24): renders with time = frame / fps.")
@click.option("--fps", type=click.FloatRange(min=1e-6), default=24.0, help="Frames per unit of texture time.")
@click.option("--pixel-type", type=click.Choice(["uint8", "uint16", "half", "float"]), default=None)
@click.option("--data", is_flag=True, help="Write values as they are (no sRGB encoding in integer files).")
@json_option
@quiet_option
@threads_option
@handle_errors
def render(spec: str, output: str, size: str, frames: str | None, fps: float, pixel_type: str | None,
           data: bool, as_json: bool, quiet: bool, threads: int | None) -> None:  # fmt: skip
    """Render the texture in SPEC over the unit UV square.

    SPEC holds one texture node (a mapping with `type:`), or `textures:` with
    `render: NAME`. Color (3/4-channel) results written to 8/16-bit files are
    sRGB-encoded; one-channel results are written as data.
    """
    from pathlib import Path

    from texbake._version import __version__
    from texbake.config.loader import load_texture_file
    from texbake.errors import ConfigError
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import INTEGER_TYPES, write_image
    from texbake.textures.render import render as render_texture

    set_threads(threads)
    width, height = _size(size)
    frame_list = _frames(frames)
    if len(frame_list) > 1 and "{frame" not in output:
        raise ConfigError(f"--output '{output}': a frame range needs {{frame}} in the name")
    tex = load_texture_file(spec)
    kind = pixel_type or ("half" if output.lower().endswith(".exr") else "uint8")
    written = []
    for frame in frame_list:
        time = 0.0 if frame is None else frame / fps
        try:
            name = output.format(frame=frame if frame is not None else 0)
        except (KeyError, IndexError, ValueError) as exc:
            raise ConfigError(f"--output '{output}': bad placeholder ({exc}); only {{frame}} is known") from None
        image = render_texture(tex.node, width, height, named=tex.named, base_dir=tex.base_dir, time=time)
        colorspace = None
        if image.shape[2] >= 3 and not data:
            colorspace = SRGB if kind in INTEGER_TYPES else LINEAR
            image = convert(image, LINEAR, colorspace)
        write_image(Path(name), image, pixel_type=kind, compression="zip" if name.lower().endswith(".exr") else None,
                    colorspace=colorspace, metadata={"Software": f"texbake {__version__}"})  # fmt: skip
        written.append({"path": name, "frame": frame, "width": width, "height": height, "channels": image.shape[2]})
        if not quiet and not as_json:
            click.echo(f"{name}: {width}x{height}x{image.shape[2]} {kind}")
    if as_json:
        click.echo(json.dumps(written, indent=2))


@texture.command()
@click.argument("specs", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output PNG of the contact sheet.")
@click.option("--size", type=click.IntRange(16, 2048), default=256, help="Texels per side of each tile.")
@click.option("--columns", type=click.IntRange(min=1), default=6)
@threads_option
@handle_errors
def sheet(specs: tuple[str, ...], output: str, size: int, columns: int, threads: int | None) -> None:
    """Render each texture in SPECS and lay them out, labelled, on one contact sheet."""
    from pathlib import Path

    import numpy as np

    from texbake._version import __version__
    from texbake.config.loader import load_texture_file
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import write_image
    from texbake.textures.render import contact_sheet
    from texbake.textures.render import render as render_texture

    set_threads(threads)
    tiles = []
    for spec in specs:
        tex = load_texture_file(spec)
        image = render_texture(tex.node, size, size, named=tex.named, base_dir=tex.base_dir)
        if image.shape[2] < 3:  # scalar: show as gray data
            image = np.repeat(np.clip(image[..., :1], 0, 1), 3, axis=2)
        else:
            image = np.clip(convert(image[..., :3], LINEAR, SRGB), 0, 1)
        tiles.append((Path(spec).stem, image))
    write_image(Path(output), contact_sheet(tiles, columns), pixel_type="uint8", colorspace=SRGB,
                metadata={"Software": f"texbake {__version__}"})  # fmt: skip
    click.echo(f"{output}: {len(tiles)} textures")
