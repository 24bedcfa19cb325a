"""`texbake bake CONFIG...`: run one job, or a batch of them, and report what they wrote."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from texbake.cli.options import (
    FiniteFloat,
    allow_outside_option,
    cache_options,
    cache_root,
    handle_errors,
    json_option,
    out_option,
    quiet_option,
    set_threads,
    threads_option,
)
from texbake.targets import TARGETS


@click.command()
@click.argument("configs", nargs=-1, required=True, type=click.Path(path_type=str))
@out_option
@json_option
@quiet_option
@threads_option
@allow_outside_option
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="KEY=VALUE",
    help="Override a config value (bake.resolution=4096, meshes[0].path=crate_v2.obj); repeatable.",
)
@click.option(
    "--fixnan",
    is_flag=True,
    help="Repair NaN and Inf texels of input images from their neighbours "
    "(the config's `nonfinite: repair`; refused otherwise).",
)
@click.option(
    "--target",
    type=click.Choice(TARGETS),
    default=None,
    help="Engine the outputs are for (the config's `target:`; docs/targets.md).",
)
@click.option(
    "--only",
    default=None,
    metavar="TYPES",
    help="Bake only these map types and steps (ao,normal; pack, envmaps, probes, impostors, mesh).",
)
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=1,
    help="Configs baked at a time, each in its own process with its share of the cores.",
)
@click.option("--keep-going", is_flag=True, help="A failed job does not stop the others.")
@click.option(
    "--frames",
    default=None,
    metavar="RANGE",
    help="Bake each config once per frame (1-24, or 5): animated lights at that frame, {frame} in outputs.",
)
@click.option(
    "--progress",
    "progress_mode",
    type=click.Choice(["auto", "json", "none"]),
    default="auto",
    help="auto: a progress bar on a terminal; json: JSON lines on stderr per stage and chunk (pipeline UIs).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run the jobs on a Dask cluster: tcp://host:8786, or `local` for a LocalCluster (pip install"
    ' "texbake[dask]"; workers must see the same files at the same paths).',
)
@click.option(
    "--scheduler-timeout",
    type=FiniteFloat(min=0.1, max=3600),
    default=5.0,
    show_default=True,
    help="Seconds to reach the --scheduler before the batch is refused (exit 2).",
)
@click.option(
    "--report",
    "report_path",
    type=click.Path(dir_okay=False, path_type=str),
    default=None,
    metavar="FILE",
    help="Write the QA report (per map and layout, with the warnings) as JSON to FILE.",
)
@cache_options
@click.option("--dry-run", is_flag=True, help="Bake nothing: say what would be baked and why (as `texbake plan`).")
@handle_errors
def bake(
    configs: tuple[str, ...],
    out_dir: str | None,
    as_json: bool,
    quiet: bool,
    threads: int | None,
    allow_outside: bool,
    overrides: tuple[str, ...],
    fixnan: bool,
    target: str | None,
    only: str | None,
    jobs: int,
    keep_going: bool,
    frames: str | None,
    progress_mode: str,
    scheduler: str | None,
    scheduler_timeout: float,
    report_path: str | None,
    cache_dir: str | None,
    no_cache: bool,
    dry_run: bool,
) -> None:
    """Bake the maps of each CONFIG: YAML job files, folders of them, globs or batch files.

    Outputs whose inputs and settings have not changed come from the cache (--cache, TEXBAKE_CACHE):
    a re-run with nothing changed writes nothing.

    Exit codes: 0 when every job succeeded, 1 when one failed, 2 for a bad config or usage (before any
    work; two jobs writing one file count as that too).
    """
    if target is not None:
        overrides = (*overrides, f"target={target}")
    if fixnan:
        overrides = (*overrides, "nonfinite=repair")
    if dry_run:
        from texbake.cli.plan import show_plan

        show_plan(configs, out_dir, overrides, only, cache_dir, as_json, allow_outside, no_cache)
        return
    from texbake.config.loader import parse_override
    from texbake.pipeline.batch import expand

    set_threads(threads)
    pairs = tuple(parse_override(o) for o in overrides)
    only_list = [t.strip() for t in only.split(",") if t.strip()] if only is not None else None
    items = expand(configs, pairs)
    if frames is not None:
        items = _per_frame(items, frames)
    cache = cache_root(cache_dir, no_cache)
    report = _report_file(report_path, items)
    if len(items) == 1 and items[0].label == configs[0] and scheduler is None:
        _one(items[0], only_list, out_dir, as_json, quiet, allow_outside, progress_mode, cache, report)
    else:
        _batch(
            items,
            only_list,
            out_dir,
            as_json,
            quiet,
            allow_outside,
            jobs,
            keep_going,
            cache,
            threads,
            scheduler,
            report,
            scheduler_timeout,
        )


def _per_frame(items: list[Any], frames: str) -> list[Any]:
    """Every item once per frame of `frames` (bake.frame set; labelled config@frame)."""
    from dataclasses import replace

    from texbake.cli.options import parse_frames

    numbers = [f for f in parse_frames(frames) if f is not None]
    return [
        replace(item, overrides=(*item.overrides, ("bake.frame", f)), label=f"{item.label}@{f}")
        for item in items
        for f in numbers
    ]


def _report_file(path: str | None, items: list[Any]) -> Path | None:
    """The --report file, refused (exit 2) before any work if it cannot be written or is a config."""
    if path is None:
        return None
    from texbake.pipeline.plan import check_command_output

    return check_command_output("--report", path, [str(i.config) for i in items], (".json",))


def _write_report(path: Path | None, qa: dict[str, Any]) -> None:
    """The QA report as JSON, whole or not at all."""
    if path is None:
        return
    from texbake.io.atomic import OutputSet

    with OutputSet() as outputs:
        outputs.path(path).write_text(json.dumps(qa, indent=2) + "\n")


def _one(
    item: Any,
    only: list[str] | None,
    out_dir: str | None,
    as_json: bool,
    quiet: bool,
    allow_outside: bool,
    progress_mode: str,
    cache_dir: Path | None,
    report: Path | None = None,
) -> None:
    """One job, with the progress line on a terminal; `--json` prints a document also on failure."""
    from texbake.errors import TexbakeError
    from texbake.io.cache import Cache
    from texbake.pipeline.batch import load
    from texbake.pipeline.run import run_job
    from texbake.pipeline.warmup import cache_is_cold

    try:
        job = load(item, only)
        interactive = progress_mode == "auto" and sys.stderr.isatty() and not (quiet or as_json)
        out = Path(out_dir) if out_dir else None
        cache = Cache(cache_dir) if cache_dir is not None else None
        if progress_mode == "json":
            with _JsonProgress(item.label) as reporter:
                summary = run_job(job, out, reporter.stage, allow_outside=allow_outside, cache=cache)
        elif interactive:
            from texbake.cli.progress import StageBar

            # On a terminal the bar says when the first run compiles (nothing is printed otherwise: a
            # pipeline's log gets the one-line result).
            note = (
                "texbake: compiling kernels on this first run (`texbake warmup` does it ahead)"
                if cache_is_cold()
                else ""
            )
            with StageBar(note) as bar:
                summary = run_job(job, out, bar.stage, allow_outside=allow_outside, cache=cache)
        else:
            summary = run_job(job, out, allow_outside=allow_outside, cache=cache)
    except TexbakeError as exc:
        if as_json:
            errors = getattr(exc, "problems", [str(exc)])
            click.echo(
                json.dumps(
                    {"config": item.label, "error": str(exc), "errors": errors, "exit_code": exc.exit_code}, indent=2
                )
            )
            exc.json_reported = True  # type: ignore[attr-defined]
        raise
    doc = summary.to_dict()
    _write_report(report, doc["qa"])
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    elif not quiet:
        for warning in summary.warnings:
            click.echo(f"texbake: warning: {warning}", err=True)
        _print_summary(doc)


class _JsonProgress:
    """Progress as JSON lines on stderr: one per stage (config, mesh, stage, seconds since start) and,
    at most twice a second, one with the stage's `done` and `total` chunks."""

    def __init__(self, config: str) -> None:
        import time

        self.config, self.start, self.last = config, time.perf_counter(), 0.0
        self.mesh = self.name = ""
        self._previous: Any = None

    def __enter__(self) -> _JsonProgress:
        from texbake.progress import set_sink

        self._previous = set_sink(self.chunks)
        return self

    def __exit__(self, *exc: object) -> None:
        from texbake.progress import set_sink

        set_sink(self._previous)

    def _line(self, **extra: Any) -> None:
        import time

        line = {
            "config": self.config,
            "mesh": self.mesh,
            "stage": self.name,
            "seconds": round(time.perf_counter() - self.start, 3),
            **extra,
        }
        click.echo(json.dumps(line), err=True)

    def stage(self, mesh: str, stage: str) -> None:
        self.mesh, self.name = mesh, stage
        self._line()

    def chunks(self, done: int, total: int) -> None:
        import time

        now = time.perf_counter()
        if done == total or now - self.last >= 0.5:
            self.last = now
            self._line(done=done, total=total)


def _batch(
    items: list[Any],
    only: list[str] | None,
    out_dir: str | None,
    as_json: bool,
    quiet: bool,
    allow_outside: bool,
    jobs: int,
    keep_going: bool,
    cache: Path | None,
    threads: int | None,
    scheduler: str | None = None,
    report_file: Path | None = None,
    scheduler_timeout: float = 5.0,
) -> None:
    """Many jobs: a line per job as it ends, a table at the end; exit 0 only when all succeeded."""
    from texbake.pipeline.batch import run_batch

    ended: list[Any] = []

    def report(result: Any) -> None:
        ended.append(result)
        if not (quiet or as_json):
            detail = f"  {result.error}" if result.error else ""
            click.echo(f"{result.status:7} {result.seconds:7.2f} s  {_short(result.label)}{detail}", err=True)

    from texbake.errors import TexbakeError

    try:
        summary = run_batch(
            items,
            out_dir=Path(out_dir) if out_dir else None,
            only=only,
            allow_outside=allow_outside,
            jobs=jobs,
            keep_going=keep_going,
            report=report,
            cache=cache,
            threads=threads,
            scheduler=scheduler,
            scheduler_timeout=scheduler_timeout,
        )
    except TexbakeError as exc:  # refused before any work: a bad config, two jobs on one file
        if as_json:
            errors = getattr(exc, "problems", [str(exc)])
            click.echo(
                json.dumps({"jobs": [], "error": str(exc), "errors": errors, "exit_code": exc.exit_code}, indent=2)
            )
            exc.json_reported = True  # type: ignore[attr-defined]
        raise
    except KeyboardInterrupt as exc:  # a stop signal: the jobs that ended keep their files
        import signal

        from texbake.process import stopped_by

        signum = stopped_by() or getattr(exc, "signum", None) or signal.SIGINT
        done = sum(r.status == "ok" for r in ended)
        click.echo(
            f"texbake: stopped by {signal.Signals(signum).name} ({done} of {len(items)} jobs reported done);"
            " every job's files are whole or absent: finished jobs keep theirs, stopped ones wrote nothing",
            err=True,
        )
        sys.exit(128 + signum)
    doc = summary.to_dict()
    _write_report(report_file, doc["qa"])
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    elif not quiet:
        click.echo(
            f"{len(summary.jobs)} jobs: {doc['ok']} ok, {doc['failed']} failed, {doc['skipped']} skipped,"
            f" in {summary.seconds:.2f} s"
        )
        for j in summary.jobs:
            files = sum(len(m["outputs"]) for m in (j.summary or {}).get("meshes", []))
            use = (j.summary or {}).get("cache") or {}
            cached = f"  {use['baked']} baked, {use['restored'] + use['current']} cached" if use else ""
            click.echo(f"  {j.status:7} {j.seconds:7.2f} s  {files:3} files{cached}  {_short(j.label)}")
    if summary.exit_code:
        sys.exit(summary.exit_code)


def _listed(items: list[Any]) -> str:
    """Up to six items by name, else the first and last."""
    return ", ".join(map(str, items)) if len(items) <= 6 else f"{items[0]} ... {items[-1]}"


def _print_summary(s: dict[str, Any]) -> None:
    """One screen: per mesh, its layout and files, then seconds per stage."""
    width, height = s["resolution"]
    for m in s["meshes"]:
        layout = m["uv_method"] + (f" ({m['charts']} charts)" if m["charts"] else "")
        tiles, sets = m.get("tiles") or [], m.get("texture_sets") or []
        pieces = []
        if sets:
            pieces.append(f"{len(sets)} texture sets ({_listed(sets)})")
        if tiles:
            pieces.append(f"{len(tiles)} UDIM tiles ({_listed(tiles)})")
        where = f"{', '.join(pieces)} of {width}x{height}" if pieces else f"{width}x{height}"
        others = sorted({f"{o['width']}x{o['height']}" for o in m["outputs"] if o["width"]} - {f"{width}x{height}"})
        if others and pieces:  # tiles or sets of their own sizes (bake.tile_resolution, set_resolution)
            where += f" (some at {', '.join(others)})"
        click.echo(f"{m['name']}: {m['faces']} faces, UVs: {layout}, {m['coverage']:.1%} of {where} covered")
        rows = [("map", "file", "size", "pixels", "color space")]
        for o in m["outputs"]:
            size = f"{o['width']}x{o['height']}x{o['channels']}" if o["width"] else ""
            rows.append((o["kind"], _short(o["path"]), size, o["pixel_type"], o["colorspace"] or ""))
        widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
        for r in rows:
            click.echo("  " + "  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip())
        click.echo("  seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in m["seconds"].items()))
    if s.get("cache"):
        c = s["cache"]
        click.echo(f"cache: {c['baked']} baked, {c['restored']} put back, {c['current']} up to date ({c['path']})")
    click.echo(f"done in {s['seconds']:.2f} s")


def _short(path: str) -> str:
    try:
        return str(Path(path).relative_to(Path.cwd()))
    except ValueError:
        return path
