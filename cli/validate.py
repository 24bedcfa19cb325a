"""`texbake validate CONFIG`: find, before any work, what `bake` would fail on."""

from __future__ import annotations

import json
from pathlib import Path

import click

from texbake.cli.options import allow_outside_option, handle_errors, json_option, out_option


@click.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=str))
@out_option
@json_option
@allow_outside_option
@handle_errors
def validate(config: str, out_dir: str | None, as_json: bool, allow_outside: bool) -> None:
    """Check CONFIG without baking: schema, references, outputs (writable, no clashes, no input
    overwritten), and every input opened (meshes parsed, image headers, color spaces)."""
    from texbake.config import load_job
    from texbake.pipeline.budget import check_budget
    from texbake.pipeline.plan import check_inputs, check_outputs

    job = load_job(config)
    check_budget(job)
    planned = check_outputs(job, Path(out_dir) if out_dir else None, allow_outside)
    check_inputs(job)
    if as_json:
        outputs = [str(o.path) for o in planned]
        click.echo(json.dumps({"config": config, "valid": True, "config_hash": job.config_hash, "outputs": outputs}))
    else:
        spec = job.spec
        w, h = spec.bake.resolution
        # The pieces the plan found: texture sets and UDIM tiles, where there are any.
        sets = {o.piece.material for o in planned if o.piece.material is not None}
        tiles = {o.piece.tile for o in planned if o.piece.tile is not None}
        pieces = "".join(
            f", {len(found)} {name}" for found, name in ((sets, "texture sets"), (tiles, "UDIM tiles")) if found
        )
        click.echo(f"{config}: valid ({len(spec.meshes)} meshes, {len(spec.bake.maps)} maps, {w}x{h}{pieces})")
