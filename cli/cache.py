"""`texbake cache info|clear`: the cache of incremental re-bakes."""

from __future__ import annotations

import json

import click

from texbake.cli.options import handle_errors, json_option


@click.group()
def cache() -> None:
    """The cache `bake` keeps outputs, UV layouts and parsed meshes in (--cache, $TEXBAKE_CACHE, else the
    user cache folder). Entries are verified when read; deleting the folder is always safe."""


_dir_option = click.option(
    "--cache",
    "cache_dir",
    type=click.Path(file_okay=False, path_type=str),
    default=None,
    metavar="DIR",
    help="The cache folder (default: $TEXBAKE_CACHE, else the user cache folder).",
)


@cache.command()
@_dir_option
@json_option
@handle_errors
def info(cache_dir: str | None, as_json: bool) -> None:
    """Where the cache is and what it holds."""
    from texbake.cli.options import cache_root
    from texbake.io.cache import Cache

    report = Cache(cache_root(cache_dir)).info()
    if as_json:
        click.echo(json.dumps(report, indent=2))
        return
    entries = ", ".join(f"{n} {kind}" for kind, n in sorted(report["entries"].items())) or "no entries"
    click.echo(f"{report['path']}: {entries}; {report['blobs']} files, {report['bytes'] / 2**20:.1f} MiB")


@cache.command()
@_dir_option
@handle_errors
def clear(cache_dir: str | None) -> None:
    """Remove everything the cache holds (the next bake bakes everything)."""
    from texbake.cli.options import cache_root
    from texbake.io.cache import Cache

    store = Cache(cache_root(cache_dir))
    freed = store.clear()
    click.echo(f"{store.root}: cleared, {freed / 2**20:.1f} MiB freed")
