"""`texbake preview JOB.yaml -o preview.png`: pictures of what a job baked, plain and with its maps."""

from __future__ import annotations

import json

import click

from texbake.cli.options import handle_errors, json_option, quiet_option, set_threads, threads_option


@click.command()
@click.argument("configs", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=str))
@click.option(
    "-o", "--output", required=True, help="Contact sheet PNG; with several configs, {config} names each one's."
)
@click.option(
    "--views",
    default=None,
    help="Comma-separated: front, back, side, left, top, three_quarter, "
    "front_left, back_right, above (default three_quarter,front_left,back_right,above).",
)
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
def preview(
    configs: tuple[str, ...],
    output: str,
    views: str | None,
    turntable: int | None,
    size: int,
    out_dir: str | None,
    as_json: bool,
    quiet: bool,
    threads: int | None,
) -> None:
    """Render every baked mesh of each CONFIG under a fixed light rig: plain, with each baked map alone
    (every albedo, the light map, the normal map in its own space, AO) and with all of them, beside its
    high-poly source when it has one; impostors from their atlases beside the mesh. One sheet per config;
    each panel's label names what it shows. Bake first."""
    from texbake.pipeline.tools import preview_jobs

    set_threads(threads)
    reports = preview_jobs(
        configs, output, views.split(",") if views else None, turntable, size, out_dir, labels={"output": "--output"}
    )
    if as_json:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else reports, indent=2))
    elif not quiet:
        for report in reports:
            click.echo(report["output"])
            for r in report["rms"]:
                click.echo(
                    f"  {r['mesh']} {r['view']}: RMS from the source render: plain {r['plain_rms']:.4f}, "
                    f"normal-mapped {r['normal_mapped_rms']:.4f}"
                )
