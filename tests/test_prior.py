"""The tolerance prior as a problem: whitened readings plus one row per toleranced free parameter,
its Jacobian, batched rows in any order, the raw views, ``with_free``, and the Laplace
posterior covariance."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_jacobian_matches, perturbed, random_q
from robcal.estimators import METHODS
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import map_fit, maximum_a_posteriori
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.parameters import ParameterSpace, with_tolerances
from robcal.problems import CalibrationProblem, CombinedProblem, Problem
from robcal.problems.prior import PriorProblem, posterior_covariance
from robcal.robot import Robot

DEG = np.pi / 180.0
ANCHOR = (1500.0, 900.0, 350.0)
#: Toleranced by default (alpha, a, theta, d, beta), free (tool, anchor), and one of each again.
FREE = ("alpha[1]", "a[2]", "tool.z", "theta[3]", "anchor.x", "d[4]", "beta[2]", "anchor.z")
N_POSES = 15


def _problem(er20: Robot, free: tuple[str, ...] = FREE) -> Problem:
    rng = np.random.default_rng(11)
    q = random_q(er20, rng, N_POSES)
    truth = perturbed(er20, rng)
    measured = PointDistance(ANCHOR).predict(tool_points(truth, q)) + rng.normal(0, 0.01, N_POSES)
    return Problem(er20, PointDistance(ANCHOR), q, measured, free)


def _weighted(er20: Robot) -> CombinedProblem:
    """A sigma-weighted problem (its residuals are readings over 0.02 mm)."""
    return CombinedProblem((_problem(er20),), (0.02,), FREE)


def _toleranced_rows(problem: CalibrationProblem) -> list[int]:
    """Positions in ``delta`` of the free parameters whose record states a tolerance."""
    tol = {r.name: r.tolerance for r in problem.space.records}  # type: ignore[attr-defined]
    return [k for k, name in enumerate(problem.free) if tol[name] is not None]


def test_it_is_a_calibration_problem(er20: Robot) -> None:
    """The runtime protocol check passes, so every estimator accepts it."""
    assert isinstance(PriorProblem(_problem(er20), 0.01), CalibrationProblem)


def test_residuals_are_whitened_readings_then_one_row_per_toleranced_free_parameter(
    er20: Robot,
) -> None:
    """Readings over noise, then delta / (factor * tolerance) for the toleranced free ones only."""
    inner = _problem(er20)
    prior = PriorProblem(inner, noise=0.02, factor=2.5)
    rows = _toleranced_rows(inner)
    assert [inner.free[k] for k in rows] == ["alpha[1]", "a[2]", "theta[3]", "d[4]", "beta[2]"]
    assert list(prior.prior_rows) == rows
    delta = np.random.default_rng(1).normal(0, 1e-3, inner.n_free)
    tol = np.array([inner.space.record(inner.free[k]).tolerance for k in rows], dtype=float)
    expected = np.concatenate([inner.residuals(delta) / 0.02, delta[rows] / (2.5 * tol)])
    np.testing.assert_allclose(prior.residuals(delta), expected, rtol=1e-14, atol=0)
    assert prior.n_readings == inner.n_measurements == N_POSES
    assert prior.n_measurements == N_POSES + len(rows)
    np.testing.assert_array_equal(prior.reading_sigma, np.ones(prior.n_measurements))
    assert prior.noise_variance == 1.0
    assert prior.characteristic_length == inner.characteristic_length


def test_a_stated_tolerance_on_a_free_block_adds_a_row_and_free_removes_one(er20: Robot) -> None:
    """Rows follow the records' tolerances, not the blocks: an anchor with one gets a row."""
    inner = _problem(er20)
    stated = [("anchor.x", 5.0), ("d[4]", None)]
    inner.space = ParameterSpace(with_tolerances(inner.space.records, stated), inner.free)
    prior = PriorProblem(inner, noise=0.01)
    names = [inner.free[k] for k in prior.prior_rows]
    assert names == ["alpha[1]", "a[2]", "theta[3]", "anchor.x", "beta[2]"]
    delta = np.zeros(inner.n_free)
    delta[inner.free.index("anchor.x")] = 2.0
    assert prior.residuals(delta)[N_POSES + 3] == pytest.approx(2.0 / 5.0, rel=1e-15)


def test_with_only_untoleranced_free_parameters_there_are_no_prior_rows(er20: Robot) -> None:
    """Anchors and the tool free: the problem is the whitened readings alone."""
    inner = _problem(er20, ("anchor.x", "anchor.y", "tool.z"))
    prior = PriorProblem(inner, noise=0.05)
    assert prior.prior_rows.size == 0 and prior.n_measurements == N_POSES
    delta = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(prior.residuals(delta), inner.residuals(delta) / 0.05, rtol=1e-14)
    np.testing.assert_allclose(prior.jacobian(delta), inner.jacobian(delta) / 0.05, rtol=1e-14)


@pytest.mark.parametrize("weighted", [False, True], ids=["mm", "weighted"])
def test_jacobian_matches_central_differences(er20: Robot, weighted: bool) -> None:
    """Analytic Jacobian (readings and prior rows) against central differences."""
    inner = _weighted(er20) if weighted else _problem(er20)
    prior = PriorProblem(inner, noise=0.7 if weighted else 0.01, factor=0.5)
    assert_jacobian_matches(prior, np.random.default_rng(2))
    delta = np.random.default_rng(3).normal(0, 1e-4, prior.n_free)
    r, J = prior.residuals_and_jacobian(delta)
    np.testing.assert_array_equal(r, prior.residuals(delta))
    np.testing.assert_array_equal(J, prior.jacobian(delta))
    # The prior block of the Jacobian is diagonal in the toleranced columns.
    P = J[N_POSES:]
    expected = np.zeros_like(P)
    expected[np.arange(P.shape[0]), prior.prior_rows] = 1.0 / (
        0.5 * inner.space.tolerances()[prior.prior_rows]
    )
    np.testing.assert_allclose(P, expected, rtol=1e-15)


@pytest.mark.parametrize("weighted", [False, True], ids=["mm", "weighted"])
def test_batched_rows_equal_single_residuals_in_any_order(er20: Robot, weighted: bool) -> None:
    """residuals_many(D)(rows) is residuals(d) per row of D, for every row subset and order."""
    inner = _weighted(er20) if weighted else _problem(er20)
    prior = PriorProblem(inner, noise=0.03, factor=1.5)
    rng = np.random.default_rng(4)
    D = rng.normal(0, 1e-3, (5, prior.n_free))
    stacked = np.stack([prior.residuals(d) for d in D])
    rows_of = prior.residuals_many(D)
    m, n = N_POSES, prior.n_measurements
    np.testing.assert_allclose(rows_of(), stacked, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(rows_of(np.arange(n)), stacked, rtol=1e-11, atol=1e-12)
    subsets = [
        [m + 2, 0, m, 7, m + 4, 3],  # mixed, out of order
        [n - 1, m],  # prior rows only, descending
        [9, 2, 2],  # readings only, one repeated
        rng.permutation(n),
        [m + 1],
    ]
    for rows in subsets:
        got = rows_of(np.asarray(rows))
        assert got.shape == (5, len(rows))
        np.testing.assert_allclose(got, stacked[:, rows], rtol=1e-11, atol=1e-12, err_msg=rows)
    # One set of errors as a plain vector is one row of sets.
    np.testing.assert_allclose(prior.residuals_many(D[0])(), stacked[:1], rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("weighted", [False, True], ids=["mm", "weighted"])
def test_raw_residuals_are_the_stacked_rows_of_a_full_vector(er20: Robot, weighted: bool) -> None:
    """raw_residuals(full(d)) and raw_residuals_many agree with residuals and the Jacobian."""
    inner = _weighted(er20) if weighted else _problem(er20)
    prior = PriorProblem(inner, noise=0.04, factor=2.0)
    rng = np.random.default_rng(5)
    D = rng.normal(0, 1e-3, (3, prior.n_free))
    for d in D:
        rows, J = prior.raw_residuals(prior.full(d), True)
        np.testing.assert_allclose(rows, prior.residuals(d), rtol=1e-12, atol=1e-12)
        assert J is not None and J.shape == (prior.n_measurements, len(prior.names))
        np.testing.assert_allclose(J[:, prior.free_index], prior.jacobian(d), rtol=1e-12)
        # Fixed parameters have no prior row: their columns are zero below the readings.
        fixed = np.setdiff1d(np.arange(len(prior.names)), prior.free_index)
        np.testing.assert_array_equal(J[N_POSES:, fixed], 0.0)
        alone, none = prior.raw_residuals(prior.full(d), False)
        assert none is None
        np.testing.assert_array_equal(alone, rows)
    X = prior.space.full_many(D)
    rows = np.array([N_POSES + 1, 4, 0, N_POSES])
    np.testing.assert_allclose(
        prior.raw_residuals_many(X)(rows),
        np.stack([prior.raw_residuals(x, False)[0][rows] for x in X]),
        rtol=1e-11,
        atol=1e-12,
    )


def test_raw_residuals_many_sees_a_change_of_a_fixed_parameter(er20: Robot) -> None:
    """A full vector that moves a parameter outside the free set: batched = single."""
    prior = PriorProblem(_problem(er20), noise=0.01)
    x = prior.full(np.full(prior.n_free, 1e-4))
    x[prior.names.index("d[6]")] += 0.5  # not free
    single = prior.raw_residuals(x, False)[0]
    assert abs(single[0] - prior.residuals(np.full(prior.n_free, 1e-4))[0]) > 1.0
    np.testing.assert_allclose(prior.raw_residuals_many(x[None])(), single[None], rtol=1e-11)


def test_with_free_keeps_noise_and_factor_and_recomputes_the_prior_rows(er20: Robot) -> None:
    """Another free set: the same whitening and factor, rows for the new toleranced set."""
    prior = PriorProblem(_problem(er20), noise=0.02, factor=3.0)
    other = prior.with_free(("anchor.y", "d[2]", "tool.x", "alpha[3]"))
    assert isinstance(other, PriorProblem)
    assert other.noise == 0.02 and other.factor == 3.0
    assert other.free == ("anchor.y", "d[2]", "tool.x", "alpha[3]")
    assert list(other.prior_rows) == [1, 3]
    assert prior.free == FREE  # the original is untouched
    d = np.array([0.1, 0.4, -0.2, 1e-3])
    fresh = PriorProblem(_problem(er20, other.free), noise=0.02, factor=3.0)
    np.testing.assert_allclose(other.residuals(d), fresh.residuals(d), rtol=1e-14)


def test_split_is_the_inner_problems(er20: Robot) -> None:
    """The robot and the instrument of a full vector come from the wrapped problem."""
    inner = _problem(er20)
    prior = PriorProblem(inner, noise=0.01)
    x = prior.full(np.full(prior.n_free, 1e-3))
    robot, model = prior.split(x)
    robot_in, model_in = inner.split(x)
    np.testing.assert_array_equal(robot.to_vector(), robot_in.to_vector())
    assert model == model_in


@pytest.mark.parametrize(("noise", "factor"), [(0.0, 1.0), (-0.01, 1.0), (0.01, 0.0),
                                               (0.01, -2.0), (float("nan"), 1.0)])  # fmt: skip
def test_non_positive_noise_or_factor_is_refused(er20: Robot, noise: float, factor: float) -> None:
    """Zero, negative and NaN noise levels and factors are refused."""
    with pytest.raises(ValueError, match="must be positive"):
        PriorProblem(_problem(er20), noise, factor)


def test_posterior_covariance_is_the_inverse_normal_matrix() -> None:
    """Full-rank J: (J^T J)^-1, symmetric."""
    rng = np.random.default_rng(7)
    J = rng.normal(size=(12, 5)) * np.array([1.0, 10.0, 0.1, 3.0, 1e3])
    cov = posterior_covariance(J)
    np.testing.assert_allclose(cov, np.linalg.inv(J.T @ J), rtol=1e-9)
    np.testing.assert_allclose(cov @ (J.T @ J), np.eye(5), atol=1e-9)
    # As many rows as columns is enough (a prior row per parameter can make it square).
    Jsq = J[:5]
    np.testing.assert_allclose(posterior_covariance(Jsq), np.linalg.inv(Jsq.T @ Jsq), rtol=1e-7)


def test_posterior_covariance_is_infinite_when_rank_deficient() -> None:
    """A repeated column or fewer rows than columns: nothing bounds a direction, inf."""
    rng = np.random.default_rng(8)
    J = rng.normal(size=(10, 4))
    J[:, 3] = 2.0 * J[:, 1]
    assert np.all(np.isinf(posterior_covariance(J)))
    assert np.all(np.isinf(posterior_covariance(rng.normal(size=(3, 4)))))
    J[:, 3] = 2.0 * J[:, 1] + 1e-6 * rng.normal(size=10)  # nearly, but not, deficient
    assert np.all(np.isfinite(posterior_covariance(J)))


# --- maximum a posteriori ----------------------------------------------------------------------
#: Small known errors of the true robot (internal units) and the anchor's true offset (mm).
ERRORS = {
    "alpha[1]": 0.05 * DEG,
    "a[2]": 0.8,
    "theta[2]": -0.04 * DEG,
    "alpha[3]": 0.03 * DEG,
    "a[3]": -0.5,
    "d[4]": 0.6,
    "theta[5]": 0.05 * DEG,
}
ANCHOR_SHIFT = np.array([2.0, -1.5, 1.0])
MAP_FREE = (*ERRORS, "anchor.x", "anchor.y", "anchor.z")
SIGMA = 0.01  # PointDistance's stated sigma (mm)


def _campaign(
    er20: Robot, noise: float = 0.5 * SIGMA, unmodelled: float = 0.0, scale: float = 1.0
) -> Problem:
    """Draw-wire readings of a robot with ``scale`` times ERRORS and ANCHOR_SHIFT, Gaussian noise
    of ``noise`` mm and, optionally, an unmodelled ``unmodelled * sin(5 q3)`` mm per reading."""
    n = 60
    rng = np.random.default_rng(21)
    q = random_q(er20, rng, n)
    v = er20.to_vector().copy()
    names = er20.parameter_names()
    for name, e in ERRORS.items():
        v[names.index(name)] += scale * e
    truth = er20.with_vector(v)
    anchor = tuple(np.array(ANCHOR) + scale * ANCHOR_SHIFT)
    measured = PointDistance(anchor).predict(tool_points(truth, q))  # type: ignore[arg-type]
    measured = measured + rng.normal(0, noise, n) + unmodelled * np.sin(5 * q[:, 2])
    return Problem(er20, PointDistance(ANCHOR), q, measured, MAP_FREE)


def _retoleranced(problem: Problem, stated: list[tuple[str, float | None]]) -> Problem:
    problem.space = ParameterSpace(with_tolerances(problem.space.records, stated), problem.free)
    return problem


def _linear_posterior(
    problem: Problem, s: float, scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian posterior mean and covariance of the model linearized at the reference, every
    tolerance times ``scale``."""
    tol = problem.space.tolerances() * scale
    P = np.diag(np.where(np.isfinite(tol), 1.0 / tol**2, 0.0))
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    precision = J0.T @ J0 / s**2 + P
    return np.asarray(-np.linalg.solve(precision, J0.T @ r0 / s**2)), np.linalg.inv(precision)


def _linear_posterior_mean(problem: Problem, s: float, scale: float = 1.0) -> np.ndarray:
    return _linear_posterior(problem, s, scale)[0]


def test_map_with_huge_tolerances_is_plain_least_squares(er20: Robot) -> None:
    """Tolerances of 1e9 mm and rad: the prior weighs nothing and MAP = LM."""
    problem = _retoleranced(_campaign(er20), [("length", 1e9), ("angle", 1e9)])
    assert np.all(problem.space.tolerances() == 1e9)  # the anchors too: every row a prior row
    est, noise = maximum_a_posteriori(problem, None, np.random.default_rng(0))
    lm = levenberg_marquardt(problem)
    std = np.sqrt(np.diag(lm.covariance))
    assert np.max(np.abs(est.delta - lm.delta) / std) < 1e-7
    np.testing.assert_allclose(est.residuals, problem.residuals(est.delta), rtol=1e-14)
    assert noise == SIGMA  # the fit reaches the noise floor (the noise is below the stated)
    assert est.names == problem.free and est.converged


def test_map_with_tiny_tolerances_holds_the_robot_and_fits_the_anchor(er20: Robot) -> None:
    """Robot tolerances of 1e-9: its errors stay at 0; the free anchor fits as if alone."""
    stated = [("length", 1e-9), ("angle", 1e-9), ("anchor", None)]
    problem = _retoleranced(_campaign(er20), stated)
    est, noise = maximum_a_posteriori(problem, None, np.random.default_rng(0))
    robot = [k for k, name in enumerate(problem.free) if not name.startswith("anchor")]
    assert np.max(np.abs(est.delta[robot])) < 1e-8
    anchors = ("anchor.x", "anchor.y", "anchor.z")
    alone = levenberg_marquardt(problem.with_free(anchors))
    np.testing.assert_allclose(est.delta[7:], alone.delta, rtol=0, atol=1e-8)
    assert np.max(np.abs(alone.delta)) > 0.5  # the anchor moved: it did fit something
    # The robot's errors unexplained, the readings do not fit: the noise level rises.
    assert noise > 5 * SIGMA
    # With the default tolerances the robot errors are identified instead.
    free, _ = maximum_a_posteriori(_campaign(er20), None, np.random.default_rng(0))
    assert abs(free.delta[MAP_FREE.index("a[2]")] - ERRORS["a[2]"]) < 0.05


def test_map_is_the_linear_gaussian_posterior(er20: Robot) -> None:
    """Small errors, known noise: the estimate is the Gaussian posterior mean under the
    tolerances times the evidence's scale, the covariance the posterior under the stated ones."""
    problem = _campaign(er20, scale=0.1)  # errors small enough for the model to be linear
    fit = map_fit(problem, None, np.random.default_rng(0))
    est, s = fit.estimate, fit.noise
    tol = problem.space.tolerances()
    prior_precision = np.diag(np.where(np.isfinite(tol), 1.0 / tol**2, 0.0))
    J = problem.jacobian(est.delta)
    expected = np.linalg.inv(J.T @ J / s**2 + prior_precision)
    np.testing.assert_allclose(est.covariance, expected, rtol=1e-8)
    # A robot built ten times better than ERRORS: the evidence narrows the tolerances to about
    # the size of its errors (RMS in tolerances over the free parameters that have one).
    rows = np.isfinite(tol)
    true = np.array([0.1 * ERRORS.get(n, 0.0) for n in problem.free])[rows] / tol[rows]
    assert 0.5 < fit.scale / np.sqrt(np.mean(true**2)) < 1.5, (fit.scale, true)
    # Linearized at the reference: the posterior mean of delta at that scale, to a few
    # hundredths of its std.
    mean, cov = _linear_posterior(problem, s, fit.scale)
    assert np.max(np.abs(est.delta - mean) / np.sqrt(np.diag(cov))) < 0.05
    # The prior shrinks toward the reference: never further than the plain fit, per parameter
    # in the prior's metric.
    lm = levenberg_marquardt(problem)
    assert np.sum((est.delta[rows] / tol[rows]) ** 2) < np.sum((lm.delta[rows] / tol[rows]) ** 2)


def test_the_factor_scales_every_tolerance(er20: Robot) -> None:
    """factor=4 is the same fit as every stated tolerance multiplied by 4."""
    problem = _campaign(er20)
    wide = [(r.name, 4 * r.tolerance) for r in problem.space.records if r.tolerance is not None]
    by_factor, n1 = maximum_a_posteriori(problem, None, np.random.default_rng(0), factor=4.0)
    by_file, n2 = maximum_a_posteriori(
        _retoleranced(_campaign(er20), wide), None, np.random.default_rng(0)
    )
    np.testing.assert_allclose(by_factor.delta, by_file.delta, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(by_factor.covariance, by_file.covariance, rtol=1e-7)
    assert n1 == n2


def test_the_noise_level_is_the_stated_sigma_at_the_noise_floor(er20: Robot) -> None:
    """Readings whose noise is below the stated sigma: the level is exactly the stated one."""
    problem = _campaign(er20, noise=0.5 * SIGMA)
    est, noise = maximum_a_posteriori(problem, None, np.random.default_rng(0))
    assert noise == SIGMA == np.sqrt(problem.noise_variance)
    m, n = problem.n_measurements, problem.n_free
    assert np.sqrt(np.sum(est.residuals**2) / (m - n)) < SIGMA


def test_the_noise_level_rises_to_the_residual_rms_of_an_unmodelled_error(er20: Robot) -> None:
    """0.5 mm * sin(5 q3) on the readings: the level is the corrected residual RMS, not sigma."""
    problem = _campaign(er20, unmodelled=0.5)
    est, noise = maximum_a_posteriori(problem, None, np.random.default_rng(0))
    m, n = problem.n_measurements, problem.n_free
    rms = float(np.sqrt(np.sum(est.residuals**2) / (m - n)))
    assert noise == pytest.approx(rms, rel=1e-12)
    assert 0.1 < noise < 0.5  # of the order of the unmodelled error, far above 0.01 mm
    # The posterior is as wide as that level says: inflated from the stated-sigma one.
    tight = posterior_covariance(PriorProblem(problem, SIGMA).jacobian(est.delta))
    assert np.all(np.diag(est.covariance) > np.diag(tight))
    assert est.iterations > 0


@pytest.mark.parametrize("method", ["ls", "ekf"])
def test_an_estimator_runs_on_the_whitened_problem(er20: Robot, method: str) -> None:
    """The estimator runs once on PriorProblem(problem, noise), on the stated tolerances (the
    evidence's scale is the default LM's); residuals in mm of the readings; the Laplace
    covariance at its estimate."""
    problem = _campaign(er20)
    lm_fit = map_fit(problem, None, np.random.default_rng(0))
    lm_noise, scale = lm_fit.noise, lm_fit.scale
    seen: list[PriorProblem] = []

    def spy(p: PriorProblem, rng: np.random.Generator):  # type: ignore[no-untyped-def]
        seen.append(p)
        return METHODS[method](p, rng)

    est, noise = maximum_a_posteriori(problem, spy, np.random.default_rng(0))
    assert est.method == method and noise == lm_noise
    (wrapped,) = seen
    assert isinstance(wrapped, PriorProblem) and wrapped.noise == noise and wrapped.inner is problem
    assert wrapped.factor == 1.0 and scale < 1.0
    direct = METHODS[method](PriorProblem(problem, noise), np.random.default_rng(0))
    np.testing.assert_allclose(est.delta, direct.delta, rtol=1e-12, atol=0)
    assert est.residuals.shape == (problem.n_measurements,)  # readings only, no prior rows
    np.testing.assert_allclose(est.residuals, problem.residuals(est.delta), rtol=1e-14)
    assert est.rms_residual < 3 * SIGMA  # mm, not whitened units (those would be ~1)
    stated = PriorProblem(problem, noise)
    np.testing.assert_allclose(
        est.covariance, posterior_covariance(stated.jacobian(est.delta)), rtol=1e-12
    )
    # The noise pass (the readings at the noise floor: one), then its own.
    passes = levenberg_marquardt(stated, x0=np.zeros(problem.n_free), with_covariance=False)
    assert est.iterations == passes.iterations + direct.iterations
    if method == "ls":  # one linear step on the whitened rows: the linear posterior mean
        mean = _linear_posterior_mean(problem, noise)
        np.testing.assert_allclose(est.delta, mean, rtol=1e-7, atol=1e-12)
