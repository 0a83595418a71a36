from __future__ import annotations

import numpy as np

from helpers import random_q
from robcal.estimators import least_squares_covariance, levenberg_marquardt, linearized_step
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_SUBSET


def _seed_problem(er20: Robot, rng: np.random.Generator, noise: float, n: int = 50):  # type: ignore[no-untyped-def]
    true = er20.with_errors(SEED_ERRORS)
    anchor = np.array([1645.0, 950.0, 300.0])
    q = random_q(er20, rng, n)
    measured = PointDistance(tuple(anchor)).predict(tool_points(true, q))  # type: ignore[arg-type]
    measured = measured + rng.uniform(-noise, noise, n)
    start = PointDistance(tuple(anchor + np.array([2.0, -1.0, 3.0])))  # type: ignore[arg-type]
    return Problem(er20, start, q, measured, SEED_SUBSET), anchor


def _truth(problem: Problem, anchor: np.ndarray) -> np.ndarray:
    t = np.array([SEED_ERRORS.get(n, 0.0) for n in problem.free])
    t[-3:] = anchor - np.asarray(problem.model.anchor)
    return t


def test_lm_recovers_exact_errors_without_noise(er20: Robot, rng: np.random.Generator) -> None:
    problem, anchor = _seed_problem(er20, rng, noise=0.0)
    est = levenberg_marquardt(problem)
    assert est.converged
    np.testing.assert_allclose(est.delta, _truth(problem, anchor), atol=1e-8)
    assert est.rms_residual < 1e-9
    assert est.wall_s > 0 and est.iterations >= 2


def test_linearized_step_is_one_step_and_close(er20: Robot, rng: np.random.Generator) -> None:
    problem, anchor = _seed_problem(er20, rng, noise=0.0)
    est = linearized_step(problem)
    assert est.iterations == 1
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    np.testing.assert_allclose(est.delta, np.linalg.lstsq(J0, -r0, rcond=None)[0], rtol=1e-7,
                               atol=1e-12)  # fmt: skip
    err = np.abs(est.delta - _truth(problem, anchor))
    rad = np.array([u == "rad" for u in problem.free_units])
    # One step from the nominal leaves the second-order error of the linearization, in each unit
    # below a third of the smallest planted error (0.17 mrad, 0.3 mm), yet far above LM's
    # round-off, which is what distinguishes the two.
    assert err[rad].max() < 0.17e-3 / 3
    assert err[~rad].max() < 0.3 / 3
    assert err.max() > 1e-9


def test_covariance_of_a_linear_fit() -> None:
    """For y = a + b x with known noise, s^2 (J^T J)^-1 matches the textbook formula."""
    rng = np.random.default_rng(1)
    x = np.linspace(0, 1, 30)
    J = np.stack([np.ones_like(x), x], axis=1)
    r = rng.normal(0, 0.1, 30)
    cov = least_squares_covariance(J, r)
    s2 = r @ r / 28
    sxx = np.sum((x - x.mean()) ** 2)
    assert np.isclose(cov[1, 1], s2 / sxx)
    assert np.isclose(cov[0, 0], s2 * (1 / 30 + x.mean() ** 2 / sxx))


def test_lm_standard_deviations_are_calibrated(er20: Robot) -> None:
    """Over repeated noisy runs, the spread of (estimate - truth) / std is close to 1."""
    z = []
    for seed in range(30):
        problem, anchor = _seed_problem(er20, np.random.default_rng(seed), noise=0.02)
        est = levenberg_marquardt(problem)
        z.append((est.delta - _truth(problem, anchor)) / est.std)
    spread = np.std(np.array(z), axis=0)
    assert np.all(spread > 0.6) and np.all(spread < 1.5), spread
