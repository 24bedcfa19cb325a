"""Atomic file writes: temporary files in the target folders, renamed into place together.

Writers (images, meshes) write to whatever path they are given; this module
decides what that path is. A failed or interrupted job leaves no partial file
under a final name, no temporary file, no folder it made, and the files that
were there before it untouched.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path

from texbake.errors import JobError, TexbakeError
from texbake.process import raise_if_stopped

# A temporary or backup file of an OutputSet: `.NAME.texbake-PID.RANDOM.tmpEXT` or `.NAME.texbake-PID.bak`.
_LEFTOVER = re.compile(r"\..+\.texbake-(\d+)\.(?:[^.]+\.tmp(?:\.[^.]*)?|bak)")


def _alive(pid: int) -> bool:
    """True if process `pid` exists (then its files are not leftovers, even if it is not texbake)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by someone else
    return True


class OutputSet:
    """Files of one job, written to temporary names and renamed together.

    Use as a context manager: `path(final)` gives the temporary path to write;
    on a clean exit every file is renamed into place (all or none: a failed
    rename puts back what was there), on an exception every temporary file and
    every folder the set made is removed, and a TexbakeError's message names
    the final paths, not the temporary ones.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []
        self._made_dirs: list[Path] = []
        self._swept: set[Path] = set()

    def path(self, final: str | Path) -> Path:
        """A temporary path beside `final` (same extension) to write it to: `.STEM.texbake-PID.RANDOM.tmpEXT`,
        so a later run can tell its own kind's leftovers from a live process's."""
        target = Path(final)
        try:
            self._make_parents(target.parent)
            self._sweep(target.parent)
            fd, name = tempfile.mkstemp(
                prefix=f".{target.stem}.texbake-{os.getpid()}.", suffix=f".tmp{target.suffix}", dir=target.parent
            )
        except OSError as exc:
            raise JobError(f"{target}: cannot write here: {exc.strerror or exc}") from None
        os.close(fd)
        self._pending.append((Path(name), target))
        return Path(name)

    def _sweep(self, folder: Path) -> None:
        """Remove what a killed texbake left in `folder` (SIGKILL runs no cleanup): temporary and backup
        files of texbake's own naming whose process is gone. Once per folder and set."""
        if folder in self._swept:
            return
        self._swept.add(folder)
        with contextlib.suppress(OSError):
            for entry in os.scandir(folder):
                match = _LEFTOVER.fullmatch(entry.name)
                if match and entry.is_file(follow_symlinks=False) and not _alive(int(match.group(1))):
                    with contextlib.suppress(OSError):
                        os.unlink(entry.path)

    def _make_parents(self, folder: Path) -> None:
        missing = []
        while not folder.exists() and folder.parent != folder:
            missing.append(folder)
            folder = folder.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue  # another process (a batch worker) made it meanwhile: not ours to remove
            self._made_dirs.append(d)

    def temp_of(self, final: str | Path) -> Path | None:
        """The temporary path `final` is being written to, if it was asked for."""
        target = Path(final)
        return next((tmp for tmp, f in self._pending if f == target), None)

    @property
    def finals(self) -> list[Path]:
        """Final paths, in the order they were asked for."""
        return [final for _, final in self._pending]

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        try:
            if exc is None:
                self._commit()
        except BaseException as failed:  # noqa: BLE001 - anything (a signal too): clean up, then re-raise
            self._discard()
            raise self._renamed(failed) from None
        if exc is not None:
            self._discard()
            if isinstance(exc, (TexbakeError, OSError)):
                raise self._renamed(exc) from None

    def _commit(self) -> None:
        """Rename every file into place; on a failure, undo the renames done so far."""
        raise_if_stopped()  # never rename outputs into place after a stop signal
        for _, final in self._pending:
            if final.is_dir():
                raise JobError(f"{final}: is a directory")
        mode = 0o666 & ~_umask()
        placed: list[tuple[Path, Path | None]] = []  # (final, backup of the file it replaced)
        try:
            for tmp, final in self._pending:
                os.chmod(tmp, mode)
                backup = None
                if final.exists():
                    backup = final.with_name(f".{final.name}.texbake-{os.getpid()}.bak")
                    os.replace(final, backup)
                placed.append((final, backup))
                os.replace(tmp, final)
        except BaseException:
            for final, backup in reversed(placed):
                with contextlib.suppress(OSError):
                    if backup is not None:
                        os.replace(backup, final)
                    elif final.exists():
                        final.unlink()
            raise
        for _, backup in placed:
            if backup is not None:
                with contextlib.suppress(OSError):
                    backup.unlink()

    def _discard(self) -> None:
        for tmp, _ in self._pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        for d in reversed(self._made_dirs):
            with contextlib.suppress(OSError):
                d.rmdir()  # only if empty

    def _renamed(self, exc: BaseException) -> BaseException:
        """`exc` with temporary names replaced by final ones (an OSError becomes a JobError)."""
        if isinstance(exc, OSError):
            name = Path(exc.filename) if exc.filename else None
            final = next((f for t, f in self._pending if t == name), name)
            return JobError(f"{final or 'output'}: cannot write: {exc.strerror or exc}")
        if isinstance(exc, TexbakeError) and exc.args:
            message = str(exc.args[0])
            for tmp, final in self._pending:
                message = message.replace(str(tmp), str(final))
            exc.args = (message, *exc.args[1:])
        return exc


def _umask() -> int:
    """The process umask (mkstemp creates files 0600; finished files get the usual mode)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask
