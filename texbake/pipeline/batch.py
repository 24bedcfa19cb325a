"""Many jobs in one run: `texbake bake a.yaml b.yaml jobs/ batch.yaml [--jobs N] [--keep-going]`.

What a batch is:
- every argument is a config, a folder (its `*.yaml` / `*.yml`, sorted; not its subfolders), a glob
  (quoted, so the shell leaves it), or a batch file: a YAML file whose top key is `batch:`, holding
  `configs: [paths or globs]` and/or `template: base.yaml` with `items: [{mesh, name, set: {key:
  value}}]` or `meshes_glob: "assets/**/*_low.obj"` (one job per mesh: `meshes[0].path` and
  `meshes[0].name` set from it); `{stem}` in the template is the item's name or its mesh's file stem;
- every job is loaded and planned before any is baked: a bad config, or two jobs that would write the
  same file, stops the batch with exit 2 and nothing written;
- jobs run one after the other, or `--jobs N` at a time in N worker processes (each imports texbake
  once and takes jobs from a queue, with its share of the cores); each job's files appear whole or not
  at all. Without
  `--keep-going` the first failure lets the running jobs finish and starts no other.
"""

from __future__ import annotations

import glob as globbing
import os
import re
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from texbake.config.loader import LoadedJob, load_job, load_job_data
from texbake.errors import ConfigError, TexbakeError

CONFIG_SUFFIXES = (".yaml", ".yml")


@dataclass(frozen=True)
class BatchItem:
    """One job of a batch: a config file (or a template) and the `--set` values it gets.

    Attributes
    ----------
    config : Path
        The config file, or the template of a batch file's item.
    overrides : tuple of (key, value)
        Applied before validation (the CLI's --set first, then the item's own).
    label : str
        How the job is named in the summary (the config's path, or template[item]).
    """

    config: Path
    overrides: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    stem: str | None = None


@dataclass
class JobResult:
    """What became of one job of a batch."""

    label: str
    status: str  # ok, failed, skipped
    exit_code: int
    seconds: float = 0.0
    error: str | None = None
    summary: dict[str, Any] | None = None


@dataclass
class BatchSummary:
    """The whole batch: one result per job, in the order given."""

    jobs: list[JobResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def exit_code(self) -> int:
        """0 when every job succeeded, else the first failure's (1 a job failed, 2 a config was bad)."""
        return next((j.exit_code for j in self.jobs if j.status == "failed"), 0)

    def to_dict(self) -> dict[str, Any]:
        counts = {s: sum(j.status == s for j in self.jobs) for s in ("ok", "failed", "skipped")}
        qa = {"jobs": [j.summary["qa"] for j in self.jobs if j.summary and "qa" in j.summary]}
        return {"jobs": [vars(j) for j in self.jobs], **counts, "seconds": self.seconds, "qa": qa}


_BATCH_KEY = re.compile(rb"^batch[ \t]*:", re.MULTILINE)


def _is_batch_file(path: Path) -> bool:
    """True for a YAML file with a top-level `batch:` key (found by a line scan, not a parse: the job
    loader bounds and reports everything else about the file)."""
    try:
        with path.open("rb") as f:
            head = f.read(1 << 20)
    except OSError:
        return False
    return _BATCH_KEY.search(head) is not None


def _globbed(pattern: str, base: Path) -> list[Path]:
    found = sorted(Path(p) for p in globbing.glob(str(base / pattern), recursive=True))
    return [p for p in found if p.is_file()]


def _from_batch_file(path: Path, overrides: tuple[tuple[str, Any], ...]) -> list[BatchItem]:
    """The jobs a batch file lists."""
    from texbake.config.loader import MAX_CONFIG_BYTES

    where = f"{path}: batch"
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{path}: too large for a batch file (at most {MAX_CONFIG_BYTES >> 20} MiB)")
        data = yaml.safe_load(path.read_text(encoding="utf-8"))["batch"]
    except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError, TypeError, KeyError) as exc:
        detail = (
            "nested too deeply"
            if isinstance(exc, RecursionError)
            else str(exc).splitlines()[0]
            if str(exc)
            else type(exc).__name__
        )
        raise ConfigError(f"{path}: not a readable batch file: {detail}") from None
    if isinstance(data, list):
        data = {"configs": data}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: a mapping of configs, template, items, meshes_glob")
    unknown = sorted(set(data) - {"configs", "template", "items", "meshes_glob"})
    if unknown:
        raise ConfigError(f"{where}: unknown key '{unknown[0]}' (valid: configs, template, items, meshes_glob)")
    base = path.resolve().parent
    items: list[BatchItem] = []
    for entry in data.get("configs", []) or []:
        if not isinstance(entry, str):
            raise ConfigError(f"{where}.configs: entries are paths or globs, not {type(entry).__name__}")
        matched = _globbed(entry, base) if any(c in entry for c in "*?[") else [base / entry]
        if not matched:
            raise ConfigError(f"{where}.configs: '{entry}' matches no file")
        items += [BatchItem(p, overrides, str(p)) for p in matched]
    template = data.get("template")
    if (data.get("items") or data.get("meshes_glob")) and not template:
        raise ConfigError(f"{where}: items and meshes_glob need a template")
    if template:
        tpath = base / str(template)
        for i, item in enumerate(data.get("items", []) or []):
            if not isinstance(item, dict) or set(item) - {"set", "mesh", "name"}:
                raise ConfigError(f"{where}.items[{i}]: a mapping of set, mesh, name")
            own = list((item.get("set") or {}).items())
            if "mesh" in item:
                own.append(("meshes[0].path", str((base / str(item["mesh"])).resolve())))
            if "name" in item:
                own.append(("meshes[0].name", item["name"]))
            stem = item.get("name") or (Path(str(item["mesh"])).stem if "mesh" in item else None)
            items.append(BatchItem(tpath, overrides + tuple(own), f"{tpath}[{i}]", stem=stem and str(stem)))
        if data.get("meshes_glob"):
            meshes = _globbed(str(data["meshes_glob"]), base)
            if not meshes:
                raise ConfigError(f"{where}.meshes_glob: '{data['meshes_glob']}' matches no file")
            for mesh in meshes:
                pair = (("meshes[0].path", str(mesh.resolve())), ("meshes[0].name", mesh.stem))
                items.append(BatchItem(tpath, overrides + pair, f"{tpath}[{mesh.stem}]", stem=mesh.stem))
    return items


def expand(arguments: Iterable[str], overrides: Iterable[tuple[str, Any]] = ()) -> list[BatchItem]:
    """The jobs the command-line arguments name, in order (see the module's docstring)."""
    pairs = tuple(overrides)
    items: list[BatchItem] = []
    for arg in arguments:
        path = Path(arg)
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.suffix.lower() in CONFIG_SUFFIXES and p.is_file())
            if not found:
                raise ConfigError(f"{arg}: a folder without *.yaml configs")
            items += [BatchItem(p, pairs, str(p)) for p in found if not _is_batch_file(p)]
        elif not path.exists() and any(c in arg for c in "*?["):
            matched = _globbed(arg, Path.cwd())
            if not matched:
                raise ConfigError(f"{arg}: matches no file")
            items += [BatchItem(p, pairs, str(p)) for p in matched]
        elif path.is_file() and _is_batch_file(path):
            items += _from_batch_file(path, pairs)
        else:
            items.append(BatchItem(path, pairs, arg))
    return items


def load(item: BatchItem, only: Iterable[str] | None = None) -> LoadedJob:
    """Load one job; a template item with `{stem}` in its outputs gets the mesh's stem there."""
    if item.stem is None:
        return load_job(item.config, item.overrides, only)
    from texbake.config.loader import parse_text, read_config

    # The template's text with the stem filled in, read within the config bounds.
    data, _ = parse_text(read_config(item.config).replace("{stem}", item.stem), item.config)
    return load_job_data(data, item.config, item.config.resolve().parent, item.overrides, only)


def check_clashes(jobs: list[tuple[BatchItem, LoadedJob]], out_dir: Path | None, allow_outside: bool) -> None:
    """Refuse, before work, two jobs of the batch that would write one file (ConfigError naming both)."""
    from texbake.pipeline.plan import check_outputs

    owner: dict[Path, tuple[int, str]] = {}
    for index, (item, job) in enumerate(jobs):
        for out in check_outputs(job, out_dir, allow_outside):
            other = owner.setdefault(out.path, (index, item.label))
            if other[0] != index:
                raise ConfigError(
                    f"{item.label}: writes {out.path}, as {other[1]} does (two jobs of the batch, one file)"
                )


def _cores() -> int:
    return max(1, len(os.sched_getaffinity(0)))


def run_batch(
    items: list[BatchItem],
    *,
    out_dir: Path | None = None,
    only: Iterable[str] | None = None,
    allow_outside: bool = False,
    jobs: int = 1,
    keep_going: bool = False,
    report: Callable[[JobResult], None] | None = None,
    cache: Path | None = None,
    threads: int | None = None,
    scheduler: str | None = None,
    scheduler_timeout: float = 5.0,
) -> BatchSummary:
    """Load and plan every job, then bake them; `report(result)` as each one ends.

    `cache` is the cache folder the jobs share (None: no cache); `threads` the threads of each worker
    process with `jobs` > 1 (default: the cores shared out); `scheduler` a Dask scheduler's address, or
    `local` for a LocalCluster of `jobs` workers (texbake.pipeline.distributed).

    Raises
    ------
    ConfigError
        A config is bad or two jobs clash (without `keep_going`; with it a bad config is that job's failure).
    """
    from texbake.pipeline.run import run_job

    start = time.perf_counter()
    only_list = list(only) if only is not None else None
    batch = BatchSummary()
    results: dict[int, JobResult] = {}  # by the job's place in `items`
    loaded: list[tuple[int, BatchItem, LoadedJob]] = []
    for index, item in enumerate(items):
        try:
            loaded.append((index, item, load(item, only_list)))
        except ConfigError as exc:
            if not keep_going:
                raise
            results[index] = JobResult(item.label, "failed", 2, error=str(exc))
            if report is not None:
                report(results[index])
    check_clashes([(item, job) for _, item, job in loaded], out_dir, allow_outside)
    failed = threading.Event()

    def finish(index: int, result: JobResult) -> None:
        results[index] = result
        if result.status == "failed":
            failed.set()
        if report is not None:
            report(result)

    args: RunArgs = (out_dir, only_list, allow_outside, cache)
    if scheduler is not None:
        from texbake.pipeline.distributed import run_on_dask

        workers = jobs if jobs > 1 else _cores()
        run_on_dask(loaded, args, scheduler, workers, threads, keep_going, failed, finish, scheduler_timeout)
    elif jobs <= 1 or len(loaded) <= 1:
        for index, item, job in loaded:
            if failed.is_set() and not keep_going:
                finish(index, JobResult(item.label, "skipped", 0))
                continue
            t0 = time.perf_counter()
            try:
                summary = run_job(job, out_dir, allow_outside=allow_outside, cache=_cache(cache))
                finish(index, JobResult(item.label, "ok", 0, time.perf_counter() - t0, summary=summary.to_dict()))
            except TexbakeError as exc:
                code = 2 if isinstance(exc, ConfigError) else 1
                finish(index, JobResult(item.label, "failed", code, time.perf_counter() - t0, error=str(exc)))
    else:
        _run_children(loaded, args, jobs, threads, keep_going, failed, finish)
    batch.jobs = [results[i] for i in sorted(results)]
    batch.seconds = time.perf_counter() - start
    return batch


def _init_worker(parent: int, threads: int) -> None:
    """A batch worker process: dies with the batch, stops cleanly on SIGTERM, uses its share of the cores."""
    import signal

    import numba

    from texbake.process import Stopped, die_with_parent

    die_with_parent(parent)

    def stop(signum: int, frame: object) -> None:
        raise Stopped  # unwinds the job: its temporary files are removed

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]


def _cache(root: Path | None) -> Any:
    """The Cache at `root`, or None."""
    if root is None:
        return None
    from texbake.io.cache import Cache

    return Cache(root)


RunArgs = tuple[Path | None, list[str] | None, bool, Path | None]
"""What every job of a batch is run with: (out_dir, only, allow_outside, cache folder)."""


def _work(item: BatchItem, args: RunArgs) -> JobResult:
    """One job in a worker process, its failure a result (the batch goes on or stops as asked)."""
    from texbake.pipeline.run import run_job

    out_dir, only, allow_outside, cache = args
    t0 = time.perf_counter()
    try:
        summary = run_job(load(item, only), out_dir, allow_outside=allow_outside, cache=_cache(cache))
        return JobResult(item.label, "ok", 0, time.perf_counter() - t0, summary=summary.to_dict())
    except TexbakeError as exc:
        return JobResult(item.label, "failed", exc.exit_code, time.perf_counter() - t0, error=str(exc))


def _run_children(
    loaded: list[tuple[int, BatchItem, LoadedJob]],
    args: RunArgs,
    jobs: int,
    threads: int | None,
    keep_going: bool,
    failed: threading.Event,
    finish: Callable[[int, JobResult], None],
) -> None:
    """Run the jobs in `jobs` worker processes (spawned; each imports texbake once and takes jobs from a
    queue, with `threads` threads, default cores / jobs). A stop terminates the workers (SIGTERM: each
    removes its job's temporary files); they also die with this process."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    workers = min(jobs, len(loaded))
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        workers,
        mp_context=context,
        initializer=_init_worker,
        initargs=(os.getpid(), threads or max(1, _cores() // workers)),
    )
    try:
        pending = {pool.submit(_work, item, args): (index, item) for index, item, _ in loaded}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                index, item = pending.pop(future)
                if future.cancelled():
                    finish(index, JobResult(item.label, "skipped", 0))
                    continue
                finish(index, future.result())
            if failed.is_set() and not keep_going:
                for future in list(pending):
                    if future.cancel():
                        index, item = pending.pop(future)
                        finish(index, JobResult(item.label, "skipped", 0))
    except BaseException:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
