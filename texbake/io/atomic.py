"""Atomic file writes: a temporary file in the target folder, renamed into place.

A failed or interrupted write leaves no partial file under the final name,
and never touches a file that already exists there until the rename.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

from texbake.errors import JobError


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` on success.

    The temporary name keeps the extension, so writers that choose the format
    by extension (OpenImageIO, trimesh) write the right one.
    """
    final = Path(path)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=f".tmp{final.suffix}", dir=final.parent)
    except OSError as exc:
        raise JobError(f"{final}: cannot write here: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()


def _umask() -> int:
    """The process umask (mkstemp creates files 0600; finished files get the usual mode)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


class OutputSet:
    """Files of one job, written to temporary names and renamed together.

    Use as a context manager: `path(final)` gives the temporary path to write;
    on a clean exit every file is renamed into place, on an exception every
    temporary file is removed, so a failed job leaves nothing behind.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []

    def path(self, final: str | Path) -> Path:
        """A temporary path beside `final` (same extension) to write it to."""
        target = Path(final)
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=target.parent)
        except OSError as exc:
            raise JobError(f"{target}: cannot write here: {exc.strerror or exc}") from None
        os.close(fd)
        self._pending.append((Path(name), target))
        return Path(name)

    @property
    def finals(self) -> list[Path]:
        """Final paths, in the order they were asked for."""
        return [final for _, final in self._pending]

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            mode = 0o666 & ~_umask()
            for tmp, final in self._pending:
                os.chmod(tmp, mode)
                os.replace(tmp, final)
        for tmp, _ in self._pending:
            if tmp.exists():
                tmp.unlink()
