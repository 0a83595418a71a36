"""A UR5 whose axes 2 and 3 are tilted by 0.05 deg: Hayati's beta recovers the tilt, plain MDH
cannot describe it. Laser-tracker positions, 100 poses, 0.01 mm noise."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.estimators import levenberg_marquardt
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import Position, fit_instrument
from robcal.problems import Problem
from robcal.robot import mdh_names, parallel_betas
from robcal.simulation import random_errors

TILT_DEG = 0.05
NOISE_MM = 0.01


def _fit(seed: int, with_beta: bool):  # type: ignore[no-untyped-def]
    ur5 = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    rng = np.random.default_rng(seed)
    errors = random_errors(ur5, rng, length_mm=0.2, angle_deg=0.01)
    errors["beta[2]"] = np.radians(TILT_DEG)
    true = ur5.with_errors(errors)
    q = rng.uniform(-np.pi, np.pi, (100, 6))
    tracker = Position((300.0, -1500.0, 200.0, 0.01, 0.02, 1.0))
    measured = tracker.predict(tool_points(true, q)) + rng.normal(0, NOISE_MM, 300)
    start = fit_instrument(tool_points(ur5, q), measured.reshape(-1, 3))
    betas = parallel_betas(ur5) if with_beta else []
    free = (*mdh_names(6), *betas, "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(ur5, start, q, measured, free)
    report = analyze(problem)
    chosen = problem.with_free(report.chosen)
    estimate = levenberg_marquardt(chosen)
    robot, _ = chosen.split(estimate.full)
    return report, estimate, robot


@pytest.mark.parametrize("seed", [0, 1])
def test_beta_recovers_the_tilt(seed: int) -> None:
    report, est, robot = _fit(seed, with_beta=True)
    assert "beta[2]" in report.chosen and "beta[3]" in report.chosen
    i = est.names.index("beta[2]")
    assert abs(est.delta[i] - np.radians(TILT_DEG)) <= 3 * est.std[i]
    assert est.rms_residual < 1.5 * NOISE_MM  # the model explains the data to the noise
    assert np.abs(np.concatenate([robot.a, robot.d])).max() < 10_000.0  # no length above 10 m


@pytest.mark.parametrize("seed", [0, 1])
def test_plain_mdh_cannot_describe_the_tilt(seed: int) -> None:
    """Without beta the tilt has no direction in the model: LM stops at a residual an order of
    magnitude above the noise (the exact MDH description would put a common normal hundreds of
    metres away). No identified length exceeds 10 m here either."""
    report, est, robot = _fit(seed, with_beta=False)
    assert not any(n.startswith("beta") for n in report.chosen)
    assert est.rms_residual > 5 * NOISE_MM
    assert np.abs(np.concatenate([robot.a, robot.d])).max() < 10_000.0
