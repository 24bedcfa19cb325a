"""A content-addressed store on disk: blobs by their SHA-256, entries by a key, file hashes by path.

Layout under the cache folder (`v1/` is the format; another format gets another folder):

    v1/blobs/ab/abcdef...      file bytes, named by their SHA-256
    v1/entries/<kind>/ab/<key>.json
                               {"key", "data", "check"}: `check` is the SHA-256 of `data` as JSON
    v1/stats/ab/<sha of path>.json
                               a file's SHA-256 with the stat it was taken at (size, mtime, ctime, inode)

Every file is written to a temporary name in its folder and renamed into place, so a reader sees a
whole file or none, and two processes sharing the folder may write the same entry at once (both
write the same bytes). Every read is verified: a blob whose bytes do not hash to its name, or an
entry whose `check` or `key` does not match, is treated as absent (and removed), never used. The
store holds only bytes, arrays (`.npz`, read without pickle) and JSON: nothing in it is executed.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "v1"
CHUNK = 1 << 22  # bytes read at a time when hashing a file


def default_root() -> Path:
    """The cache folder: `TEXBAKE_CACHE`, else the user cache folder (~/.cache/texbake on Linux)."""
    env = os.environ.get("TEXBAKE_CACHE")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("texbake", appauthor=False))


def digest(data: bytes) -> str:
    """SHA-256 of `data`, hex."""
    return hashlib.sha256(data).hexdigest()


def hash_file(path: Path) -> str:
    """SHA-256 of a file's bytes, hex (read in chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _stat_key(st: os.stat_result) -> list[int]:
    """What says a file is unchanged: size, mtime, ctime (any write, rename or chmod moves it), inode."""
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]


class Cache:
    """The store in folder `root` (made on first write).

    Parameters
    ----------
    root : Path
        The cache folder.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.base = self.root / FORMAT
        self._hashes: dict[Path, tuple[list[int], str]] = {}  # this process's file hashes, by path

    # --- files the jobs read and write ---------------------------------------------------------

    def file_hash(self, path: Path) -> str:
        """SHA-256 of the file at `path`: taken from the stat memo when the file's stat has not changed
        since it was hashed, else read and remembered.

        Raises
        ------
        OSError
            The file cannot be read.
        """
        st = os.stat(path)
        key = _stat_key(st)
        known = self._hashes.get(path)
        if known is not None and known[0] == key:
            return known[1]
        memo = self._memo_path(path)
        record = self._read_json(memo)
        if record is not None and record.get("path") == str(path) and record.get("stat") == key:
            value = str(record["sha256"])
        else:
            value = hash_file(path)
            self._write_json(memo, {"path": str(path), "stat": key, "sha256": value})
        self._hashes[path] = (key, value)
        return value

    def remember_hash(self, path: Path, value: str) -> None:
        """Record that the file now at `path` hashes to `value` (a file this process just wrote)."""
        key = _stat_key(os.stat(path))
        self._hashes[path] = (key, value)
        self._write_json(self._memo_path(path), {"path": str(path), "stat": key, "sha256": value})

    def _memo_path(self, path: Path) -> Path:
        name = digest(str(path).encode())
        return self.base / "stats" / name[:2] / f"{name}.json"

    # --- blobs --------------------------------------------------------------------------------

    def put_file(self, path: Path) -> str:
        """Store the bytes of file `path` as a blob; its SHA-256."""
        data = Path(path).read_bytes()
        return self.put_bytes(data)

    def put_bytes(self, data: bytes) -> str:
        """Store `data` as a blob; its SHA-256."""
        value = digest(data)
        target = self._blob_path(value)
        if self.blob_state(value) != "ok":  # absent, or damaged (then removed): written anew
            self._write(target, data)
            with contextlib.suppress(OSError):
                self.remember_hash(target, value)  # checked as written: no re-read on the next run
        return value

    def get_bytes(self, value: str) -> bytes | None:
        """The blob with SHA-256 `value`, or None if absent or corrupt (a corrupt one is removed)."""
        target = self._blob_path(value)
        try:
            data = target.read_bytes()
        except OSError:
            return None
        if digest(data) != value:
            with contextlib.suppress(OSError):
                target.unlink()
            return None
        return data

    def has_blob(self, value: str) -> bool:
        """True if a blob named `value` exists and holds its bytes (see blob_state)."""
        return self.blob_state(value) == "ok"

    def blob_state(self, value: str) -> str:
        """`ok`, `missing`, or `corrupt` (removed): whether the blob named `value` holds bytes of that SHA-256.

        Its hash comes from the stat memo while the blob file is untouched since it was checked (a copy,
        a sync or a damaged disk changes its ctime at least), so a cached re-run reads no blob.
        """
        target = self._blob_path(value)
        if not target.is_file():
            return "missing"
        try:
            if self.file_hash(target) == value:
                return "ok"
        except OSError:
            return "missing"
        with contextlib.suppress(OSError):
            target.unlink()
        return "corrupt"

    def put_arrays(self, arrays: dict[str, np.ndarray]) -> str:
        """Store named arrays as one `.npz` blob; its SHA-256."""
        buffer = io.BytesIO()
        np.savez(buffer, allow_pickle=False, **arrays)
        return self.put_bytes(buffer.getvalue())

    def get_arrays(self, value: str) -> dict[str, np.ndarray] | None:
        """Named arrays of an `.npz` blob (read without pickle), or None."""
        data = self.get_bytes(value)
        if data is None:
            return None
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                return {name: npz[name] for name in npz.files}
        except (ValueError, OSError):
            return None

    def _blob_path(self, value: str) -> Path:
        return self.base / "blobs" / value[:2] / value

    # --- entries ------------------------------------------------------------------------------

    def get(self, kind: str, key: str) -> dict[str, Any] | None:
        """Entry `key` of `kind` (`map`, `layout`, ...), or None if absent or not whole."""
        path = self._entry_path(kind, key)
        record = self._read_json(path)
        if record is None:
            return None
        data = record.get("data")
        if record.get("key") != key or record.get("check") != digest(_canonical(data)) or not isinstance(data, dict):
            with contextlib.suppress(OSError):
                path.unlink()
            return None
        return data

    def put(self, kind: str, key: str, data: dict[str, Any]) -> None:
        """Write entry `key` of `kind` (replacing any)."""
        self._write_json(self._entry_path(kind, key), {"key": key, "data": data, "check": digest(_canonical(data))})

    def _entry_path(self, kind: str, key: str) -> Path:
        return self.base / "entries" / kind / key[:2] / f"{key}.json"

    # --- the folder ---------------------------------------------------------------------------

    def info(self) -> dict[str, Any]:
        """Where the cache is, and how many entries and blobs (and bytes) it holds."""
        entries: dict[str, int] = {}
        blobs = size = 0
        for path in self.base.rglob("*") if self.base.exists() else ():
            if not path.is_file():
                continue
            size += path.stat().st_size
            parts = path.relative_to(self.base).parts
            if parts[0] == "blobs":
                blobs += 1
            elif parts[0] == "entries":
                entries[parts[1]] = entries.get(parts[1], 0) + 1
        return {"path": str(self.root), "entries": entries, "blobs": blobs, "bytes": size}

    def clear(self) -> int:
        """Remove everything the cache holds; the bytes freed."""
        freed = self.info()["bytes"]
        if self.base.exists():
            # Renamed away first: a process writing meanwhile makes a new, whole folder.
            doomed = self.root / f".clearing-{os.getpid()}-{time.time_ns()}"
            os.replace(self.base, doomed)
            shutil.rmtree(doomed, ignore_errors=True)
        return int(freed)

    # --- atomic writes ------------------------------------------------------------------------

    def _read_json(self, path: Path) -> dict[str, Any] | None:
        try:
            record = json.loads(path.read_bytes())
        except (OSError, ValueError):
            return None
        return record if isinstance(record, dict) else None

    def _write_json(self, path: Path, record: dict[str, Any]) -> None:
        self._write(path, json.dumps(record, sort_keys=True).encode())

    def _write(self, path: Path, data: bytes) -> None:
        """`data` at `path`, whole or not at all; a cache that cannot be written is skipped silently
        (it only costs time)."""
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
        except OSError:
            return
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(name, path)
        except BaseException as exc:  # noqa: BLE001 - a signal too: no temporary file is left behind
            with contextlib.suppress(OSError):
                os.unlink(name)
            if not isinstance(exc, OSError):
                raise


def _canonical(data: object) -> bytes:
    """`data` as canonical JSON bytes (sorted keys): what an entry's check is taken of."""
    return json.dumps(data, sort_keys=True, separators=(",", ":")).encode()
