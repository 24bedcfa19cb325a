"""`texbake warmup`: compile every kernel now (when a pipeline image is built), not in the first bake."""

from __future__ import annotations

import click

from texbake.cli.options import handle_errors, quiet_option


@click.command()
@quiet_option
@handle_errors
def warmup(quiet: bool) -> None:
    """Compile texbake's kernels into numba's cache by baking a tiny job of every map type.

    Run it once where texbake is installed (a Dockerfile's RUN line): bakes in containers of that image
    then start warm. With a read-only install, set NUMBA_CACHE_DIR to a writable folder for both.
    """
    from texbake.pipeline.warmup import cache_is_cold
    from texbake.pipeline.warmup import warmup as run

    if not quiet and cache_is_cold():
        click.echo("texbake: compiling kernels (first run only)...", err=True)
    report = run()
    if not quiet:
        state = "compiled" if report["cold"] else "already compiled; checked"
        click.echo(f"texbake: kernels {state} in {report['seconds']:.1f} s")
