"""The terminal's progress bar for a bake: the current mesh and stage, its share done and the time left.

Stages report their chunks through texbake.progress (AO and other ray-traced maps per ray batch,
light maps per path batch); a stage that does not count shows a moving bar. Only on a terminal.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskID,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class StageBar:
    """A rich progress line for one job: `with StageBar(note) as bar: run_job(..., progress=bar.stage)`."""

    def __init__(self, note: str = "") -> None:
        self.note = note
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                            TextColumn("eta"), TimeRemainingColumn(), TimeElapsedColumn(),
                            console=Console(stderr=True), transient=True)  # fmt: skip
        self.task: TaskID | None = None
        self._previous: Any = None

    def __enter__(self) -> StageBar:
        from texbake.progress import set_sink

        self.bar.start()
        self._previous = set_sink(self.chunks)
        self.stage("job", "starting")
        return self

    def __exit__(self, *exc: object) -> None:
        from texbake.progress import set_sink

        set_sink(self._previous)
        self.bar.stop()

    def stage(self, mesh: str, stage: str) -> None:
        """A new stage: the line shows it, its bar empty until its first chunk is counted."""
        if self.task is not None:
            self.bar.remove_task(self.task)
        self.task = self.bar.add_task(f"{mesh}: {stage}{self.note}", total=None)

    def chunks(self, done: int, total: int) -> None:
        """`done` of `total` chunks of the current stage (from any thread)."""
        if self.task is not None:
            self.bar.update(self.task, total=total, completed=done)
