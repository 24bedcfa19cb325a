"""Child processes that never outlive texbake, and stopping on a signal.

Every child texbake starts (the guarded xatlas runs) goes through `run_child`,
which registers it while it runs. `stop_children()` kills them all at once: the
CLI calls it from its SIGINT/SIGTERM/SIGHUP handler, so a stopped bake leaves
no orphan. Children also ask the kernel to kill them if texbake itself dies
(`die_with_parent`, for a SIGKILL no handler sees).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import threading

_live: set[subprocess.Popen[bytes]] = set()
_lock = threading.Lock()
_stopping = threading.Event()
_signal: list[int] = []  # the first stop signal received

# Linux prctl option: the signal a process gets when its parent dies.
_PR_SET_PDEATHSIG = 1


class Stopped(BaseException):
    """Raised where work notices that texbake is being stopped (not an Exception: nothing swallows it)."""


def run_child(args: list[str], timeout: float) -> subprocess.CompletedProcess[bytes]:
    """Run `args` to completion with captured output, registered so `stop_children` can kill it.

    Raises
    ------
    subprocess.TimeoutExpired
        After `timeout` seconds (the child is killed first).
    Stopped
        When texbake is being stopped.
    """
    if _stopping.is_set():
        raise Stopped
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with _lock:
        _live.add(proc)
    try:
        out, err = proc.communicate(timeout=timeout)
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    finally:
        with _lock:
            _live.discard(proc)
    if _stopping.is_set():
        raise Stopped
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


def stop_children(signum: int | None = None) -> None:
    """Kill every running child and refuse new ones (called as texbake stops, with the signal if any)."""
    if signum is not None and not _signal:
        _signal.append(signum)
    _stopping.set()
    with _lock:
        for proc in list(_live):
            try:
                proc.kill()
            except OSError:
                pass


def raise_if_stopped() -> None:
    """Raise Stopped once texbake is being stopped: called where work may not go on (a stage starting,
    outputs about to be renamed into place), so a stop that some library swallowed still stops."""
    if _stopping.is_set():
        raise Stopped


def stopped_by() -> int | None:
    """The signal texbake is being stopped by, if one arrived."""
    return _signal[0] if _signal else None


def die_with_parent(parent: int) -> None:
    """In a child: be killed (SIGKILL) when the parent process dies; exit now if it already has."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the parent's handler still kills its children
        pass
    if os.getppid() != parent:
        os._exit(1)
