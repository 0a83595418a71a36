"""``robcal plan`` and ``robcal calibrate`` say what their validation RMS is against, in the same
words (:mod:`robcal.report.against`), and their figures agree with those words."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from robcal.io import load_robot, write_dataset
from robcal.report.against import (
    against_measured,
    against_true,
    components,
    noise_floor,
    with_noise,
    without_noise,
)
from robcal.simulation import SEED_ERRORS, NoiseModel, simulate_stations
from test_cli_ergonomics import _robcal, assert_tables_fit


def test_the_noise_adds_in_squares_and_comes_off_the_same_way() -> None:
    assert with_noise(0.03, 0.04) == pytest.approx(0.05)
    assert without_noise(0.05, 0.04) == pytest.approx(0.03)
    assert without_noise(0.01, 0.04) == 0.0  # at or below the floor
    assert noise_floor(0.01, components("position")) == pytest.approx(0.01 * math.sqrt(3))
    assert components("distance") == components("drawwire") == components("tracker") == 1
    assert against_true("drawwire") == "against true distances (noise-free)"
    assert against_measured("distance") == "against measured distances (includes the noise)"


def _joined(text: str) -> str:
    return " ".join(text.split())


@pytest.mark.slow
def test_plan_prints_both_figures_and_names_them(tmp_path: Path) -> None:
    res = _robcal(["plan", "--poses", "20", "--candidates", "2000", "--no-curve", "--out",
                   "p"], tmp_path, COLUMNS="80")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert_tables_fit(res.stdout)
    true = re.search(r"predicted validation RMS vs true \(mm\)\s*│\s*([\d.]+)", res.stdout)
    measured = re.search(r"predicted validation RMS vs measured \(mm\)\s*│\s*([\d.]+)", res.stdout)
    assert true and measured, res.stdout
    assert float(measured.group(1)) == pytest.approx(with_noise(float(true.group(1)), 0.01),
                                                     rel=1e-3)  # fmt: skip
    text = _joined(res.stdout)
    assert f"vs true: {against_true('drawwire')}" in text
    assert f"vs measured: {against_measured('drawwire')}, with sigma 0.01 mm" in text
    doc = json.loads((tmp_path / "p" / "plan.json").read_text())
    planned = doc["planned"]
    assert planned["predicted_validation_rms_measured_mm"] == pytest.approx(
        with_noise(planned["predicted_validation_rms_mm"], 0.01)
    )
    assert doc["predicted_validation_rms_against"] == {
        "predicted_validation_rms_mm": against_true("drawwire"),
        "predicted_validation_rms_measured_mm": against_measured("drawwire"),
    }


@pytest.mark.slow
def test_a_tracker_plan_says_its_figures_are_per_coordinate_and_gives_calibrates(
    tmp_path: Path,
) -> None:
    """calibrate's tracker validation is the RMS length of each position's error: sqrt(3) times
    the plan's per-coordinate figure against measured positions."""
    res = _robcal(["plan", "--instrument", "tracker", "--poses", "20", "--candidates", "2000",
                   "--no-curve", "--out", "p"], tmp_path, COLUMNS="80")  # fmt: skip
    assert res.returncode == 0, res.stderr
    text = _joined(res.stdout)
    assert f"vs true: {against_true('tracker-position')}" in text
    assert "against true positions (noise-free)" in text and "per coordinate" in text
    shown = re.search(r"sqrt\(3\) times these \(planned: ([\d.]+) mm vs measured\)", text)
    assert shown, text
    planned = json.loads((tmp_path / "p" / "plan.json").read_text())["planned"]
    want = math.sqrt(3) * with_noise(planned["predicted_validation_rms_mm"], 0.02)
    assert float(shown.group(1)) == pytest.approx(want, rel=1e-3)


@pytest.mark.slow
def test_calibrate_names_its_figure_against_measured_and_the_noise_floor(tmp_path: Path) -> None:
    sim = simulate_stations(load_robot("er20_c10"), SEED_ERRORS, 80, np.random.default_rng(3),
                            noise=NoiseModel("gaussian", 0.01))  # fmt: skip
    write_dataset(tmp_path / "data.csv", sim.q, sim.measured)
    res = _robcal(["calibrate", "--robot", "er20_c10", "--data", "data.csv", "--out", "cal",
                   "--no-curve", "--sigma", "0.01"], tmp_path, COLUMNS="80")  # fmt: skip
    assert res.returncode == 0, res.stderr
    text = _joined(res.stdout)
    line = re.search(rf"validation RMS {re.escape(against_measured('distance'))}: ([\d.]+) mm; "
                     r"the noise alone gives ([\d.]+) mm \(the stated 0.01 mm per reading\), so "
                     rf"{re.escape(against_true('distance'))} about ([\d.]+) mm", text)  # fmt: skip
    assert line, text
    rms, floor, true = (float(g) for g in line.groups())
    calibrated = re.search(r"│ calibrated\s*│[^│]*│[^│]*│\s*([\d.]+) │", res.stdout)
    assert calibrated and float(calibrated.group(1)) == rms  # the table's RMS, named
    # the printed RMS is rounded to 5e-5 mm, which moves sqrt(rms^2 - 0.01^2) by rms/true as much
    slack = 5e-5 * rms / max(true, 1e-3) + 5e-5
    assert floor == 0.01 and true == pytest.approx(without_noise(rms, 0.01), abs=slack)
    assert true < rms
