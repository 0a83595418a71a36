"""``robcal calibrate --explain`` (:mod:`robcal.explain`): which candidates are offered, and on
simulated campaigns with a known cause (latency, transmission errors, backlash) that the cause
ranks first and helps, and that nothing is found on a clean campaign."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.calibration import CalibrationOptions
from robcal.cli import app
from robcal.explain import (
    CANDIDATES,
    MATERIAL,
    continuous,
    draw_wire,
    explain,
    loads_known,
    reverses,
)
from robcal.io import load_robot, read_dataset

runner = CliRunner()
ER20 = load_robot("er20_c10")
OPTS = CalibrationOptions()


def _text(output: str) -> str:
    return " ".join(output.split())


def _data(q: np.ndarray, **kw: Any) -> Any:
    return SimpleNamespace(q=q, positions=kw.get("positions"), others=kw.get("others", {}))


# --- what is offered -----------------------------------------------------------------------------
def test_a_latency_is_offered_on_a_path_only() -> None:
    rng = np.random.default_rng(0)
    random = rng.uniform(-1, 1, (200, 6))
    t = np.linspace(0, 6, 200)[:, None]
    path = np.sin(t * np.linspace(0.5, 1.5, 6) + np.arange(6))
    assert continuous(ER20, _data(path), OPTS) is None
    why = continuous(ER20, _data(random), OPTS)
    assert why is not None and "not a continuous path" in why


def test_backlash_needs_a_reversal_and_compliance_loads() -> None:
    up = np.cumsum(np.full((50, 6), 0.01), axis=0)
    assert reverses(ER20, _data(up), OPTS) == "no joint reverses its direction in row order"
    back = np.vstack([up, up[::-1]])
    assert reverses(ER20, _data(back), OPTS) is None
    assert ER20.masses == () and ER20.payload is None
    assert "no link masses" in str(loads_known(ER20, _data(up), OPTS))
    assert loads_known(ER20, _data(up, others={"payload_kg": ()}), OPTS) is None
    assert loads_known(load_robot("ur10"), _data(up), OPTS) is None  # published masses


def test_the_sensor_terms_are_draw_wire_only() -> None:
    q = np.zeros((5, 6))
    assert draw_wire(ER20, _data(q), OPTS) is None
    assert draw_wire(ER20, _data(q, positions=np.zeros((5, 3))), OPTS) is not None
    names = [c.name for c in CANDIDATES]
    assert names == [
        "latency",
        "compliance",
        "harmonics",
        "backlash",
        "thermal",
        "sensor-poly",
        "pulley",
        "segments",
    ]


def test_explain_with_a_campaign_is_refused_in_one_line(tmp_path: Path) -> None:
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--campaign",
                              str(tmp_path / "c.yaml"), "--explain", "--out",
                              str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert len(res.output.strip().splitlines()) == 1
    assert "--explain takes one --data file" in res.output


# --- simulated campaigns -------------------------------------------------------------------------
PLAY = "0.03,0.05,0.04,0.02,0.03,0"
TERMS = "2:1:0.02,3:2:0.015:60,5:1:0.02:30"
CAMPAIGNS = {
    "latency": ["--path", "trajectory", "--poses", "600", "--unmodelled", "0", "--errors",
                "paper", "--latency", "1"],
    "harmonics": ["--poses", "300", "--errors", "random", "--harmonics", TERMS],
    "backlash": ["--poses", "300", "--errors", "random", "--backlash", PLAY],
    "clean": ["--poses", "300", "--errors", "random"],
}  # fmt: skip


def _simulate(folder: Path, campaign: str, seed: int) -> Path:
    res = runner.invoke(app, ["simulate", "--out", str(folder), "--noise", "0.02", "--seed",
                              str(seed), *CAMPAIGNS[campaign]])  # fmt: skip
    assert res.exit_code == 0, res.output
    return folder / "data.csv"


@pytest.mark.slow
@pytest.mark.parametrize("cause", ["latency", "harmonics", "backlash"])
def test_explain_ranks_the_true_cause_first(tmp_path: Path, cause: str) -> None:
    data = _simulate(tmp_path / "s", cause, seed=1)
    out = tmp_path / "o"
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                              str(out), "--no-curve", "--explain"])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    doc = json.loads((out / "result.json").read_text())
    ranked = doc["explain"]
    assert ranked[0]["extras"] == [cause] and ranked[0]["verdict"] == "helps", ranked
    assert ranked[0]["change"] <= -MATERIAL and ranked[0]["criterion"] < 0
    assert doc["explain_base"]["found"] and doc["explain_base"]["command"] == f"--extras {cause}"
    assert f"add it with --extras {cause}" in _text(res.output)
    offered = {e["name"] for e in ranked if not e["verdict"].startswith("not offered")}
    assert ("latency" in offered) == (cause == "latency")  # random poses are no path
    # the written model is the base calibration's: none of the candidate's parameters in it
    prefix = {"latency": "latency", "harmonics": "harm[", "backlash": "backlash["}[cause]
    names = [p["name"] for p in doc["parameters"]]
    assert names and not [n for n in names if n.startswith(prefix)], names


@pytest.mark.slow
def test_explain_finds_nothing_on_a_clean_campaign(tmp_path: Path) -> None:
    data = _simulate(tmp_path / "s", "clean", seed=1)
    out = tmp_path / "o"
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                              str(out), "--no-curve", "--explain"])  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "result.json").read_text())
    assert not doc["explain_base"]["found"] and doc["explain_base"]["command"] is None
    assert all(e["verdict"] != "helps" for e in doc["explain"]), doc["explain"]
    assert "nothing found" in _text(res.output)
    assert (out / "calibrated_robot.yaml").exists()


@pytest.mark.long
def test_explain_over_seeds(tmp_path: Path) -> None:
    """Seeds 2 to 6 of each campaign, through the library: the true cause first and helping,
    nothing on the clean ones."""
    for seed in range(2, 7):
        for campaign in CAMPAIGNS:
            data = _simulate(tmp_path / f"{campaign}{seed}", campaign, seed)
            got = explain(ER20, read_dataset(data, 6), CalibrationOptions(curve=False))
            if campaign == "clean":
                assert not got.found, (seed, got.entries)
            else:
                assert got.winners and got.winners[0].extras == (campaign,), (seed, got.entries)


@pytest.mark.slow
def test_warm_started_folds_give_the_cold_fits_figures(tmp_path: Path) -> None:
    """The streamed path's fold fits start from the fit on every pose; the dense path fits each
    fold from the nominal with fit_data: the same blocked validation RMS and BIC."""
    data = read_dataset(_simulate(tmp_path / "s", "harmonics", seed=3), 6)
    few = (CANDIDATES[2], CANDIDATES[3])  # harmonics, backlash
    warm = explain(ER20, data, CalibrationOptions(curve=False), candidates=few)
    cold = explain(ER20, data, CalibrationOptions(curve=False, solver="dense"), candidates=few)
    assert warm.base_rms == pytest.approx(cold.base_rms, rel=1e-4)
    for w, c in zip(warm.entries, cold.entries, strict=True):
        assert w.name == c.name and w.verdict == c.verdict
        assert w.blocked_validation_rms == pytest.approx(c.blocked_validation_rms, rel=1e-4)
        assert w.criterion == pytest.approx(c.criterion, abs=0.5)


@pytest.mark.slow
def test_explain_ranks_segments_first_on_a_re_zeroed_sensor(tmp_path: Path) -> None:
    """A draw-wire re-zeroed twice (issue 23's case): the runs fitted on their own explain it,
    and the command that adds them is --segments auto."""
    folder = tmp_path / "s"
    res = runner.invoke(app, ["simulate", "--out", str(folder), "--noise", "0.02", "--seed", "1",
                              "--poses", "200", "--errors", "paper",
                              "--rezero", "71:2.0,141:-1.5"])  # fmt: skip
    assert res.exit_code == 0, res.output
    got = explain(ER20, read_dataset(folder / "data.csv", 6), CalibrationOptions(curve=False))
    assert got.winners and got.winners[0].name == "segments", got.entries
    assert got.winners[0].option == "--segments auto"
    assert got.winners[0].n_parameters == 2  # one offset per later run
    assert got.winners[0].blocked_validation_rms < 0.02 < got.base_rms
