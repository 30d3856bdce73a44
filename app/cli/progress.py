"""A progress bar on stderr for the long commands (plan, compare, site-hangars), so that stdout keeps only
the result and `--json` stays quiet. On a terminal the bar moves; when stderr is a file or a pipe, rich
prints the bar once, as it ends."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn


class Bar:
    """One task of the bar, moved by fractions of the whole command's work."""

    def __init__(self, progress: Progress | None, total: float) -> None:
        self._progress, self.total, self.done = progress, total, 0.0
        self._task = None if progress is None else progress.add_task("", total=total)

    def update(self, completed: float, note: str | None = None) -> None:
        """Set the work done (in units of `total`; the bar never moves back, e.g. when a second search of
        the same step starts), and what is being done now."""
        self.done = min(max(self.done, completed), self.total)
        if self._progress is not None and self._task is not None:
            self._progress.update(self._task, completed=self.done, description=note)


@contextmanager
def progress_bar(title: str, total: float = 1.0, quiet: bool = False) -> Iterator[Bar]:
    """A bar titled `title` on stderr for work of `total` units; nothing at all when `quiet`."""
    if quiet:
        yield Bar(None, total)
        return
    columns = (
        TextColumn(f"[bold]{title}[/bold]"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
    )
    with Progress(*columns, console=Console(stderr=True), refresh_per_second=8) as shown:
        bar = Bar(shown, total)
        yield bar
        bar.update(total)
