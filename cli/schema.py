"""`texbake schema`: the config's JSON Schema."""

from __future__ import annotations

import json

import click


@click.command()
def schema() -> None:
    """Print the config's JSON Schema (for editor completion and validation)."""
    from texbake.config.docs import json_schema

    click.echo(json.dumps(json_schema(), indent=2))
