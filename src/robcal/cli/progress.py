"""Progress of the long commands (demo, study, plan, batch, calibrate), on stderr only.

Every command shows its progress through :func:`status` (a spinner, one line of text that
updates, and the elapsed time) or :func:`bar` (a bar of ``done`` of ``total``). Both are shown
only when stderr is a terminal and the command was not given ``--quiet``; otherwise they print
nothing at all, so a piped or redirected run's stderr holds only the lines it always held. The
line disappears when the work is done (rich's ``transient``), and stdout is never touched:
``--json`` output and the printed tables are the same with or without progress.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
)


def shown(quiet: bool = False) -> bool:
    """Whether progress is shown: stderr is a terminal (not a dumb one) and not ``quiet``.

    Asked of stderr itself, not of rich (which ``FORCE_COLOR`` persuades that a pipe is a
    terminal)."""
    if quiet or os.environ.get("TERM") == "dumb":
        return False
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stderr
        return False


def _progress(*columns: ProgressColumn | str) -> Progress:
    """A transient rich progress display on stderr that leaves stdout alone (a terminal, as
    :func:`shown` decided: rich is not asked again)."""
    return Progress(
        *columns,
        console=Console(emoji=False, stderr=True, highlight=False, force_terminal=True),
        transient=True,
        redirect_stdout=False,
        redirect_stderr=False,
    )


@contextmanager
def status(text: str, quiet: bool = False) -> Iterator[Callable[[str], None]]:
    """A spinner, ``text`` and the elapsed time on stderr while the block runs; yields the
    function that replaces the text (a library's ``progress`` callback of stages)."""
    if not shown(quiet):
        yield lambda stage: None
        return
    with _progress(SpinnerColumn(), TextColumn("{task.description}", markup=False),
                   TimeElapsedColumn()) as display:  # fmt: skip
        task = display.add_task(text, total=None)
        yield lambda stage: display.update(task, description=stage)


@contextmanager
def bar(text: str, total: int, quiet: bool = False) -> Iterator[Callable[[int, int], None]]:
    """A bar of ``done`` of ``total``, with ``text`` and the elapsed time, on stderr while the
    block runs; yields the ``(done, total)`` callback that moves it."""
    if not shown(quiet):
        yield lambda done, n: None
        return
    with _progress(SpinnerColumn(), TextColumn("{task.description}", markup=False), BarColumn(),
                   MofNCompleteColumn(), TimeElapsedColumn()) as display:  # fmt: skip
        task = display.add_task(text, total=total)
        yield lambda done, n: display.update(task, completed=done, total=n)
