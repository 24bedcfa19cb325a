"""Options shared by several commands, and the error-to-exit-code mapping."""

from __future__ import annotations

import functools
import io
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import click

from texbake.process import Stopped as _Stopped
from texbake.process import stopped_by
from texbake.targets import TARGETS


class FiniteFloat(click.FloatRange):
    """A float option that must be finite (no nan or inf), within an optional range: the config's rule for
    numbers, so a command line cannot ask for what a config cannot."""

    name = "finite float"

    def _describe_range(self) -> str:
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        import math

        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


class LazyChoice(click.Choice):
    """A choice among a registry's names, read when a value is parsed or help is shown: the command line
    spells no list out, and `texbake --help` still imports no library layer."""

    def __init__(self, names: Callable[[], Sequence[str]]) -> None:
        self._names = names
        super().__init__(())

    @classmethod
    def of(cls, module: str, table: str) -> LazyChoice:
        """The keys of registry `table` in `module` (imported when the choice is first read)."""
        from importlib import import_module

        return cls(lambda: list(getattr(import_module(module), table)))

    @property  # type: ignore[override]  # click.Choice keeps a plain attribute
    def choices(self) -> Sequence[str]:
        return tuple(self._names())

    @choices.setter
    def choices(self, value: Sequence[str]) -> None:
        pass  # the registry's names, always


FINITE = FiniteFloat()
"""Any finite float."""

json_option = click.option("--json", "as_json", is_flag=True, help="Print a machine-readable JSON summary on stdout.")
quiet_option = click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
target_option = click.option(
    "--target",
    type=click.Choice(TARGETS),
    default=TARGETS[0],
    show_default=True,
    help="Engine the files are for: sets the conventions that differ between consumers (docs/targets.md).",
)
out_option = click.option(
    "--out",
    "-o",
    "out_dir",
    type=click.Path(file_okay=False, path_type=str),
    default=None,
    help="Folder that output paths are relative to (default: the config's folder).",
)
allow_outside_option = click.option(
    "--allow-outside", is_flag=True, help="Let outputs lie outside the output folder (../ or absolute paths)."
)


def cache_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """--cache DIR and --no-cache (the cache folder: --cache, else TEXBAKE_CACHE, else the user cache folder)."""
    command = click.option("--no-cache", is_flag=True, help="Bake everything; read and write no cache.")(command)
    return click.option(
        "--cache",
        "cache_dir",
        type=click.Path(file_okay=False, path_type=str),
        default=None,
        metavar="DIR",
        help="Cache folder for incremental re-bakes (default: $TEXBAKE_CACHE, else the user cache folder).",
    )(command)


def cache_root(cache_dir: str | None, no_cache: bool = False) -> Any:
    """The cache folder a command uses (a Path), or None with --no-cache."""
    from pathlib import Path

    if no_cache:
        return None
    if cache_dir is not None:
        return Path(cache_dir)
    from texbake.io.cache import default_root

    return default_root()


threads_option = click.option(
    "--threads", "-j", type=click.IntRange(min=1), default=None, help="Worker threads (default: all cores)."
)


def set_threads(threads: int | None) -> None:
    """Limit the compiled kernels' thread pool."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]  # numba sets it at import


def install_signal_handlers() -> None:
    """SIGINT, SIGTERM and SIGHUP stop texbake the same way: children killed at once, then the
    stack unwinds (temporary files removed, nothing half-written), exit 128 + signal."""
    import signal

    def stop(signum: int, frame: object) -> None:
        from texbake.process import stop_children

        stop_children(signum)
        raise Interrupted(signum)

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)
    # A stop raised where Python cannot propagate it (a weakref callback during an import) is "ignored":
    # say nothing of it; the job still stops at its next stage (texbake.process.raise_if_stopped).
    default_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        if not isinstance(info.exc_value, Interrupted):
            default_hook(info)

    sys.unraisablehook = unraisable
    # A file-size limit (ulimit -f) makes a write fail with an error instead of killing the process.
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived (a KeyboardInterrupt, so code that lets Ctrl-C through lets it through)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def quiet_libraries() -> None:
    """Library chatter stays off the user's terminal: texbake reports what matters itself, one line each.

    Python warnings (numpy's RuntimeWarnings) are ignored, and what native libraries print straight to
    file descriptor 2 (libpng's "libpng error: ..." lines) goes to /dev/null, while texbake's own
    messages keep the real stderr (a duplicate of it becomes sys.stderr).
    """
    import warnings

    warnings.simplefilter("ignore")
    try:
        if sys.stderr.fileno() != 2:  # already redirected (a test runner's capture): leave it
            return
        sys.stderr.flush()
        real = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        sys.stderr = os.fdopen(real, "w", buffering=1, encoding=sys.stderr.encoding, errors="backslashreplace")
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):  # no real descriptor 2: leave it
        pass


def one_line(message: str) -> str:
    """A message on one line, printable (native libraries' errors can span several, and quote raw bytes)."""
    lines = (line.strip() for line in message.splitlines())
    return "; ".join("".join(c if c.isprintable() else "?" for c in line) for line in lines if line)


def handle_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn texbake errors into one line on stderr and the exit code; `--debug` shows tracebacks."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        debug = bool(click.get_current_context().find_root().params.get("debug"))
        try:
            return func(*args, **kwargs)
        except (click.ClickException, click.exceptions.Exit, SystemExit):
            raise  # usage errors (click prints them, exit 2) and deliberate exits
        except BaseException as exc:  # noqa: BLE001 - every failure becomes one line and an exit code
            if isinstance(exc, BrokenPipeError):
                # The reader went away (`texbake ... | head`): nothing more to say to it.
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                sys.exit(1)
            message, code = _failure(exc)
            if debug:
                traceback.print_exc()
            if kwargs.get("as_json") and not getattr(exc, "json_reported", False):
                # `--json` prints one document also on failure (a command that printed its own says so).
                click.echo(json_failure(exc, message, code))
            click.echo(message, err=True)
            sys.exit(code)

    return wrapper


def json_failure(exc: BaseException, message: str, code: int) -> str:
    """The JSON document `--json` prints for a failure: the error, every problem of a config, the exit code."""
    import json

    lines = [line.removeprefix("texbake: error: ") for line in message.splitlines()]
    problems = getattr(exc, "problems", None) or lines
    return json.dumps({"error": lines[0], "errors": list(problems), "exit_code": code}, indent=2)


def _failure(exc: BaseException) -> tuple[str, int]:
    """The one line and the exit code for a failure.

    Once a stop signal has arrived, whatever it interrupted (a library may wrap the KeyboardInterrupt
    in an error of its own) is reported as the stop.
    """
    import signal

    from texbake.errors import ConfigError, TexbakeError

    signum = stopped_by()
    if signum is None and isinstance(exc, (KeyboardInterrupt, _Stopped)):
        signum = getattr(exc, "signum", None) or signal.SIGINT
    if signum is not None:
        return f"texbake: stopped by {signal.Signals(signum).name}; no output was written", 128 + signum
    if isinstance(exc, ConfigError) and len(exc.problems) > 1:
        # Every problem of a config on its own line, so one CI run shows them all.
        lines = [f"texbake: error: {one_line(p)}" for p in exc.problems]
        if exc.total > len(exc.problems):
            lines.append(f"texbake: error: ... and {exc.total - len(exc.problems)} more")
        return "\n".join(lines), exc.exit_code
    if isinstance(exc, TexbakeError):
        return f"texbake: error: {one_line(str(exc))}", exc.exit_code
    if isinstance(exc, MemoryError):
        return "texbake: error: out of memory (lower the sizes, supersampling or sample counts)", 1
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"texbake: error: {where}{one_line(str(exc.strerror or exc))}", 1
    return f"texbake: internal error: {type(exc).__name__}: {one_line(str(exc))} (run with --debug for a traceback)", 1


MAX_FRAMES = 100_000
"""Frames one `--frames` range may hold (a sequence of more is several runs, not a typo)."""


def parse_frames(text: str | None) -> list[int | None]:
    """`--frames 1-24` (or `5`) as frame numbers, at most MAX_FRAMES; no option: [None]."""
    import re

    if text is None:
        return [None]
    m = re.fullmatch(r"(-?\d+)(?:-(-?\d+))?", text.strip())
    if not m:
        raise click.BadParameter(f"'{text}' is not a frame or a range like 1-24", param_hint="--frames")
    first, last = int(m.group(1)), int(m.group(2) or m.group(1))
    if last < first:
        raise click.BadParameter(f"'{text}': the range ends before it starts", param_hint="--frames")
    if last - first + 1 > MAX_FRAMES:
        raise click.BadParameter(
            f"'{text}' is {last - first + 1:,} frames; one run takes at most {MAX_FRAMES:,}", param_hint="--frames"
        )
    return list(range(first, last + 1))
