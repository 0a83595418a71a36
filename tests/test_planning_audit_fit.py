"""``robcal plan --audit`` fits the measured readings and says when the model does not explain
them, so that its predictions (which assume it does) are not taken at face value."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robcal.cli import app


def _simulate(tmp: Path, *extra: str) -> Path:
    out = tmp / "sim"
    res = CliRunner().invoke(app, ["simulate", "--poses", "60", "--errors", "paper", "--out",
                                   str(out), *extra])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out / "data.csv"


def _audit(tmp: Path, data: Path) -> tuple[str, dict]:  # type: ignore[type-arg]
    out = tmp / "plan"
    res = CliRunner().invoke(app, ["plan", "--audit", str(data), "--poses", "5", "--candidates",
                                   "1000", "--no-curve", "--sigma", "0.0115", "--out",
                                   str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return res.output, json.loads((out / "plan.json").read_text())["audit"]["measured_fit"]


@pytest.mark.slow
def test_a_campaign_the_model_explains(tmp_path: Path) -> None:
    output, fit = _audit(tmp_path, _simulate(tmp_path))
    assert fit["model_explains_data"] is True and fit["sentence"] is None
    assert 0.5 < fit["residual_over_sigma"] < 1.5  # uniform noise of std 0.0115 mm
    assert "does not explain" not in output


@pytest.mark.slow
def test_a_campaign_with_an_unmodelled_error(tmp_path: Path) -> None:
    data = _simulate(tmp_path, "--path", "trajectory", "--unmodelled", "1.0")
    output, fit = _audit(tmp_path, data)
    assert fit["model_explains_data"] is False
    assert fit["residual_over_sigma"] > 3
    assert "the model does not explain these data" in " ".join(output.split())
