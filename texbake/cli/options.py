"""Options shared by several commands, and the error-to-exit-code mapping."""

from __future__ import annotations

import functools
import os
import sys
from typing import Any, Callable

import click

json_option = click.option("--json", "as_json", is_flag=True, help="Print a machine-readable JSON summary on stdout.")
quiet_option = click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
out_option = click.option(
    "--out",
    "-o",
    "out_dir",
    type=click.Path(file_okay=False, path_type=str),
    default=None,
    help="Folder that output paths are relative to (default: the config's folder).",
)
threads_option = click.option(
    "--threads", "-j", type=click.IntRange(min=1), default=None, help="Worker threads (default: all cores)."
)


def set_threads(threads: int | None) -> None:
    """Limit the compiled kernels' thread pool."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def handle_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn texbake errors into one line on stderr and the exit code; `--debug` shows tracebacks."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from texbake.errors import TexbakeError

        debug = bool(click.get_current_context().find_root().params.get("debug"))
        try:
            return func(*args, **kwargs)
        except click.ClickException:
            raise  # usage errors: click prints them and exits 2
        except TexbakeError as exc:
            if debug:
                raise
            click.echo(f"texbake: error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except BrokenPipeError:
            # The reader went away (`texbake ... | head`): nothing more to say to it.
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            sys.exit(1)
        except KeyboardInterrupt:
            click.echo("texbake: interrupted; no output was written", err=True)
            sys.exit(130)
        except Exception as exc:  # noqa: BLE001 - last line of defence for the user
            if debug:
                raise
            click.echo(f"texbake: internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", err=True)
            sys.exit(1)

    return wrapper
