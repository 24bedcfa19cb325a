"""`texbake validate CONFIG`: check a config without baking."""

from __future__ import annotations

import json

import click

from texbake.cli.options import handle_errors, json_option


@click.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=str))
@json_option
@handle_errors
def validate(config: str, as_json: bool) -> None:
    """Check CONFIG (schema, references, files) without baking."""
    from texbake.config import load_job
    from texbake.pipeline.run import check_budget

    job = load_job(config)
    check_budget(job)
    if as_json:
        click.echo(json.dumps({"config": config, "valid": True, "config_hash": job.config_hash}))
    else:
        spec = job.spec
        w, h = spec.bake.resolution
        click.echo(f"{config}: valid ({len(spec.meshes)} meshes, {len(spec.bake.maps)} maps, {w}x{h})")
