"""The ill-conditioned trajectory campaign: a continuous path in a small region, one station, and
a smooth reading error the geometric model cannot represent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.errors import InputError
from robcal.estimators import METHODS, Estimate
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import (
    ER20_TRAJECTORY_HOME_DEG,
    SEED_ERRORS,
    SyntheticStations,
    cable_direction_error,
    mean_cable_direction,
    trajectory_campaign,
)

runner = CliRunner()
SPANS = (12.0, 12.0, 12.0, 4.0, 4.0)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot("er20_c10")


@pytest.fixture(scope="module")
def campaign(robot: Robot) -> SyntheticStations:
    return trajectory_campaign(robot, dict(SEED_ERRORS), np.random.default_rng(0))


@pytest.fixture(scope="module")
def clean(robot: Robot) -> SyntheticStations:
    """The same path and noise without the unmodelled error."""
    return trajectory_campaign(
        robot, dict(SEED_ERRORS), np.random.default_rng(0), unmodelled_rms_mm=0.0
    )


def _geometric_fit(robot: Robot, sim: SyntheticStations) -> Estimate:
    """Unregularized LM on every identifiable geometric parameter (MDH, tool, anchor)."""
    blocks = ("alpha[", "a[", "theta[", "d[", "tool.", "anchor.")
    problem = Problem(robot, sim.sensors[0], sim.q, sim.measured, ())
    free = [n for n in problem.names if n.startswith(blocks)]
    problem = problem.with_free(free)
    chosen = problem.with_free(analyze(problem).chosen)
    return METHODS["lm"](chosen, np.random.default_rng(0))


def test_spans_are_respected_and_the_poses_within_the_limits(
    robot: Robot, campaign: SyntheticStations
) -> None:
    q = np.degrees(campaign.q)
    assert q.shape == (1000, 6)
    home = np.array(ER20_TRAJECTORY_HOME_DEG[:5])
    dev = q[:, :5] - home
    # Each of joints 1-5 sweeps exactly home +- span: both ends reached, never passed.
    np.testing.assert_allclose(dev.max(axis=0), SPANS, atol=1e-9)
    np.testing.assert_allclose(dev.min(axis=0), -np.array(SPANS), atol=1e-9)
    # Joint 6 free: its whole range, 5% inside the limits (+-324 deg of +-360).
    assert q[:, 5].min() == pytest.approx(-324.0) and q[:, 5].max() == pytest.approx(324.0)
    assert np.all(campaign.q >= robot.q_min) and np.all(campaign.q <= robot.q_max)
    assert abs(ER20_TRAJECTORY_HOME_DEG[4]) >= 30  # the wrist is not straight at home


def test_the_path_is_continuous(campaign: SyntheticStations) -> None:
    step = np.linalg.norm(np.diff(tool_points(campaign.true_robot, campaign.q), axis=0), axis=1)
    assert 0.5 < np.median(step) < 10.0
    assert np.mean(step < 10.0) > 0.9
    assert step.max() < 20.0
    # Joints 1-3 move by small increments too: no jumps in joint space.
    assert np.abs(np.diff(np.degrees(campaign.q[:, :3]), axis=0)).max() < 0.5
    assert campaign.description["path"]["median_step_mm"] == pytest.approx(np.median(step))


@pytest.mark.parametrize("rms", [0.3, 1.0, 2.5])
def test_the_unmodelled_error_has_the_requested_rms(robot: Robot, rms: float) -> None:
    sim = trajectory_campaign(robot, dict(SEED_ERRORS), np.random.default_rng(1), 400,
                              unmodelled_rms_mm=rms)  # fmt: skip
    assert sim.unmodelled is not None
    assert np.sqrt(np.mean(sim.unmodelled**2)) == pytest.approx(rms, rel=0.1)
    # measured = true geometric distance + unmodelled error + the +-0.02 mm noise.
    noise = sim.measured - sim.true - sim.unmodelled
    assert np.abs(noise).max() <= 0.02 and np.std(noise) > 0.005
    np.testing.assert_allclose(sim.true, sim.sensors[0].predict(tool_points(sim.true_robot, sim.q)))
    assert sim.description["unmodelled"]["kind"] == "cable_direction"
    assert sim.description["unmodelled"]["rms_mm"] == rms


def test_the_unmodelled_error_is_smooth_along_the_path(campaign: SyntheticStations) -> None:
    assert campaign.unmodelled is not None
    e = campaign.unmodelled
    # About 30 samples per period of the ripple: consecutive readings err alike (independent
    # errors of the same RMS would jump by about 1 mm and not correlate at all).
    assert np.median(np.abs(np.diff(e))) < 0.25
    assert np.corrcoef(e[:-1], e[1:])[0, 1] > 0.95


def test_the_cable_error_depends_on_direction_only_and_not_linearly(
    campaign: SyntheticStations,
) -> None:
    anchor = np.array(campaign.sensors[0].anchor)
    points = tool_points(campaign.true_robot, campaign.q)
    e = cable_direction_error(points, anchor, 1.0, phases=(0.4, 1.3))
    # Points slid along their cables read the same error.
    farther = anchor + 1.7 * (points - anchor)
    np.testing.assert_allclose(cable_direction_error(farther, anchor, 1.0, phases=(0.4, 1.3)), e)
    # What an anchor shift can add to a reading is linear in u (plus a constant for an offset):
    # the best such fit leaves most of the error.
    u = (points - anchor) / np.linalg.norm(points - anchor, axis=1, keepdims=True)
    basis = np.column_stack([np.ones(len(u)), u])
    left = e - basis @ np.linalg.lstsq(basis, e, rcond=None)[0]
    assert np.sqrt(np.mean(left**2)) > 0.8
    np.testing.assert_allclose(np.linalg.norm(mean_cable_direction(points, anchor)), 1.0)
    assert np.all(cable_direction_error(points, anchor, 0.0) == 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_geometric_fit_cannot_absorb_the_unmodelled_error(robot: Robot, seed: int) -> None:
    campaign = trajectory_campaign(robot, dict(SEED_ERRORS), np.random.default_rng(seed))
    est = _geometric_fit(robot, campaign)
    assert est.converged
    assert est.rms_residual > 0.5
    # ... and what it absorbs it absorbs with absurd values: lengths off by far more than any
    # machining error (this is the campaign's point).
    lengths = [
        abs(v) for n, v in zip(est.names, est.delta, strict=True) if n.startswith(("a[", "d["))
    ]
    assert max(lengths) > 50.0


def test_without_the_unmodelled_error_the_fit_reaches_the_noise_floor(
    robot: Robot, clean: SyntheticStations
) -> None:
    assert clean.unmodelled is not None and np.all(clean.unmodelled == 0.0)
    est = _geometric_fit(robot, clean)
    assert est.rms_residual < 0.03  # the noise's std is 0.02 / sqrt(3) = 0.0115 mm


def test_bad_home_span_or_size_is_refused(robot: Robot) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match=r"joint 2: home -45 \+- 12 deg leaves the limits"):
        trajectory_campaign(robot, {}, rng, home_deg=(0, -45, 0, 0, 50, 0))
    with pytest.raises(InputError, match="6 values each"):
        trajectory_campaign(robot, {}, rng, spans_deg=(12, 12, 12))
    with pytest.raises(InputError, match="at least 2 poses"):
        trajectory_campaign(robot, {}, rng, 1)
    with pytest.raises(InputError, match="span must be >= 0"):
        trajectory_campaign(robot, {}, rng, spans_deg=(12, -1, 12, 4, 4, None))


def test_cli_writes_a_trajectory_campaign(tmp_path: Path) -> None:
    out_dir = tmp_path / "sim"
    args = ["simulate", "--path", "trajectory", "--poses", "300", "--errors", "paper"]
    result = runner.invoke(app, [*args, "--out", str(out_dir)])
    assert result.exit_code == 0, result.output
    assert "300 poses along a trajectory" in " ".join(result.output.split())
    data = pd.read_csv(out_dir / "data.csv")
    assert len(data) == 300 and "station" not in data
    assert {"distance", "true_distance", "unmodelled_mm"} <= set(data.columns)
    assert np.sqrt(np.mean(data["unmodelled_mm"] ** 2)) == pytest.approx(1.0, rel=0.1)
    noise = data["distance"] - data["true_distance"] - data["unmodelled_mm"]
    assert np.abs(noise).max() <= 0.02 + 1e-6
    truth = json.loads((out_dir / "truth.json").read_text())
    assert truth["path"]["kind"] == "trajectory" and truth["path"]["poses"] == 300
    assert truth["path"]["home_deg"] == list(ER20_TRAJECTORY_HOME_DEG)
    assert truth["unmodelled"] == truth["unmodelled"] | {"kind": "cable_direction", "rms_mm": 1.0}
    assert truth["errors"]["d[4]"] == 0.85
    assert (out_dir / "true_robot.yaml").exists()
    # --unmodelled sets the RMS; the random path stays as it was (no path, no extra column).
    runner.invoke(app, [*args, "--unmodelled", "0.4", "--out", str(tmp_path / "b")])
    b = pd.read_csv(tmp_path / "b" / "data.csv")
    assert np.sqrt(np.mean(b["unmodelled_mm"] ** 2)) == pytest.approx(0.4, rel=0.1)
    plain = runner.invoke(app, ["simulate", "--poses", "5", "--out", str(tmp_path / "r")])
    assert plain.exit_code == 0, plain.output
    assert "unmodelled_mm" not in pd.read_csv(tmp_path / "r" / "data.csv")
    assert "path" not in json.loads((tmp_path / "r" / "truth.json").read_text())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--path", "bogus"], "--path must be 'random' or 'trajectory', got 'bogus'"),
        (["--unmodelled", "1", "--path", "random"], "--unmodelled applies to --path trajectory"),
        (["--stations", "2", "--path", "trajectory"], "--path trajectory reads one station"),
        (["--path", "trajectory", "--unmodelled", "-1"], "RMS must be >= 0 mm"),
        (["--path", "trajectory", "--offset", "3"], "--offset applies to --path random only"),
    ],
)
def test_cli_refuses_bad_path_options(tmp_path: Path, extra: list[str], message: str) -> None:
    result = runner.invoke(app, ["simulate", *extra, "--out", str(tmp_path / "never")])
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()
