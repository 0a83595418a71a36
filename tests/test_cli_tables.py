"""The calibration's parameter table on an 80-column terminal: the narrow form, not cells
folded mid-word."""

from __future__ import annotations

from typing import Any

import pytest
from rich.console import Console

from robcal.cli import calibrate as cli_calibrate


def _row(name: str, unit: str, determined: str, nominal: float = -572.3) -> dict[str, Any]:
    return {"name": name, "unit": unit, "nominal": nominal, "error": -0.73964, "std": 0.06391,
            "tolerance": 2.0, "determined": determined}  # fmt: skip


ROWS = [_row("alpha[1]", "deg", "determined", 90.0), _row("a[2]", "mm", "weak"),
        _row("tracker.rz", "deg", "not_determined", 12.5)]  # fmt: skip


def _render(width: int, monkeypatch: pytest.MonkeyPatch) -> str:
    console = Console(width=width, emoji=False, highlight=False, record=True)
    monkeypatch.setattr(cli_calibrate, "out", console)
    console.print(cli_calibrate._parameter_table(ROWS))
    return console.export_text()


def test_the_narrow_table_keeps_every_name_whole_and_says_weakly(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    text = _render(80, monkeypatch)
    assert all(len(line) <= 80 for line in text.splitlines())
    for name in ("alpha[1]", "a[2]", "tracker.rz"):
        assert name in text  # not folded over two lines
    cells = {line.split("│")[1].strip(): line.split("│")[-2].strip()
             for line in text.splitlines() if line.startswith("│")}  # fmt: skip
    assert cells == {"alpha[1]": "yes", "a[2]": "weakly", "tracker.rz": "no"}
    assert "(yes, weakly, no)" in text and "Tol." in text


def test_a_wide_terminal_gets_the_full_words(monkeypatch: pytest.MonkeyPatch) -> None:
    text = _render(140, monkeypatch)
    assert "Nominal or start" in text and "not determined" in text and "weak " in text
    assert "(yes, weakly, no)" not in text
