"""Printing helpers of the ``robcal`` command: the console, its width, one-line errors, wrapped
messages, the tables and blocks several commands print, and the escaping of user-supplied text.

Every command module prints through :data:`out` (stdout) and fails through :func:`fail`; text
that comes from the user's files or options (station labels such as ``a`` or ``b``, parameter
names such as ``anchor[a].x``, file names, reasons that quote them) goes through :func:`esc`
before it meets rich, whose markup would otherwise read ``[a]`` and ``[b]`` as styles and drop
them.
"""

from __future__ import annotations

import os
import sys
import textwrap
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape

from robcal.identifiability import IdentifiabilityReport
from robcal.units import to_display


def _width() -> int | None:
    """The terminal's width: ``COLUMNS`` when set (also when stdout is piped), else the
    terminal's own, else 110 for a pipe or a file."""
    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit() and int(columns) > 0:
        return int(columns)
    return None if sys.stdout.isatty() else 110


#: The console every command prints its results to.
out = Console(emoji=False, highlight=False, width=_width())


def esc(text: object) -> str:
    """``text`` as rich markup that prints it literally (``anchor[a].x`` stays whole)."""
    return escape(str(text))


def fail(message: str) -> None:
    """Print ``robcal: error: message`` as one line on stderr (no markup) and exit 2."""
    line = " ".join(part.strip() for part in f"robcal: error: {message}".splitlines())
    Console(emoji=False, stderr=True, highlight=False).print(line, soft_wrap=True, markup=False)
    raise typer.Exit(2)


def say(text: str, hang: int = 2) -> None:
    """Print one message (rich markup) wrapped at the console's width, its continuation lines
    indented ``hang`` more than its first (``out.print`` would start them at column 0)."""
    indent = len(text) - len(text.lstrip(" "))
    wrapped = textwrap.wrap(text, width=out.width, subsequent_indent=" " * (indent + hang),
                            break_long_words=False, break_on_hyphens=False)  # fmt: skip
    out.print("\n".join(wrapped), soft_wrap=True)


def display(unit: str, value: float) -> str:
    """A parameter value (internal ``unit``) in its display unit: degrees for angles."""
    shown = to_display(value, unit)
    if unit == "rad":
        return f"{shown:+.5f}"
    if unit in ("mm", "1"):
        return f"{shown:+.4f}"
    return f"{shown:+.4g}"  # 1/mm, deg/(kN m): values far from 1


def stats_cells(stats: Any) -> list[str]:
    """Max, mean and RMS of an error summary, as table cells (mm)."""
    return [f"{stats.max:.4f}", f"{stats.mean:.4f}", f"{stats.rms:.4f}"]


def print_identifiability(report: IdentifiabilityReport, title: str) -> None:
    """Rank, singular-value gap, weak directions, the subset and what was eliminated, why."""
    s = report.singular_values
    out.print(f"[bold]{title}[/bold]")
    say(
        f"  {len(report.candidates)} candidate parameters, "
        f"numerical rank {report.rank}"
        f" (singular values of the column-scaled Jacobian above {report.rtol:g} x the largest)"
    )
    if report.rank < s.size:
        gap = s[report.rank] / s[0]
        out.print(
            f"  smallest kept singular value {s[report.rank - 1] / s[0]:.3g}, "
            f"largest dropped {gap:.3g} (relative)"
        )
    if report.weak:
        out.print(
            f"  [yellow]warning:[/yellow] {len(report.weak)} singular value(s) between "
            f"{report.rtol:g} and 1e-6: those directions are barely identifiable"
        )
    say(f"  identified subset ({len(report.chosen)}): {esc(', '.join(report.chosen))}")
    out.print(f"  condition number of the subset (column-scaled): {report.condition_number:.1f}")
    if report.eliminated:
        out.print("  eliminated:")
        for e in report.eliminated:
            say(f"    - {esc(e.reason)}")


def warning_line(w: str) -> str:
    """A library warning as one markup line: red when it says a change is implausible."""
    colour = "red" if w.startswith("implausible") else "yellow"
    return f"  [{colour}]warning:[/{colour}] {esc(w)}"


def wrote(paths: Any) -> str:
    """``a, b, c`` of the files written, escaped."""
    return esc(", ".join(str(p) for p in paths))
