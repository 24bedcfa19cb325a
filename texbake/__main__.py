"""`python -m texbake` runs the CLI."""

from texbake.cli.main import cli

cli()
