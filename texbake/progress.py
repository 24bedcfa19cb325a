"""Progress inside a stage, in chunks: bakers count the chunks of work they do, a front end draws it.

The library never draws anything. A front end (the CLI's progress bar) installs a sink with
`set_sink(sink)`; `chunks(total)` then reports `sink(done, total)` as each chunk ends, from whichever
thread did it. Without a sink counting costs nothing but a lock.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

Sink = Callable[[int, int], None]
"""sink(done, total): chunks of the current piece of work done so far, of `total`."""

_sink: Sink | None = None
_lock = threading.Lock()


def set_sink(sink: Sink | None) -> Sink | None:
    """Install `sink` (None: none); the one it replaces."""
    global _sink
    previous, _sink = _sink, sink
    return previous


class Chunks:
    """A count of `total` chunks; `tick()` as each one ends (any thread). Use as a context manager.

    Only the outermost count reports: a count opened while another is open (the ray queries of a light
    map's path batches) is silent, so the bar follows the stage's own chunks.
    """

    def __init__(self, total: int) -> None:
        self.total, self.done, self.reports = max(1, total), 0, False

    def __enter__(self) -> Chunks:
        global _open
        with _lock:
            self.reports = _open is None
            if self.reports:
                _open = self
        if self.reports and _sink is not None:
            _sink(0, self.total)
        return self

    def __exit__(self, *exc: object) -> None:
        global _open
        with _lock:
            if _open is self:
                _open = None

    def tick(self, n: int = 1) -> None:
        with _lock:
            self.done += n
            done = self.done
        if self.reports and _sink is not None:
            _sink(done, self.total)


_open: Chunks | None = None


def chunks(total: int) -> Chunks:
    """A count of `total` chunks (`with chunks(n) as count: ... count.tick()`), reported to the sink."""
    return Chunks(total)
