"""`texbake preview JOB.yaml -o preview.png`: pictures of what a job baked, plain and with its maps."""

from __future__ import annotations

import json
from typing import Any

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
def preview(configs: tuple[str, ...], output: str, views: str | None, turntable: int | None, size: int,
            out_dir: str | None, as_json: bool, quiet: bool, threads: int | None) -> None:  # fmt: skip
    """Render every baked mesh of each CONFIG under a fixed light rig: plain, with each baked map alone
    (every albedo, the light map, the normal map in its own space, AO) and with all of them, beside its
    high-poly source when it has one; impostors from their atlases beside the mesh. One sheet per config;
    each panel's label names what it shows. Bake first."""
    from pathlib import Path

    from texbake._version import __version__
    from texbake.config.loader import load_job
    from texbake.errors import ConfigError
    from texbake.io.atomic import OutputSet
    from texbake.io.color import SRGB
    from texbake.io.images import write_image
    from texbake.pipeline.plan import check_command_output, input_files, planned_outputs
    from texbake.pipeline.preview import preview as make_preview

    set_threads(threads)
    if len(configs) > 1 and "{config}" not in output:
        raise ConfigError(f"--output '{output}': several configs need {{config}} in the name (one sheet each)")
    jobs = [load_job(c) for c in configs]
    names = [output.replace("{config}", Path(c).stem) for c in configs]
    if len(set(names)) != len(names):
        raise ConfigError(f"--output '{output}': two configs share a name: {{config}} must tell them apart")
    # Never over a file a job reads (its config, meshes, textures) nor one it baked (a map the sheet shows).
    reads = [*configs, *(str(p) for job in jobs for p, _, _ in input_files(job))]
    reads += [str(o.path) for job in jobs for o in planned_outputs(job, Path(out_dir) if out_dir else None)]
    targets = [check_command_output("--output", n, reads, (".png",)) for n in names]
    reports: list[dict[str, Any]] = []
    with OutputSet() as outputs:
        for job, name, target in zip(jobs, names, targets):
            result = make_preview(job, Path(out_dir) if out_dir else None, views.split(",") if views else None,
                                  turntable, size)  # fmt: skip
            write_image(outputs.path(target), result.sheet, pixel_type="uint8", colorspace=SRGB,
                        metadata={"Software": f"texbake {__version__}"})  # fmt: skip
            reports.append({"config": str(job.path), "output": name, "rms": result.rms})
    if as_json:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else reports, indent=2))
    elif not quiet:
        for report in reports:
            click.echo(report["output"])
            for r in report["rms"]:
                click.echo(f"  {r['mesh']} {r['view']}: RMS from the source render: plain {r['plain_rms']:.4f}, "
                           f"normal-mapped {r['normal_mapped_rms']:.4f}")  # fmt: skip
