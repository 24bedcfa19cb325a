"""`texbake envmap ...`: convert environment maps between projections, filter them for image-based lighting."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from typing import Any

import click

from texbake.cli.options import (
    FINITE,
    FiniteFloat,
    LazyChoice,
    handle_errors,
    json_option,
    quiet_option,
    set_threads,
    target_option,
    threads_option,
)

# The registries' names, read when an option is parsed (texbake.envmap's projections, layouts, conventions).
PROJECTION_NAMES = LazyChoice.of("texbake.envmap.projections", "PROJECTIONS")
LAYOUT_NAMES = LazyChoice.of("texbake.envmap.files", "LAYOUTS")
CONVENTION_NAMES = LazyChoice.of("texbake.envmap.projections", "CONVENTIONS")
LATLONG_NAMES = LazyChoice.of("texbake.envmap.projections", "LATLONG_ORIENTATIONS")


@dataclass(frozen=True)
class EnvInput:
    """The environment map a command reads, as its input options name it."""

    source: str
    from_: str | None
    in_layout: str | None
    in_convention: str
    up: str
    rotate: float
    in_latlong: str
    colorspace: str | None
    fixnan: bool

    def load(self) -> Any:
        """The map; a file that does not open, or holds NaN or Inf (without --fixnan), is refused before
        any work (exit 2, as `validate` refuses a config's inputs)."""
        from texbake.envmap.tasks import load
        from texbake.errors import ConfigError, InputError
        from texbake.io.color import colorspace_problem
        from texbake.io.nonfinite import policy

        if self.colorspace and (problem := colorspace_problem(self.colorspace)):
            raise ConfigError(f"--colorspace: {problem}")
        layout = None if self.in_layout == "faces" else self.in_layout
        try:
            with policy("repair" if self.fixnan else "refuse") as repairs:
                env = load(
                    self.source,
                    self.from_,
                    layout,
                    self.up,
                    self.rotate,
                    self.in_convention,
                    self.colorspace,
                    latlong=self.in_latlong,
                )
        except InputError as exc:
            raise ConfigError(str(exc)) from None
        for path, what in repairs:
            click.echo(f"texbake: warning: {path}: {what}", err=True)
        return env

    def files(self) -> list[str]:
        """Every file the source names ({face} expanded as a cube's and as a dual paraboloid's)."""
        from texbake.envmap.files import source_files

        return source_files(self.source) + source_files(self.source, "dualparaboloid")


_INPUT_OPTIONS = ("source", "from_", "in_layout", "in_convention", "up", "rotate", "in_latlong", "colorspace", "fixnan")
LATLONG_HELP = (
    "Lat-long orientation: khronos (+X at the center: glTF, three.js, Blender) or oiio (+Z: OIIO, RenderMan)."
)


def _input_options(fn: Any) -> Any:
    """The options every envmap command reads its input with, given to `fn` as one EnvInput (`inp`)."""

    @functools.wraps(fn)
    def wrapper(**kwargs: Any) -> Any:
        inp = EnvInput(**{k: kwargs.pop(k) for k in _INPUT_OPTIONS})
        return fn(inp=inp, **kwargs)

    for option in reversed(
        (
            click.argument("source", type=str),
            click.option(
                "--from",
                "from_",
                type=PROJECTION_NAMES,
                default=None,
                help="Input projection (default: from metadata, else the aspect ratio: 2:1 lat-long, crosses, strips).",
            ),
            click.option("--in-layout", type=LAYOUT_NAMES, default=None, help="Input cube layout."),
            click.option("--in-convention", type=CONVENTION_NAMES, default="opengl", help="Input cube convention."),
            click.option("--up", type=click.Choice(["y", "z"]), default="y", help="The input's pole axis."),
            click.option("--rotate", type=FINITE, default=0.0, help="Turn the input about its pole, degrees."),
            click.option("--in-latlong", type=LATLONG_NAMES, default="khronos", help="Input " + LATLONG_HELP),
            click.option(
                "--colorspace", default=None, help="Input color space (default: linear for float files, sRGB else)."
            ),
            click.option(
                "--fixnan",
                is_flag=True,
                help="Repair NaN and Inf texels of the input from their neighbours (refused otherwise).",
            ),
        )
    ):
        wrapper = option(wrapper)
    return wrapper


def _print_report(report: dict[str, Any], as_json: bool, quiet: bool) -> None:
    """A conversion's report: JSON, or its files and the sun it took out."""
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        for path in report["files"]:
            click.echo(path)
        if report.get("sun"):
            sun = report["sun"]
            click.echo(
                f"sun: direction {tuple(round(x, 4) for x in sun['direction'])}, irradiance "
                f"{tuple(round(x, 4) for x in sun['irradiance'])} W/m^2 from {sun['texels']} texels"
            )


@click.group()
def envmap() -> None:
    """Environment maps: every projection, irradiance, GGX prefiltering, the BRDF LUT.

    Directions are texbake's world (right-handed, +Y up); lat-long maps follow OIIO's convention
    (center +Z, a quarter in +X), cube faces OpenGL's table (docs/envmaps.md).
    """


@envmap.command()
@_input_options
@click.option("-o", "--output", required=True, help="Output file; {face} for separate cube faces.")
@click.option("--to", "to", type=PROJECTION_NAMES, default="cube", help="Output projection.")
@click.option(
    "--size",
    type=click.IntRange(1, 8192),
    default=None,
    help="Face height in texels (lat-long: half the width); default keeps the input's.",
)
@click.option(
    "--layout",
    type=LAYOUT_NAMES,
    default=None,
    help="Output cube layout (default: six files with {face} in the name, else hcross).",
)
@click.option(
    "--convention",
    type=CONVENTION_NAMES,
    default=None,
    help="Output cube convention (default: --target's).",
)
@click.option(
    "--latlong",
    type=LATLONG_NAMES,
    default=None,
    help="Output " + LATLONG_HELP[:-1] + "; default: --target's.",
)
@click.option("--clamp", type=FiniteFloat(min=0, min_open=True), default=None, help="Limit every channel to this.")
@click.option(
    "--sun-threshold",
    type=FiniteFloat(min=0, min_open=True),
    default=None,
    help="Take texels brighter than this (luminance) out as a sun; its direction and irradiance are reported.",
)
@click.option(
    "--filter",
    "filters",
    multiple=True,
    type=click.Choice(["irradiance", "ggx", "sh9"]),
    help="Also write filtered maps beside the output (repeat).",
)
@click.option("--samples", type=click.IntRange(1, 65536), default=1024, help="GGX samples per texel.")
@click.option("--irradiance-method", type=click.Choice(["sh9", "exact"]), default="sh9")
@target_option
@json_option
@quiet_option
@threads_option
@handle_errors
def convert(
    inp: EnvInput,
    output: str,
    to: str,
    size: int | None,
    layout: str | None,
    convention: str | None,
    latlong: str | None,
    clamp: float | None,
    sun_threshold: float | None,
    filters: tuple[str, ...],
    samples: int,
    irradiance_method: str,
    target: str,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """Convert SOURCE to another projection, size or layout (and filter it)."""
    from texbake.errors import ConfigError
    from texbake.pipeline.tools import convert_envmap

    set_threads(threads)
    if layout not in (None, "faces") and to != "cube":
        raise ConfigError(f"--layout {layout}: lays out cube faces; --to is {to}")
    report = convert_envmap(
        inp.load(),
        output,
        to,
        size,
        layout=layout,
        filters=filters,
        target=target,
        convention=convention,
        latlong=latlong,
        samples=samples,
        irradiance_method=irradiance_method,
        clamp=clamp,
        sun_threshold=sun_threshold,
        reads=inp.files(),
        labels={"output": "--output", "size": "--size"},
    )
    _print_report(report, as_json, quiet)


@envmap.command()
@_input_options
@click.option("-o", "--output", required=True, help="Irradiance map, or a .json for the SH9 coefficients only.")
@click.option("--to", "to", type=PROJECTION_NAMES, default="cube")
@click.option("--size", type=click.IntRange(1, 1024), default=32)
@click.option("--layout", type=LAYOUT_NAMES, default=None)
@click.option("--convention", type=CONVENTION_NAMES, default=None, help="Default: --target's.")
@click.option(
    "--latlong",
    type=LATLONG_NAMES,
    default=None,
    help="Output " + LATLONG_HELP[:-1] + "; default: --target's.",
)
@click.option(
    "--method",
    type=click.Choice(["sh9", "exact"]),
    default="sh9",
    help="sh9: from the nine coefficients; exact: brute-force cosine convolution.",
)
@target_option
@json_option
@quiet_option
@threads_option
@handle_errors
def irradiance(
    inp: EnvInput,
    output: str,
    to: str,
    size: int,
    layout: str | None,
    convention: str | None,
    latlong: str | None,
    method: str,
    target: str,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """Diffuse irradiance of SOURCE: SH9 coefficients (JSON) and/or an irradiance map."""
    from texbake import targets
    from texbake.envmap import filters
    from texbake.envmap.files import write_envmap
    from texbake.envmap.projections import frame
    from texbake.envmap.tasks import sh9_document
    from texbake.io.atomic import OutputSet
    from texbake.pipeline.environments import cube_convention
    from texbake.pipeline.plan import check_command_output

    set_threads(threads)
    env = inp.load()
    from texbake.envmap.tasks import EXTENSIONS

    check_command_output("--output", output, inp.files(), (*EXTENSIONS, ".json"))
    units = targets.value("irradiance", target)
    doc = sh9_document(env, units)
    report: dict[str, Any] = {**doc, "files": []}
    with OutputSet() as outputs:
        if output.lower().endswith(".json"):
            outputs.path(output).write_text(json.dumps(doc, indent=1) + "\n")
            report["files"].append(output)
        else:
            world = frame(
                "y",
                0.0,
                convention or cube_convention(output, target=target),
                to,
                latlong or targets.value("latlong", target),
            )
            irr = filters.irradiance_map(env, to, size, method, world, units)
            report["files"] += write_envmap(irr, output, outputs, layout if to == "cube" else None)
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo("\n".join(report["files"]))


@envmap.command()
@_input_options
@click.option(
    "-o",
    "--output",
    required=True,
    help="A MIP-mapped .exr holding the chain, or a name with {level} (and {face}) for one file per level.",
)
@click.option("--size", type=click.IntRange(1, 8192), default=256, help="Level 0's face size.")
@click.option("--samples", type=click.IntRange(1, 65536), default=1024, help="Importance samples per texel.")
@click.option(
    "--roughness-mapping",
    type=click.Choice(["linear", "quadratic", "filament", "unity"]),
    default=None,
    help="GGX mip m of L to roughness r, t = m / (L - 1): linear r = t, quadratic r = t^2, filament "
    "t = r (2 - r), unity t = r (1.7 - 0.7 r); default: --target's.",
)
@click.option(
    "--layout",
    type=LAYOUT_NAMES,
    default=None,
    help="Cube layout (one MIP-mapped file: default strip; per level: default faces).",
)
@click.option("--convention", type=CONVENTION_NAMES, default=None, help="Default: --target's.")
@click.option("--clamp", type=FiniteFloat(min=0, min_open=True), default=None)
@target_option
@json_option
@quiet_option
@threads_option
@handle_errors
def prefilter(
    inp: EnvInput,
    output: str,
    size: int,
    samples: int,
    roughness_mapping: str | None,
    layout: str | None,
    convention: str | None,
    clamp: float | None,
    target: str,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """GGX-prefiltered cube mips of SOURCE for split-sum image-based lighting (Karis 2013)."""
    from texbake import targets
    from texbake.envmap import filters
    from texbake.envmap.tasks import EnvOutput, check_ggx_size, check_memory
    from texbake.pipeline.budget import available_memory
    from texbake.pipeline.environments import cube_convention
    from texbake.pipeline.tools import prefilter_envmap

    set_threads(threads)
    check_ggx_size(size)
    check_memory(EnvOutput(output, "cube", size, filters=("ggx",)), "--size", available_memory())
    env = inp.load()
    if clamp is not None:
        env = filters.clamp(env, clamp)
    report = prefilter_envmap(
        env,
        output,
        size,
        samples,
        roughness_mapping or targets.value("roughness_lod", target),
        layout,
        convention or cube_convention(output, target=target),
        inp.files(),
        labels={"output": "--output"},
    )
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(f"{report['levels']} levels, roughness {', '.join(f'{r:.3g}' for r in report['roughness'])}")
        click.echo("\n".join(report["files"]))


@envmap.command("brdf-lut")
@click.option("-o", "--output", required=True, help="LUT image (.exr float, .png/.tif 16-bit).")
@click.option("--size", type=click.IntRange(2, 1024), default=128)
@click.option("--samples", type=click.IntRange(1, 65536), default=1024)
@target_option
@quiet_option
@handle_errors
def brdf_lut(output: str, size: int, samples: int, target: str, quiet: bool) -> None:
    """The split-sum BRDF integration LUT: R scale and G bias of F0 by n.v (across) and roughness (down from
    0 at the top row, as glTF-Sample-Viewer's lut_ggx.png; --target sets it)."""
    from texbake import targets
    from texbake.envmap.tasks import write_lut
    from texbake.io.atomic import OutputSet
    from texbake.pipeline.plan import check_command_output

    check_command_output("--output", output, [], (".exr", ".png", ".tif", ".tiff"))
    with OutputSet() as outputs:
        write_lut(output, size, samples, outputs, targets.value("brdf_lut_rows", target))
    if not quiet:
        click.echo(output)


@envmap.command()
@_input_options
@handle_errors
def info(
    inp: EnvInput,
) -> None:
    """What SOURCE holds: its projection (as detected), size, mean radiance, brightest value (JSON)."""
    from texbake.envmap.tasks import describe

    click.echo(json.dumps(describe(inp.load()), indent=2))
