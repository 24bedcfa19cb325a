"""`texbake preview JOB.yaml -o preview.png`: pictures of what a job baked, plain and with its maps."""

from __future__ import annotations

import json

import click

from texbake.cli.options import handle_errors, json_option, quiet_option, set_threads, threads_option


@click.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Contact sheet PNG.")
@click.option("--views", default=None, help="Comma-separated: front, back, side, left, top, three_quarter "
              "(default front,side,top,three_quarter).")  # fmt: skip
@click.option("--turntable", type=click.IntRange(1, 64), default=None, help="N views around +Y instead of --views.")
@click.option("--size", type=click.IntRange(32, 4096), default=512, help="Pixels per side of each render.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=str),
    default=None,
    help="The folder the job was baked into (bake --out), if not the config's.",
)
@json_option
@quiet_option
@threads_option
@handle_errors
def preview(config: str, output: str, views: str | None, turntable: int | None, size: int, out_dir: str | None,
            as_json: bool, quiet: bool, threads: int | None) -> None:  # fmt: skip
    """Render every baked mesh of CONFIG under a fixed light rig: plain and with its baked maps (albedo or
    light map, tangent-space normal map, AO), beside its high-poly source when it has one. Bake first."""
    from pathlib import Path

    from texbake._version import __version__
    from texbake.config.loader import load_job
    from texbake.io.atomic import OutputSet
    from texbake.io.color import SRGB
    from texbake.io.images import write_image
    from texbake.pipeline.plan import check_command_output
    from texbake.pipeline.preview import preview as make_preview

    set_threads(threads)
    job = load_job(config)
    target = check_command_output("--output", output, [config], (".png",))
    result = make_preview(job, Path(out_dir) if out_dir else None, views.split(",") if views else None, turntable, size)
    with OutputSet() as outputs:
        write_image(outputs.path(target), result.sheet, pixel_type="uint8", colorspace=SRGB,
                    metadata={"Software": f"texbake {__version__}"})  # fmt: skip
    if as_json:
        click.echo(json.dumps({"output": output, "rms": result.rms}, indent=2))
    elif not quiet:
        click.echo(output)
        for r in result.rms:
            click.echo(f"  {r['mesh']} {r['view']}: RMS from the source render: plain {r['plain_rms']:.4f}, "
                       f"normal-mapped {r['normal_mapped_rms']:.4f}")  # fmt: skip
