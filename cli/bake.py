"""`texbake bake CONFIG`: run a job and report what it wrote."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from texbake.cli.options import (
    allow_outside_option,
    handle_errors,
    json_option,
    out_option,
    quiet_option,
    set_threads,
    threads_option,
)


@click.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=str))
@out_option
@json_option
@quiet_option
@threads_option
@allow_outside_option
@handle_errors
def bake(
    config: str, out_dir: str | None, as_json: bool, quiet: bool, threads: int | None, allow_outside: bool
) -> None:
    """Bake the maps of CONFIG (a YAML job file)."""
    from texbake.config import load_job
    from texbake.pipeline.run import run_job

    set_threads(threads)
    job = load_job(config)
    interactive = sys.stderr.isatty() and not (quiet or as_json)
    if interactive:
        from rich.console import Console

        console = Console(stderr=True)
        with console.status("starting") as status:
            summary = run_job(
                job,
                Path(out_dir) if out_dir else None,
                lambda mesh, stage: status.update(f"{mesh}: {stage}"),
                allow_outside=allow_outside,
            )
    else:
        summary = run_job(job, Path(out_dir) if out_dir else None, allow_outside=allow_outside)
    if as_json:
        click.echo(json.dumps(summary.to_dict(), indent=2))
    elif not quiet:
        for warning in summary.warnings:
            click.echo(f"texbake: warning: {warning}", err=True)
        _print_summary(summary.to_dict())


def _print_summary(s: dict[str, Any]) -> None:
    """One screen: per mesh, its layout and files, then seconds per stage."""
    width, height = s["resolution"]
    for m in s["meshes"]:
        layout = m["uv_method"] + (f" ({m['charts']} charts)" if m["charts"] else "")
        click.echo(f"{m['name']}: {m['faces']} faces, UVs: {layout}, {m['coverage']:.1%} of {width}x{height} covered")
        rows = [("map", "file", "size", "pixels", "color space")]
        for o in m["outputs"]:
            size = f"{o['width']}x{o['height']}x{o['channels']}" if o["width"] else ""
            rows.append((o["kind"], _short(o["path"]), size, o["pixel_type"], o["colorspace"] or ""))
        widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
        for r in rows:
            click.echo("  " + "  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip())
        click.echo("  seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in m["seconds"].items()))
    click.echo(f"done in {s['seconds']:.2f} s")


def _short(path: str) -> str:
    try:
        return str(Path(path).relative_to(Path.cwd()))
    except ValueError:
        return path
