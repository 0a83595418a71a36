"""Small, fast checks of the estimators' plumbing: the hybrid is exactly the EKF then the RPF
started from it, the RPF's default prior is the seed's P0, and the covariance edge cases."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import InputError
from robcal.estimators import METHODS, ekf, ekf_rpf, least_squares_covariance, rpf
from robcal.estimators.base import SEED_R, reading_variance
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_SUBSET


def _problem(er20: Robot, seed: int = 0, n: int = 40) -> Problem:
    rng = np.random.default_rng(seed)
    q = random_q(er20, rng, n)
    wire = PointDistance((1645.0, 950.0, 300.0))
    measured = wire.predict(tool_points(er20.with_errors(SEED_ERRORS), q))
    measured = measured + rng.normal(0, 0.0115, n)
    return Problem(er20, PointDistance((1646.0, 949.0, 301.0)), q, measured, SEED_SUBSET)


def test_the_methods_registry() -> None:
    assert sorted(METHODS) == ["ekf", "ekf+rpf", "lm", "lm_robust", "ls", "rpf"]
    assert METHODS["ekf"] is ekf and METHODS["rpf"] is rpf and METHODS["ekf+rpf"] is ekf_rpf


def test_ekf_then_rpf_from_its_estimate(er20: Robot) -> None:
    problem = _problem(er20)
    m = problem.n_measurements
    ekf_opts = {"max_iterations": 2 * m}
    rpf_opts = {"n_particles": 300, "max_iterations": 2 * m}
    both = ekf_rpf(problem, np.random.default_rng(3), ekf_options=ekf_opts, rpf_options=rpf_opts)
    first = ekf(problem, **ekf_opts)  # type: ignore[arg-type]
    second = rpf(problem, np.random.default_rng(3), prior_mean=first.delta,
                 prior_cov=first.covariance, **rpf_opts)  # type: ignore[arg-type]  # fmt: skip
    np.testing.assert_array_equal(both.delta, second.delta)
    np.testing.assert_array_equal(both.covariance, second.covariance)
    assert both.method == "ekf+rpf"
    assert both.iterations == first.iterations + second.iterations == 4 * m
    assert [name for name, _ in both.stages] == ["ekf", "rpf"]
    assert both.wall_s >= sum(t for _, t in both.stages) > 0
    assert both.message == f"EKF: {first.message}; RPF: {second.message}"


def test_rpf_default_prior_is_the_seeds_p0(er20: Robot) -> None:
    """With a flat likelihood nothing is learnt: the cloud is the prior, 0.01 mm on lengths and
    0.01 deg on angles."""
    problem = _problem(er20)
    est = rpf(problem, np.random.default_rng(0), n_particles=20_000, r=1e12, max_iterations=1)
    sd = np.array([np.radians(0.01) if u == "rad" else 0.01 for u in problem.free_units])
    np.testing.assert_allclose(np.sqrt(np.diag(est.covariance)), sd, rtol=0.05)
    assert np.all(np.abs(est.delta) < 5 * sd / np.sqrt(20_000))
    assert est.iterations == 1 and not est.converged
    assert est.message == "stopped at the cap of 1 iterations (0 resamples)"


def test_rpf_converges_and_says_so(er20: Robot) -> None:
    problem = _problem(er20)
    m = problem.n_measurements
    est = rpf(problem, np.random.default_rng(1), n_particles=200, objective_tol=10.0,
              max_iterations=5 * m)  # fmt: skip
    assert est.converged and est.iterations == m
    assert est.message == f"objective below 10 after {m} iterations"
    assert est.history.size == 1


def test_rpf_input_checks(er20: Robot) -> None:
    problem = _problem(er20)
    with pytest.raises(InputError, match="unknown model 'quadratic'"):
        rpf(problem, model="quadratic")
    with pytest.raises(InputError, match="n_particles must be at least 2, got 1"):
        rpf(problem, n_particles=1)
    rpf(problem, n_particles=2, max_iterations=2)  # two is enough


def test_rpf_with_move_stays_near_its_prior(er20: Robot) -> None:
    problem = _problem(er20)
    est = rpf(problem, np.random.default_rng(2), n_particles=300, move=True, max_iterations=40)
    assert np.all(np.isfinite(est.delta))
    sd = np.array([np.radians(0.01) if u == "rad" else 0.01 for u in problem.free_units])
    assert np.all(np.abs(est.delta) < 5 * sd)


def test_least_squares_covariance_edge_cases() -> None:
    J = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    r = np.array([0.1, -0.2, 0.3])
    cov = least_squares_covariance(J, r)
    s2 = float(r @ r) / (3 - 2)
    np.testing.assert_allclose(cov, s2 * np.linalg.inv(J.T @ J), rtol=1e-12)
    # No more readings than parameters, or a singular Jacobian: infinite.
    assert np.all(np.isinf(least_squares_covariance(J[:2], r[:2])))
    singular = np.array([[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]])
    assert np.all(np.isinf(least_squares_covariance(singular, r)))
    assert least_squares_covariance(J[:2], r[:2]).shape == (2, 2)


def test_estimate_std_rms_and_reading_variance(er20: Robot) -> None:
    problem = _problem(er20)
    est = METHODS["lm"](problem, np.random.default_rng(0))
    np.testing.assert_allclose(est.std, np.sqrt(np.diag(est.covariance)))
    assert est.rms_residual == pytest.approx(np.sqrt(np.mean(est.residuals**2)))
    assert SEED_R == 1e-4 and reading_variance(problem) == 1e-4

    class Weighted:
        noise_variance = 1.0

    assert reading_variance(Weighted()) == 1.0


def test_weights_hand_worked() -> None:
    from robcal.estimators.rpf import effective_sample_size, normalized_weights, weighted_mean_cov

    w = normalized_weights(np.log(np.array([1.0, 3.0])) + 700.0)  # shifted: no overflow
    np.testing.assert_allclose(w, [0.25, 0.75], rtol=1e-12)
    assert effective_sample_size(w) == pytest.approx(1.0 / (0.25**2 + 0.75**2))
    X = np.array([[0.0, 1.0], [4.0, -1.0]])
    mean, cov = weighted_mean_cov(X, w)
    np.testing.assert_allclose(mean, [3.0, -0.5])
    # Deviations (-3, 1.5) and (1, -0.5) with weights 1/4, 3/4.
    np.testing.assert_allclose(cov, [[3.0, -1.5], [-1.5, 0.75]])


def test_regularizing_a_degenerate_cloud_stays_on_its_line() -> None:
    """Particles on a line have a singular covariance (no Cholesky factor): the kernel must move
    them along the line only."""
    from robcal.estimators.rpf import regularize

    rng = np.random.default_rng(4)
    t = rng.normal(size=500)
    w = np.full(500, 1 / 500)
    flat = np.column_stack([t, np.full(500, 3.0)])  # second coordinate constant
    tilted = np.column_stack([t, 2.0 * t + 1.0])
    for kernel in ("gaussian", "epanechnikov"):
        Y = regularize(flat, w, 0.5, kernel, rng)
        np.testing.assert_allclose(Y[:, 1], 3.0, rtol=0, atol=1e-12)
        assert np.std(Y[:, 0]) > 0.9 * np.std(t)  # they moved along the line
        Y = regularize(tilted, w, 0.5, kernel, rng)
        np.testing.assert_allclose(Y[:, 1], 2.0 * Y[:, 0] + 1.0, atol=1e-6)
        assert not np.allclose(np.sort(Y[:, 0]), np.sort(t))


def test_lm_options_and_result_fields(er20: Robot) -> None:
    from robcal.estimators import levenberg_marquardt, linearized_step

    problem = _problem(er20)
    plain = levenberg_marquardt(problem)
    assert plain.method == "lm" and plain.converged
    assert isinstance(plain.message, str) and plain.message not in ("", "None")
    assert 0.0 < plain.wall_s < 60.0
    # Started at its own solution it needs fewer evaluations than from the reference.
    again = levenberg_marquardt(problem, x0=plain.delta)
    assert again.iterations < plain.iterations
    np.testing.assert_allclose(again.delta, plain.delta, atol=1e-9)
    robust = levenberg_marquardt(problem, loss="cauchy")
    assert robust.method == "lm_robust"
    same = levenberg_marquardt(problem, loss="cauchy", f_scale=1.0)  # the documented default
    np.testing.assert_array_equal(robust.delta, same.delta)
    wider = levenberg_marquardt(problem, loss="cauchy", f_scale=0.01)
    assert not np.array_equal(wider.delta, robust.delta)
    ls = linearized_step(problem)
    assert ls.method == "ls" and ls.message == "one linearized step"
    assert 0.0 < ls.wall_s < 60.0


def test_covariance_is_infinite_for_a_rank_deficient_jacobian() -> None:
    J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0, 2.0], [2.0, -1.0, 1.0]])
    assert np.all(np.isinf(least_squares_covariance(J, np.ones(4))))  # column 3 = 1 + 2


def test_the_seeds_filter_settings_are_the_defaults() -> None:
    import inspect

    from robcal.estimators.rpf import particle_filter

    pf = inspect.signature(particle_filter).parameters
    assert pf["bandwidth"].default == 0.42 and pf["kernel"].default == "gaussian"
    assert pf["max_iterations"].default == 10_000 and pf["objective_tol"].default == 1e-6
    assert pf["resample_threshold"].default == pytest.approx(1 / 3)
    assert pf["shrink"].default is False and pf["move"].default is False
    r = inspect.signature(rpf).parameters
    assert r["n_particles"].default == 2000 and r["bandwidth"].default == 0.42
    assert r["max_iterations"].default == 10_000 and r["objective_tol"].default == 1e-6
    e = inspect.signature(ekf).parameters
    assert e["p0"].default == 1e-4 and e["q"].default == 1e-4
    assert e["max_iterations"].default == 10_000 and e["objective_tol"].default == 1e-6


def test_particle_filter_option_checks_and_result() -> None:
    from robcal.estimators.rpf import particle_filter

    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 2))

    def flat(k, P):  # type: ignore[no-untyped-def]
        return np.zeros(P.shape[0])

    message = r"^move needs a log_prior and a symmetric kernel step \(shrink=False\)$"
    with pytest.raises(InputError, match=message):
        particle_filter(flat, 2, X, rng, move=True)
    with pytest.raises(InputError, match=message):
        particle_filter(flat, 2, X, rng, move=True, shrink=True, log_prior=lambda P: P[:, 0] * 0)
    with pytest.raises(InputError, match=r"^unknown kernel 'box'; use one of \('gaussian', "):
        particle_filter(flat, 2, X, rng, kernel="box")
    with pytest.raises(InputError, match=r"^every particle has zero likelihood at measurement 1: "
                                         r"the prior does not cover the data$"):  # fmt: skip
        particle_filter(lambda k, P: np.full(P.shape[0], -np.inf if k == 1 else 0.0), 2, X, rng)
    out = particle_filter(flat, 2, X, rng, max_iterations=6, objective=lambda m: 1.0)
    assert out.converged is False and out.iterations == 6 and out.resamples == 0
    assert out.history.dtype == np.float64 and out.history.tolist() == [1.0, 1.0, 1.0]
    done = particle_filter(flat, 2, X, rng, max_iterations=6, objective=lambda m: 0.5,
                           objective_tol=0.75)  # fmt: skip
    assert done.converged is True and done.iterations == 2
