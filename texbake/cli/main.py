"""The `texbake` command group. Heavy libraries load only inside commands."""

from __future__ import annotations

import click

from texbake._version import __version__
from texbake.cli.bake import bake
from texbake.cli.info import info
from texbake.cli.schema import schema
from texbake.cli.texture import texture
from texbake.cli.unwrap import unwrap
from texbake.cli.validate import validate


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="texbake")
@click.option("--debug", is_flag=True, help="Show tracebacks for errors.")
def cli(debug: bool) -> None:
    """Texture baking for game-asset and VFX pipelines.

    Exit codes: 0 success, 1 a job failed, 2 bad usage or config.
    """


cli.add_command(bake)
cli.add_command(validate)
cli.add_command(info)
cli.add_command(schema)
cli.add_command(texture)
cli.add_command(unwrap)
