from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import InputError
from robcal.estimators import ekf, kalman_updates, levenberg_marquardt
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_SUBSET


def _posterior(x0, P0, H, b, R):  # type: ignore[no-untyped-def]
    """Exact Gaussian posterior of x given residual_k = b_k + H_k x ~ N(0, R), prior N(x0, P0)."""
    info = np.linalg.inv(P0) + H.T @ H / R
    cov = np.linalg.inv(info)
    mean = cov @ (np.linalg.solve(P0, x0) - H.T @ b / R)
    return mean, cov


def test_one_pass_equals_the_closed_form_posterior() -> None:
    rng = np.random.default_rng(0)
    n, m = 5, 40
    A = rng.normal(size=(n, n))
    P0 = A @ A.T + n * np.eye(n)
    x0 = rng.normal(size=n)
    H = rng.normal(size=(m, n))
    b = rng.normal(size=m)
    R = 0.3
    x, P = kalman_updates(x0, P0, H, b, R, np.zeros((n, n)))
    mean, cov = _posterior(x0, P0, H, b, R)
    np.testing.assert_allclose(x, mean, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(P, cov, rtol=1e-8, atol=1e-14)


def _dense_updates(x, P, H, b, R, Q):  # type: ignore[no-untyped-def]
    """Textbook scalar updates with dense matrices: P += Q, gain, Joseph form, no symmetrising."""
    eye = np.eye(x.size)
    for h, bk in zip(H, b, strict=True):
        P = P + Q
        K = P @ h / (h @ P @ h + R)
        x = x + K * (-bk - h @ x)
        A = eye - np.outer(K, h)
        P = A @ P @ A.T + R * np.outer(K, K)
    return x, P


def test_joseph_form_matches_a_dense_reference_on_a_badly_scaled_problem() -> None:
    """Columns spanning six decades and Q != 0: the compiled sweep equals the dense loop, and its
    covariance stays positive definite."""
    rng = np.random.default_rng(1)
    n = 19
    H = rng.normal(size=(2_000, n)) * np.logspace(-3, 3, n)
    b = rng.normal(size=2_000)
    Q = 1e-8 * np.eye(n)
    x, P = kalman_updates(np.zeros(n), 1e-4 * np.eye(n), H, b, 1e-4, Q)
    xr, Pr = _dense_updates(np.zeros(n), 1e-4 * np.eye(n), H, b, 1e-4, Q)
    np.testing.assert_allclose(x, xr, rtol=1e-6, atol=1e-10)
    scale = np.sqrt(np.outer(np.diag(Pr), np.diag(Pr)))
    assert np.abs(P - Pr).max() / scale.max() < 1e-6
    assert np.linalg.eigvalsh(P).min() > 0


def _problem(er20: Robot, rng: np.random.Generator, noise: float = 0.0) -> Problem:
    true = er20.with_errors(SEED_ERRORS)
    anchor = (1645.0, 950.0, 300.0)
    q = random_q(er20, rng, 50)
    measured = PointDistance(anchor).predict(tool_points(true, q)) + rng.uniform(-noise, noise, 50)
    return Problem(er20, PointDistance((1646.0, 949.0, 302.0)), q, measured, SEED_SUBSET)


def test_ekf_on_a_problem_is_the_linearized_posterior(
    er20: Robot, rng: np.random.Generator
) -> None:
    """One pass, no process noise, nominal linearization: the exact posterior of the linear
    error model. This pins the signs and units of ekf() on a real Problem."""
    problem = _problem(er20, rng, noise=0.02)
    est = ekf(problem, q=0.0, max_iterations=problem.n_measurements)
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    f2 = np.array([(np.pi / 180) ** 2 if u == "rad" else 1.0 for u in problem.free_units])
    mean, cov = _posterior(np.zeros(problem.n_free), 1e-4 * np.diag(f2), J0, r0, 1e-4)
    np.testing.assert_allclose(est.delta, mean, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(est.covariance, cov, rtol=1e-6, atol=1e-18)
    assert est.iterations == problem.n_measurements


def test_iterated_ekf_removes_the_linearization_error(
    er20: Robot, rng: np.random.Generator
) -> None:
    """Noise-free data: LM finds the truth; the EKF linearized at the nominal model stops at the
    linearized model's solution, while relinearizing every pass goes on towards the truth."""
    problem = _problem(er20, rng)
    lm = levenberg_marquardt(problem)
    options = dict(q=0.0, p0=1.0, max_iterations=5_000, objective_tol=0.0)
    nominal = ekf(problem, linearization="nominal", **options)  # type: ignore[arg-type]
    iterated = ekf(problem, linearization="iterated", **options)  # type: ignore[arg-type]
    err_nominal = np.abs(nominal.delta - lm.delta).max()
    err_iterated = np.abs(iterated.delta - lm.delta).max()
    assert err_nominal > 1e-3  # the linearization error of the seed's model is real...
    assert err_iterated < err_nominal / 20  # ...and relinearizing removes it
    assert iterated.history[-1] < 1e-8 < nominal.history[-1]


def test_seed_settings_run_to_the_cap(er20: Robot, rng: np.random.Generator) -> None:
    problem = _problem(er20, rng, noise=0.02)
    est = ekf(problem)
    assert est.iterations == 10_000 and not est.converged  # noise keeps the objective above 1e-6
    assert est.history.size == 200
    assert "cap of 10000" in est.message


def test_bad_options(er20: Robot, rng: np.random.Generator) -> None:
    problem = _problem(er20, rng)
    with pytest.raises(InputError, match="linearization"):
        ekf(problem, linearization="second-order")
    with pytest.raises(InputError, match="state_units"):
        ekf(problem, state_units="grad")
