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

# The bar's width, and the cells the columns beside the stage's name take (bar, share, "eta", time left,
# time spent and the spaces between): the name gets the rest of the line.
_BAR, _FIXED = 24, 24 + 5 + 3 + 8 + 8 + 6


class StageBar:
    """A rich progress line for one job: `with StageBar(note) as bar: run_job(..., progress=bar.stage)`.

    `note` (the first run's compile notice) is printed once, on a line of its own, so the status line
    keeps its bar, share and ETA on an 80-column terminal; the stage's name is shortened to fit.
    """

    def __init__(self, note: str = "", console: Console | None = None) -> None:
        self.note = note
        self.console = console or Console(stderr=True)
        self.bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(bar_width=_BAR),
            TaskProgressColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            TimeElapsedColumn(),
            console=self.console,
            transient=True,
        )
        self.task: TaskID | None = None
        self._previous: Any = None

    def __enter__(self) -> StageBar:
        from texbake.progress import set_sink

        if self.note:
            self.console.print(self.note.strip(), highlight=False, soft_wrap=True)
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
        self.task = self.bar.add_task(self._fitted(f"{mesh}: {stage}"), total=None)

    def _fitted(self, text: str) -> str:
        """`text` within what the terminal leaves beside the bar's fixed columns."""
        room = max(12, self.console.width - _FIXED)
        return text if len(text) <= room else text[: room - 1] + "…"

    def chunks(self, done: int, total: int) -> None:
        """`done` of `total` chunks of the current stage (from any thread)."""
        if self.task is not None:
            self.bar.update(self.task, total=total, completed=done)
