"""The Python API: a job from a file, a mapping or a LoadedJob, baked like `texbake bake` does it.

    import texbake
    summary = texbake.bake_job("crate.yaml", out_dir="build/crate", overrides={"bake.resolution": 2048})
    summary = texbake.bake_job({"version": 1, "meshes": [...], "bake": {...}}, base_dir="assets")

(`texbake.bake` is the package of bakers, so the function is `bake_job`.)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from texbake.config.loader import LoadedJob, load_job_data
from texbake.config.loader import load_job as _load_file
from texbake.pipeline.run import Progress, run_job
from texbake.summary import JobSummary

JobSource = str | Path | Mapping[str, Any] | LoadedJob
"""A config file's path, a config as a mapping, or a job already loaded."""


def load_job(
    config: JobSource,
    *,
    base_dir: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    only: Iterable[str] | None = None,
) -> LoadedJob:
    """Load and validate a job: a file exactly as `texbake validate` reads it, a mapping through the same checks.

    Parameters
    ----------
    base_dir : path, optional
        For a mapping: the folder its relative inputs and outputs are resolved against (default: the
        current folder).
    overrides : mapping, optional
        `--set` values by key path (`{"bake.resolution": 4096, "meshes[0].path": "crate_v2.obj"}`).
    only : map types and steps, optional
        `--only`: bake these maps (and pack, envmaps, probes, impostors, mesh) and nothing else.

    Raises
    ------
    ConfigError
        The first problem, named by file (or mapping), line and key.
    """
    pairs = list((overrides or {}).items())
    if isinstance(config, LoadedJob):
        if pairs or only is not None:
            raise TypeError("overrides and only apply to a config being loaded, not to a LoadedJob")
        return config
    if isinstance(config, Mapping):
        return load_job_data(dict(config), base_dir=base_dir, overrides=pairs, only=only)
    return _load_file(config, overrides=pairs, only=only)


def bake_job(
    config: JobSource,
    out_dir: str | Path | None = None,
    progress: Progress | None = None,
    *,
    base_dir: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    only: Iterable[str] | None = None,
    allow_outside: bool = False,
    cache: str | Path | None = None,
) -> JobSummary:
    """Bake a job (see `load_job` for `config`, `base_dir`, `overrides`, `only`) and return its summary.

    Parameters
    ----------
    out_dir : path, optional
        Folder output paths are relative to (default: the config's folder, or `base_dir`).
    progress : callable, optional
        `progress(mesh, stage)` as each stage starts.
    cache : path, optional
        Cache folder for incremental re-bakes (`texbake.io.cache.default_root()` is the CLI's); default
        none: everything is baked.

    Raises
    ------
    TexbakeError
        ConfigError for the config's problems (before any work), JobError/InputError for the rest; no
        file is left half-written.
    """
    job = load_job(config, base_dir=base_dir, overrides=overrides, only=only)
    from texbake.io.cache import Cache

    store = Cache(Path(cache).expanduser()) if cache is not None else None
    return run_job(
        job, Path(out_dir) if out_dir is not None else None, progress, allow_outside=allow_outside, cache=store
    )
