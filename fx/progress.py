"""A progress bar on stderr for long renders and sweeps: shown on a terminal, never in a pipe or under CI."""

import os
import sys


def bar(total: int, label: str):
    """A started rich Progress with one task of `total` steps (advance it with bar.advance(bar.task_ids[0]),
    end it with bar.stop()); None when stderr is not a terminal or CI is set."""
    if not sys.stderr.isatty() or os.environ.get("CI"):
        return None
    from rich.progress import BarColumn, Progress, TimeRemainingColumn

    progress = Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        "{task.completed}/{task.total}",
        TimeRemainingColumn(),
        transient=True,
    )
    progress.start()
    progress.add_task(label, total=total)
    return progress
