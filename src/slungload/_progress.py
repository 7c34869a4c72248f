"""The commands' progress bar on the terminal (shell only).

``slungload run``, ``montecarlo``, ``tune`` and ``reproduce`` all show one: a bold label,
the bar, an optional count (done/total) and detail, the elapsed (and, for a count, the
remaining) time. On a terminal the bar is drawn on stderr and removed at the end; with
``--quiet`` or when stderr is not a terminal (a log, a pipe) there is none and the work
gets no callback.

Before the first flight of a new version of the package the numba kernels compile for
about 45 s; without a word the bar would sit at zero for that long, so the notice of
:func:`slungload._numba_cache.first_run_notice` is printed first (unless ``--quiet``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console


@contextmanager
def progress_bar(
    console: Console,
    label: str,
    total: float,
    *,
    quiet: bool = False,
    count: bool = False,
    detail: str | None = None,
    **fields: Any,
) -> Iterator[Callable[..., None] | None]:
    """Yield ``update(completed, total=None, **fields)`` for a bar on ``console``, or
    None when no bar is shown (``quiet``, or ``console`` not a terminal).

    ``count`` shows ``done/total`` and the time remaining; ``detail`` is a rich format
    string of the task (``"t = {task.completed:.2f} s"``, ``"best {task.fields[best]}"``)
    whose ``fields`` start at the values given here. ``update`` also takes
    ``description=`` (the label column shows the task's description when ``label`` is
    ``""``).
    """
    from slungload._numba_cache import first_run_notice

    if not quiet:
        notice = first_run_notice()
        if notice is not None:
            console.print(notice, highlight=False, markup=False, soft_wrap=True)
    if quiet or not console.is_terminal:
        yield None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns: list[ProgressColumn] = [
        TextColumn(f"[bold]{label}[/]" if label else "{task.description}"),
        BarColumn(),
    ]
    if count:
        columns.append(MofNCompleteColumn())
    if detail is not None:
        columns.append(TextColumn(detail))
    columns.append(TimeElapsedColumn())
    if count:
        columns.append(TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(label, total=total, **fields)

        def update(completed: float, total: float | None = None, **changes: Any) -> None:
            bar.update(task, completed=completed, total=total, **changes)

        yield update
