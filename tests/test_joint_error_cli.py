"""``robcal simulate --latency/--harmonics/--backlash`` and ``robcal calibrate --extras`` with
the three joint blocks, through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robcal.cli import app

runner = CliRunner()


def _text(output: str) -> str:
    return " ".join(output.split())


def test_simulated_joint_errors_are_in_the_truth_file(tmp_path: Path) -> None:
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path / "s"), "--path", "trajectory",
                              "--poses", "50", "--unmodelled", "0", "--latency", "1.5",
                              "--backlash", "0.02", "--harmonics", "2:1:0.01:90"])  # fmt: skip
    assert res.exit_code == 0, res.output
    text = _text(res.output)
    assert "readings 1.5 sample(s) late" in text and "backlash 0.02, 0.02" in text
    truth = json.loads((tmp_path / "s" / "truth.json").read_text())["joint_errors"]
    assert truth["latency"]["samples"] == 1.5
    assert truth["backlash"]["backlash[6]"] == pytest.approx(0.02)
    (term,) = truth["harmonics"]
    assert term["harm[2].cos1"] == pytest.approx(0.01) and abs(term["harm[2].sin1"]) < 1e-12


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--latency", "1"], "--latency needs a continuous row order"),
        (["--backlash", "0.01,0.02"], "give one value for all or one per joint"),
        (["--backlash", "5"], "each play must be 0 to 1 deg"),
        (["--harmonics", "2:1"], "must be JOINT:K:AMPLITUDE_DEG[:PHASE_DEG]"),
    ],
)
def test_bad_joint_error_options_are_refused_in_words(
    tmp_path: Path, args: list[str], words: str
) -> None:
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path / "s"), *args])
    assert res.exit_code == 2 and words in _text(res.output), res.output


PLAY = "0.03,0.05,0.04,0.02,0.03,0"


@pytest.mark.slow
def test_calibrate_fits_latency_and_backlash_together(tmp_path: Path) -> None:
    data = tmp_path / "s" / "data.csv"
    res = runner.invoke(app, ["simulate", "--out", str(data.parent), "--path", "trajectory",
                              "--poses", "600", "--unmodelled", "0", "--errors", "paper",
                              "--latency", "1", "--backlash", PLAY])  # fmt: skip
    assert res.exit_code == 0, res.output
    out = tmp_path / "fit"
    res = runner.invoke(app, ["calibrate", "--data", str(data), "--robot", "er20_c10", "--out",
                              str(out), "--no-curve", "--extras", "latency,backlash"])  # fmt: skip
    doc = json.loads((out / "result.json").read_text())
    rows = {p["name"]: p for p in doc["parameters"]}  # deg and samples, as displayed
    lat = rows["latency"]
    assert abs(lat["error"] - 1.0) < 3 * lat["std"], lat
    b2 = rows["backlash[2]"]
    assert abs(b2["error"] - 0.05) < 3 * b2["std"], b2
    assert doc["validation"]["after"]["rms"] < 1.5 * 0.02 / 3**0.5
