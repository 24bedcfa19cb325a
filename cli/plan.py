"""`texbake plan CONFIG...` (and `bake --dry-run`): what a bake would do, and why, without baking."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from texbake.cli.options import allow_outside_option, cache_options, handle_errors, json_option, out_option


@click.command()
@click.argument("configs", nargs=-1, required=True, type=click.Path(path_type=str))
@out_option
@json_option
@allow_outside_option
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config value; repeatable.")
@click.option("--only", default=None, metavar="TYPES", help="Plan only these map types and steps.")
@cache_options
@handle_errors
def plan(
    configs: tuple[str, ...],
    out_dir: str | None,
    as_json: bool,
    allow_outside: bool,
    overrides: tuple[str, ...],
    only: str | None,
    cache_dir: str | None,
    no_cache: bool,
) -> None:
    """Say what `texbake bake` would bake, put back from the cache or leave alone, and why.

    For each output: `bake` (with the inputs or settings that changed since the last bake into this
    folder), `restore` (cached; the file is missing or was changed) or `current`. Nothing is written.
    """
    show_plan(configs, out_dir, overrides, only, cache_dir, as_json, allow_outside, no_cache)


def show_plan(
    configs: tuple[str, ...],
    out_dir: str | None,
    overrides: tuple[str, ...],
    only: str | None,
    cache_dir: str | None,
    as_json: bool,
    allow_outside: bool,
    no_cache: bool = False,
) -> None:
    """Print the plan of every job (exit 2 for a bad config, as bake)."""
    from texbake.cli.options import cache_root
    from texbake.config.loader import parse_override
    from texbake.io.cache import Cache
    from texbake.pipeline.batch import check_clashes, expand, load

    pairs = tuple(parse_override(o) for o in overrides)
    only_list = [t.strip() for t in only.split(",") if t.strip()] if only is not None else None
    items = expand(configs, pairs)
    jobs = [(item, load(item, only_list)) for item in items]
    check_clashes(jobs, Path(out_dir) if out_dir else None, allow_outside)
    import tempfile

    root = cache_root(cache_dir, no_cache)
    with tempfile.TemporaryDirectory(prefix="texbake-plan-") as empty:  # --no-cache: an empty cache
        documents = _plans(jobs, out_dir, allow_outside, Cache(root if root is not None else empty))
    _print(documents, as_json, root)


def _plans(jobs: list[tuple[Any, Any]], out_dir: str | None, allow_outside: bool, cache: Any) -> list[dict[str, Any]]:
    """One document per job: its units, each with the action and reasons."""
    from texbake.pipeline.cache import plan_units
    from texbake.pipeline.plan import check_outputs

    documents: list[dict[str, Any]] = []
    for item, job in jobs:
        out = Path(out_dir) if out_dir else None
        planned = check_outputs(job, out, allow_outside)
        try:
            statuses = plan_units(job, planned, cache, out or job.base_dir)
        except OSError as exc:
            documents.append({"config": item.label, "error": f"{exc.filename}: {exc.strerror or exc}"})
            continue
        units = [
            {"unit": s.unit.label, "action": s.action, "why": s.why, "files": [str(o.path) for o in s.unit.outputs]}
            for s in statuses
        ]
        documents.append({"config": item.label, "units": units})
    return documents


def _print(documents: list[dict[str, Any]], as_json: bool, root: Path | None) -> None:
    if as_json:
        click.echo(json.dumps({"cache": str(root) if root else None, "jobs": documents}, indent=2))
        return
    for doc in documents:
        click.echo(doc["config"])
        if "error" in doc:
            click.echo(f"  cannot plan: {doc['error']}")
            continue
        for u in doc["units"]:
            click.echo(f"  {u['action']:8} {u['unit']}")
            for reason in u["why"]:
                click.echo(f"           {reason}")
    counts: dict[str, int] = {}
    for doc in documents:
        for u in doc.get("units", []):
            counts[u["action"]] = counts.get(u["action"], 0) + 1
    click.echo(", ".join(f"{n} {a}" for a, n in sorted(counts.items())) or "nothing to do")
