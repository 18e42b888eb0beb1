"""One rich progress bar for every long job (training, evaluation); a no-op when disabled
(e.g. on non-zero distributed ranks or with --no-progress)."""

from __future__ import annotations

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class ProgressBar:
    """`with ProgressBar(total, "IL", enabled) as bar: bar.advance(1, loss=0.3)`."""

    def __init__(self, total: int, description: str, enabled: bool = True, completed: int = 0):
        self.total, self.description, self.enabled, self.completed = total, description, enabled, completed
        self._progress = None
        self._task = None

    def __enter__(self) -> ProgressBar:
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.fields[info]}"),
            )
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=self.total, completed=self.completed, info="")
        return self

    def advance(self, steps: int = 1, **fields: float | str) -> None:
        self.completed += steps
        if self._progress is not None:
            info = "  ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items())
            self._progress.update(self._task, advance=steps, info=info)

    def note(self, text: str) -> None:
        if self._progress is not None:
            self._progress.update(self._task, info=text)

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
