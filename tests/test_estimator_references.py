"""Estimators against independent computations: a dense numpy EKF, the closed-form robust
covariance, a plain least-squares step, and Monte-Carlo calibration of robust LM's errors."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.estimators import ekf, levenberg_marquardt, linearized_step
from robcal.estimators.lm import robust_lm
from robcal.estimators.rpf import (
    optimal_bandwidth,
    particle_filter,
    regularize,
    weighted_mean_cov,
)
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_SUBSET

ANCHOR = np.array([1645.0, 950.0, 300.0])


def _problem(er20: Robot, seed: int, noise: float = 0.0, n: int = 50, outliers: int = 0) -> Problem:
    rng = np.random.default_rng(seed)
    true = er20.with_errors(SEED_ERRORS)
    q = random_q(er20, rng, n)
    measured = PointDistance(tuple(ANCHOR)).predict(tool_points(true, q))  # type: ignore[arg-type]
    measured = measured + rng.normal(0.0, noise, n)
    measured[:outliers] += 5.0
    start = PointDistance(tuple(ANCHOR + np.array([2.0, -1.0, 3.0])))  # type: ignore[arg-type]
    return Problem(er20, start, q, measured, SEED_SUBSET)


def _truth(problem: Problem) -> np.ndarray:
    t = np.array([SEED_ERRORS.get(n, 0.0) for n in problem.free])
    t[-3:] = ANCHOR - np.asarray(problem.model.anchor)
    return t


# --- EKF -------------------------------------------------------------------------------------


def _dense_ekf(x, P, H, b, R, Q):  # type: ignore[no-untyped-def]
    """Textbook scalar updates with dense matrices: P += Q, gain, Joseph form."""
    x, P = x.copy(), P.copy()
    eye = np.eye(x.size)
    for h, bk in zip(H, b, strict=True):
        P = P + Q
        S = h @ P @ h + R
        K = P @ h / S
        x = x + K * (-bk - h @ x)
        A = eye - np.outer(K, h)
        P = A @ P @ A.T + R * np.outer(K, K)
    return x, P


def _angle_factor(problem: Problem, per_unit: float) -> np.ndarray:
    return np.array([per_unit**2 if u == "rad" else 1.0 for u in problem.free_units])


@pytest.mark.parametrize(("units", "per_unit"), [("deg", np.pi / 180.0), ("rad", 1.0)])
def test_ekf_with_process_noise_against_a_dense_reference(
    er20: Robot, units: str, per_unit: float
) -> None:
    problem = _problem(er20, 0, noise=0.01)
    m = problem.n_measurements
    q = 1e-4 if units == "deg" else 1e-9
    est = ekf(problem, q=q, p0=4e-4, state_units=units, max_iterations=2 * m + 7)
    f2 = _angle_factor(problem, per_unit)
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    x, P = np.zeros(problem.n_free), 4e-4 * np.diag(f2)
    Q = q * np.diag(f2)
    history = []
    for rows in (np.arange(m), np.arange(m), np.arange(7)):
        x, P = _dense_ekf(x, P, J0[rows], r0[rows], 1e-4, Q)
        history.append(np.mean((r0 + J0 @ x) ** 2))
    np.testing.assert_allclose(est.delta, x, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(est.covariance, P, rtol=1e-7, atol=1e-16)
    np.testing.assert_allclose(est.history, history, rtol=1e-7)
    assert est.iterations == 2 * m + 7 and not est.converged
    assert f"cap of {2 * m + 7} updates" in est.message


def test_ekf_process_noise_changes_the_estimate(er20: Robot) -> None:
    """Q = q I in deg^2 for angles: the random walk of 0.01 deg per update that the seed uses
    leaves a covariance well above the Q = 0 posterior's."""
    problem = _problem(er20, 1, noise=0.01)
    m = problem.n_measurements
    with_q = ekf(problem, max_iterations=m)
    without = ekf(problem, q=0.0, max_iterations=m)
    ratio = np.diag(with_q.covariance) / np.diag(without.covariance)
    assert np.all(ratio > 1.0)
    f2 = _angle_factor(problem, np.pi / 180.0)
    # P never shrinks below what a single update can leave after adding Q: at least Q's order.
    assert np.all(np.diag(with_q.covariance) > 0.1 * 1e-4 * f2)


def test_ekf_explicit_r_and_prior_mean(er20: Robot) -> None:
    problem = _problem(er20, 2, noise=0.01)
    m = problem.n_measurements
    prior = 0.1 * _truth(problem)
    est = ekf(problem, r=3e-4, q=1e-5, prior_mean=prior, max_iterations=m)
    f2 = _angle_factor(problem, np.pi / 180.0)
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    x, P = _dense_ekf(prior, 1e-4 * np.diag(f2), J0, r0, 3e-4, 1e-5 * np.diag(f2))
    np.testing.assert_allclose(est.delta, x, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(est.covariance, P, rtol=1e-7, atol=1e-16)


def test_iterated_ekf_against_a_dense_reference(er20: Robot) -> None:
    problem = _problem(er20, 3, noise=0.01)
    m = problem.n_measurements
    est = ekf(problem, q=1e-6, p0=1e-2, linearization="iterated", max_iterations=3 * m)
    f2 = _angle_factor(problem, np.pi / 180.0)
    x, P = np.zeros(problem.n_free), 1e-2 * np.diag(f2)
    history = []
    for _ in range(3):
        r, J = problem.residuals_and_jacobian(x)
        b = r - J @ x
        x, P = _dense_ekf(x, P, J, b, 1e-4, 1e-6 * np.diag(f2))
        history.append(np.mean((b + J @ x) ** 2))
    np.testing.assert_allclose(est.delta, x, rtol=1e-6, atol=1e-11)
    np.testing.assert_allclose(est.history, history, rtol=1e-6)


def test_ekf_stops_when_the_objective_is_met(er20: Robot) -> None:
    problem = _problem(er20, 4, noise=0.01)
    m = problem.n_measurements
    est = ekf(problem, objective_tol=1.0)  # met after the first pass
    assert est.converged and est.iterations == m and est.history.size == 1
    assert est.history[0] < 1.0
    assert f"below 1 after {m} updates" in est.message
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    exactly = float(np.mean((r0 + J0 @ est.delta) ** 2))
    assert est.history[0] == pytest.approx(exactly, rel=1e-12)
    assert not ekf(problem, objective_tol=exactly, max_iterations=m).converged  # not below


def test_kalman_sweep_with_process_noise_is_the_dense_reference() -> None:
    """The compiled sweep with Q != 0 against the dense loop; the covariance stays positive."""
    from robcal.estimators import kalman_updates

    rng = np.random.default_rng(1)
    n, m = 7, 300
    H = rng.normal(size=(m, n)) * np.logspace(-2, 2, n)
    b = rng.normal(size=m)
    A = rng.normal(size=(n, n))
    P0, Q = A @ A.T + np.eye(n), np.diag(rng.uniform(1e-6, 1e-4, n))
    x, P = kalman_updates(np.ones(n), P0, H, b, 0.05, Q)
    xr, Pr = _dense_ekf(np.ones(n), P0, H, b, 0.05, Q)
    np.testing.assert_allclose(x, xr, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(P, Pr, rtol=1e-7, atol=1e-14)
    assert np.linalg.eigvalsh(P).min() > 0


# --- least squares ---------------------------------------------------------------------------


def test_linearized_step_is_one_plain_least_squares_step(er20: Robot) -> None:
    problem = _problem(er20, 0)
    est = linearized_step(problem)
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    step = np.linalg.lstsq(J0, -r0, rcond=None)[0]
    np.testing.assert_allclose(est.delta, step, rtol=1e-7, atol=1e-12)
    assert est.iterations == 1 and est.converged
    # Noise-free data: the one step leaves only the linearization error, in each unit.
    err = est.delta - _truth(problem)
    rad = np.array([u == "rad" for u in problem.free_units])
    assert np.abs(err[rad]).max() < 1e-4  # rad: a tenth of the smallest planted angle error
    assert np.abs(err[~rad]).max() < 0.1  # mm: a third of the smallest planted length error
    assert np.abs(err).max() > 1e-9  # and it is not LM's solution


def test_robust_lm_covariance_is_the_sandwich_closed_form(er20: Robot) -> None:
    problem = _problem(er20, 5, noise=0.0115, outliers=3)
    est = robust_lm(problem)
    r, J = problem.residuals_and_jacobian(est.delta)
    s = 1.4826 * np.median(np.abs(r - np.median(r)))
    c = 2.385 * s
    # The M-estimator's sandwich, written out: psi = r / (1 + (r/c)^2) and its slope.
    psi = r / (1.0 + (r / c) ** 2)
    slope = (1.0 - (r / c) ** 2) / (1.0 + (r / c) ** 2) ** 2
    A_inv = np.linalg.inv(J.T @ (slope[:, None] * J))
    m, n = J.shape
    cov = m / (m - n) * A_inv @ (J.T @ (psi[:, None] ** 2 * J)) @ A_inv
    np.testing.assert_allclose(est.covariance, cov, rtol=1e-6)
    assert "3 reading(s) weighted below 0.1" in est.message
    assert f"Cauchy scale {2.385 * s:.4g} mm" in est.message
    z = (est.delta - _truth(problem)) / est.std
    assert np.abs(z).max() < 5.0  # the planted 5 mm outliers did not pull the fit


def _robust_runs(er20: Robot, n_sets: int = 20):  # type: ignore[no-untyped-def]
    ratios, z_plain, z_robust = [], [], []
    for seed in range(n_sets):
        problem = _problem(er20, 100 + seed, noise=0.0115)
        plain, robust = levenberg_marquardt(problem), robust_lm(problem)
        ratios.append(robust.std / plain.std)
        z_plain.append((plain.delta - _truth(problem)) / plain.std)
        z_robust.append((robust.delta - _truth(problem)) / robust.std)
    return np.array(ratios), np.array(z_plain), np.array(z_robust)


@pytest.mark.slow
def test_robust_lm_standard_deviations_are_lms_within_a_factor(er20: Robot) -> None:
    """Clean Gaussian noise: robust LM's std is LM's within a factor of 1.5 either way (the
    Cauchy loss at 95% efficiency changes it by a few per cent; a covariance without the
    scale squared is off by a factor of 100)."""
    ratios, z_plain, _ = _robust_runs(er20, 10)
    median_ratio = np.median(ratios, axis=0)
    assert np.all(median_ratio > 1 / 1.5) and np.all(median_ratio < 1.5), median_ratio
    assert 0.8 < np.std(z_plain) < 1.25  # plain LM's own scatter matches its std


@pytest.mark.slow
def test_robust_lm_errors_scatter_as_its_std_says(er20: Robot) -> None:
    """Over repeated clean data sets, (estimate - truth) / std has unit spread, as for LM."""
    _, _, z_robust = _robust_runs(er20, 15)
    assert 0.8 < np.std(z_robust) < 1.25, np.std(z_robust)


# --- RPF: Epanechnikov bandwidth and shrink ----------------------------------------------------


def _filter(bandwidth, kernel: str, shrink: bool, seed: int = 0):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    X = rng.normal(0.0, 1.0, (400, 2))
    return particle_filter(
        lambda k, P: -0.5 * (P[:, 0] - 0.3) ** 2 / 0.01 if k == 0 else np.zeros(P.shape[0]),
        3,
        X,
        rng,
        bandwidth=bandwidth,
        kernel=kernel,
        shrink=shrink,
        max_iterations=3,
    )


@pytest.mark.parametrize("shrink", [False, True])
def test_optimal_bandwidth_is_the_kernels_own(shrink: bool) -> None:
    h_e = optimal_bandwidth(2, 400, "epanechnikov")
    h_g = optimal_bandwidth(2, 400, "gaussian")
    out = _filter("optimal", "epanechnikov", shrink)
    assert out.resamples == 1
    same = _filter(h_e, "epanechnikov", shrink)
    np.testing.assert_array_equal(out.particles, same.particles)
    other = _filter(h_g, "epanechnikov", shrink)
    assert not np.allclose(out.particles, other.particles)
    gauss = _filter("optimal", "gaussian", shrink)
    np.testing.assert_array_equal(gauss.particles, _filter(h_g, "gaussian", shrink).particles)


def test_epanechnikov_bandwidth_hand_worked() -> None:
    # n = 1: c_1 = 2, A = (8 * 5 * 2 sqrt(pi) / 2)^(1/5); n = 3: c_3 = 4 pi / 3.
    assert optimal_bandwidth(1, 32, "epanechnikov") == pytest.approx(
        (40.0 * np.sqrt(np.pi)) ** 0.2 / 2.0, rel=1e-12
    )
    c3 = 4.0 * np.pi / 3.0
    A3 = (8.0 * 7.0 * (2.0 * np.sqrt(np.pi)) ** 3 / c3) ** (1.0 / 7.0)
    assert optimal_bandwidth(3, 128, "epanechnikov") == pytest.approx(A3 * 128 ** (-1 / 7))
    assert optimal_bandwidth(4, 1, "gaussian") == pytest.approx((4.0 / 6.0) ** 0.125)
    with pytest.raises(Exception, match="unknown kernel"):
        optimal_bandwidth(2, 10, "triangular")


@pytest.mark.parametrize("shrink", [True, False])
def test_epanechnikov_regularization_moments(shrink: bool) -> None:
    """The Epanechnikov kernel has per-axis variance 1/(n+4): without shrink the cloud's
    covariance grows by 1 + h^2/(n+4); with it the covariance is kept. h = 1.5 makes a
    Gaussian-variance shrink (1 - h^2 < 0) collapse the cloud, so the two cannot be confused."""
    rng = np.random.default_rng(11)
    N, h, dim = 40_000, 1.5, 2
    X = rng.multivariate_normal([1.0, -2.0], [[2.0, 0.6], [0.6, 0.5]], N)
    w = np.exp(rng.normal(0, 0.3, N))
    w /= w.sum()
    mean0, cov0 = weighted_mean_cov(X, w)
    Y = regularize(X, w, h, "epanechnikov", rng, shrink=shrink)
    mean1, cov1 = weighted_mean_cov(Y, np.full(N, 1 / N))
    se = np.sqrt((2 + h * h / (dim + 4)) * np.diag(cov0) / N)
    assert np.all(np.abs(mean1 - mean0) < 4.5 * se)
    expected = cov0 if shrink else (1 + h * h / (dim + 4)) * cov0
    np.testing.assert_allclose(np.diag(cov1), np.diag(expected), rtol=4.5 * np.sqrt(4 / N))


def test_cauchy_covariance_written_out() -> None:
    """The sandwich on a small random problem, its fallback when the slope matrix is not
    positive definite (most readings beyond c), and the refusal when there is no redundancy."""
    from robcal.estimators.lm import cauchy_covariance

    rng = np.random.default_rng(3)
    m, n, c = 12, 3, 0.5
    J = rng.normal(size=(m, n))
    r = rng.normal(0.0, 0.2, m)
    u2 = (r / c) ** 2
    psi, slope = r / (1 + u2), (1 - u2) / (1 + u2) ** 2
    A = J.T @ (slope[:, None] * J)
    B = J.T @ (psi[:, None] ** 2 * J)
    sandwich = m / (m - n) * np.linalg.solve(A, np.linalg.solve(A, B).T).T
    np.testing.assert_allclose(cauchy_covariance(r, J, c), sandwich, rtol=1e-10)
    # Most readings far beyond c: A is not positive definite, Huber's scalar form is used.
    r_far = np.concatenate([rng.choice([-1.0, 1.0], 9) * rng.uniform(2.0, 4.0, 9), r[:3]])
    u2 = (r_far / c) ** 2
    psi, slope = r_far / (1 + u2), (1 - u2) / (1 + u2) ** 2
    assert np.linalg.eigvalsh(J.T @ (slope[:, None] * J)).min() < 0
    huber = (psi @ psi) / (m - n) / max(np.mean(slope), 1e-12) ** 2 * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(cauchy_covariance(r_far, J, c), huber, rtol=1e-8)
    # All readings beyond c: the mean slope is negative and the floor 1e-12 applies.
    r_all = np.full(m, 3.0)
    u2 = (r_all / c) ** 2
    psi = r_all / (1 + u2)
    floor = (psi @ psi) / (m - n) / 1e-24 * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(cauchy_covariance(r_all, J, c), floor, rtol=1e-8)
    for rows in (n, n - 1):  # no redundancy: no covariance
        cov = cauchy_covariance(r[:rows], J[:rows], c)
        assert cov.shape == (n, n) and np.all(np.isinf(cov))
