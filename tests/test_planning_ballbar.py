"""Ballbar plans: candidate pairs at the bar's length, what pair distances identify, and an
honest prediction against simulated calibrations with a known truth."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.errors import InputError
from robcal.estimators.map import maximum_a_posteriori
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements.pair_distance import PairDistance
from robcal.planning.candidates import Constraints, sample_pool, satisfied
from robcal.planning.pairs import pair_pool
from robcal.planning.plan import Plan, make_setup, plan_campaign
from robcal.problems import PairProblem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_JOINT_RANGES_DEG

SIGMA = 0.01


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot("er20_c10")


def box() -> np.ndarray:
    return np.radians(np.array(SEED_JOINT_RANGES_DEG, dtype=np.float64))


@pytest.fixture(scope="module")
def plan(robot: Robot) -> Plan:
    setup = make_setup(robot, "ballbar", sigma=SIGMA, bar_length=200.0)
    return plan_campaign(robot, setup, 40, Constraints(joint_box=box()), np.random.default_rng(0),
                         n_candidates=3000, curve=None)  # fmt: skip


def test_pairs_are_the_bar_length_apart_inside_the_constraints(robot: Robot) -> None:
    cons = Constraints(joint_box=box())
    pool = sample_pool(robot, cons, 500, np.random.default_rng(1))
    pairs = pair_pool(robot, cons, pool, 120.0, np.random.default_rng(2))
    n = robot.n_joints
    a, b = pairs.q[:, :n], pairs.q[:, n:]
    d = np.linalg.norm(tool_points(robot, b) - tool_points(robot, a), axis=1)
    np.testing.assert_allclose(d, 120.0, rtol=1e-6)
    assert satisfied(robot, cons, b, tool_points(robot, b)).all()
    assert pairs.q.shape[0] + pairs.rejected["pair"] == pool.q.shape[0]
    assert pairs.q.shape[0] > 0.8 * pool.q.shape[0]  # most poses find a partner


def test_a_bar_longer_than_the_robot_is_refused(robot: Robot) -> None:
    cons = Constraints(joint_box=box())
    pool = sample_pool(robot, cons, 50, np.random.default_rng(1))
    with pytest.raises(InputError, match="--bar-length"):
        pair_pool(robot, cons, pool, 50_000.0, np.random.default_rng(2))


def test_pair_distances_see_neither_the_base_nor_an_anchor(plan: Plan) -> None:
    assert not any(n.startswith(("anchor", "base")) for n in plan.free)
    assert plan.setup.anchors is None and plan.q.shape == (40, 12)
    assert plan.planned.validation_rms < plan.random.validation_rms


def _simulated_rms(robot: Robot, plan: Plan, q_val: np.ndarray, seed: int) -> float:
    """Measure the plan's pairs with the true robot, calibrate by MAP, RMS against the true pair
    distances of ``q_val`` (mm)."""
    true = robot.with_errors(SEED_ERRORS)
    n, m, k = robot.n_joints, plan.q.shape[0], q_val.shape[0]
    rng = np.random.default_rng(seed)

    def lengths(r: Robot, q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(tool_points(r, q[:, n:]) - tool_points(r, q[:, :n]), axis=1)

    measured = lengths(true, plan.q) + rng.normal(0, SIGMA, m)
    pairs = np.stack([np.arange(m), m + np.arange(m)], axis=1)
    both = np.concatenate([plan.q[:, :n], plan.q[:, n:]])
    problem = PairProblem(robot, PairDistance(sigma=SIGMA), both, pairs, measured, plan.free)
    est, _ = maximum_a_posteriori(problem, None, rng)
    robot_hat, model_hat = problem.split(est.full)
    pts = np.concatenate(
        [tool_points(robot_hat, q_val[:, :n]), tool_points(robot_hat, q_val[:, n:])]
    )
    pred = model_hat.predict(pts, np.stack([np.arange(k), k + np.arange(k)], axis=1))
    return float(np.sqrt(np.mean((pred - lengths(true, q_val)) ** 2)))


def test_the_predicted_validation_rms_is_what_simulation_gives(robot: Robot, plan: Plan) -> None:
    q_val = plan.pool.q[np.random.default_rng(5).choice(plan.pool.q.shape[0], 500, replace=False)]
    sims = [_simulated_rms(robot, plan, q_val, s) for s in range(8)]
    pooled = float(np.sqrt(np.mean(np.square(sims))))
    assert pooled == pytest.approx(plan.planned.validation_rms, rel=0.3)


@pytest.mark.slow
def test_cli_writes_one_row_per_pair(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import pandas as pd

    out = tmp_path / "plan"
    res = CliRunner().invoke(app, ["plan", "--instrument", "ballbar", "--bar-length", "150",
                                   "--poses", "30", "--candidates", "1500", "--no-curve",
                                   "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "poses.csv")
    assert list(table.columns[:13]) == ["pair", *[f"a_j{j}" for j in range(1, 7)],
                                        *[f"b_j{j}" for j in range(1, 7)]]  # fmt: skip
    np.testing.assert_allclose(table["length_mm"], 150.0, rtol=1e-6)
    bad = CliRunner().invoke(app, ["plan", "--bar-length", "150", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "--bar-length applies to --instrument ballbar" in bad.output
