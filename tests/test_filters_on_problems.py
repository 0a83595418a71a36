"""Every estimator on the seed's problem: shapes, stages, the seed's targets, robustness."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.estimators import METHODS, Estimate, rpf
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance, fit_anchor
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_SUBSET, matched_noise, seed_scenario, simulate
from robcal.study import SEED_TABLE3, run_seed_study


@pytest.fixture(scope="module")
def problem() -> Problem:
    robot = load_robot("er20_c10")
    data = simulate(seed_scenario(robot), np.random.default_rng(0))
    q, m = data.q[data.identify], data.measured[data.identify]
    return Problem(robot, PointDistance(tuple(fit_anchor(tool_points(robot, q), m))), q, m,
                   SEED_SUBSET)  # fmt: skip


@pytest.fixture(scope="module")
def estimates() -> dict[str, Estimate]:
    """Each estimator's estimate on ``problem``, computed once when a test first asks for it
    (the RPF and the hybrid run the paper's 10,000 iterations)."""
    return {}


def _estimate(name: str, problem: Problem, estimates: dict[str, Estimate]) -> Estimate:
    if name not in estimates:
        estimates[name] = METHODS[name](problem, np.random.default_rng(1))
    return estimates[name]


_LONG = {"rpf", "ekf+rpf"}  # the paper's 2000 particles and 10,000 iterations


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.long) if n in _LONG else n for n in sorted(METHODS)]
)
def test_every_estimator_returns_a_full_estimate(
    name: str, problem: Problem, estimates: dict[str, Estimate]
) -> None:
    est = _estimate(name, problem, estimates)
    assert isinstance(est, Estimate) and est.method == name
    assert est.delta.shape == (19,) and est.covariance.shape == (19, 19)
    assert est.residuals.shape == (50,) and est.wall_s > 0
    # The full vector, by name: the reference values plus delta on the free names only.
    x_ref = np.concatenate([problem.robot.to_vector(), problem.model.to_vector()])
    names = problem.robot.parameter_names() + problem.model.parameter_names()
    expected = x_ref.copy()
    for name, d in zip(est.names, est.delta, strict=True):
        expected[names.index(name)] += d
    np.testing.assert_allclose(est.full, expected, rtol=0, atol=1e-12)
    # The residuals of that model, from the distance formula.
    k = problem.robot.n_parameters
    robot = problem.robot.with_vector(est.full[:k])
    anchor, offset, scale = est.full[k : k + 3], est.full[k + 3], est.full[k + 4]
    dist = np.linalg.norm(tool_points(robot, problem.q) - anchor, axis=1)
    np.testing.assert_allclose(est.residuals, (1 + scale) * dist + offset - problem.measured,
                               rtol=0, atol=1e-9)  # fmt: skip


@pytest.mark.long
def test_hybrid_records_both_stages(problem: Problem, estimates: dict[str, Estimate]) -> None:
    est = _estimate("ekf+rpf", problem, estimates)
    assert [s for s, _ in est.stages] == ["ekf", "rpf"]
    assert all(t > 0 for _, t in est.stages)
    assert est.wall_s >= sum(t for _, t in est.stages)
    assert est.iterations == 20_000


def test_rpf_is_reproducible_from_its_generator(problem: Problem) -> None:
    kw = dict(max_iterations=100, n_particles=200)
    a = rpf(problem, np.random.default_rng(3), **kw)  # type: ignore[arg-type]
    b = rpf(problem, np.random.default_rng(3), **kw)  # type: ignore[arg-type]
    c = rpf(problem, np.random.default_rng(4), **kw)  # type: ignore[arg-type]
    np.testing.assert_array_equal(a.delta, b.delta)
    assert not np.array_equal(a.delta, c.delta)


@pytest.mark.slow
def test_nonlinear_rpf_agrees_with_linearized(problem: Problem) -> None:
    """Started off the LM solution (by three of LM's standard errors along a random direction,
    with a prior that wide), both models of the RPF move most of the way back to it and reach the
    noise floor, which the start does not."""
    lm = METHODS["lm"](problem, np.random.default_rng(0))
    L = np.linalg.cholesky(lm.covariance)
    start = lm.delta + 3.0 * L @ np.random.default_rng(7).normal(size=problem.n_free)
    off = float(np.linalg.norm(np.linalg.solve(L, start - lm.delta)))  # Mahalanobis distance
    assert np.sqrt(np.mean(problem.residuals(start) ** 2)) > 0.015  # the start misses the bound
    kw = dict(prior_mean=start, prior_cov=9.0 * lm.covariance, max_iterations=300, n_particles=500)
    lin = rpf(problem, np.random.default_rng(5), model="linearized", **kw)  # type: ignore[arg-type]
    non = rpf(problem, np.random.default_rng(5), model="nonlinear", **kw)  # type: ignore[arg-type]
    for est in (lin, non):
        assert est.rms_residual < 0.015
        assert np.linalg.norm(np.linalg.solve(L, est.delta - lm.delta)) < 0.5 * off
    assert abs(lin.rms_residual - non.rms_residual) < 0.003


@pytest.mark.long
def test_hybrid_reaches_the_seeds_own_figures() -> None:
    res = run_seed_study(load_robot("er20_c10"), seed=0, methods=("lm", "ekf+rpf"))
    hybrid = res.methods["ekf+rpf"].validation_measured
    assert hybrid.mean <= SEED_TABLE3["ekf+rpf"]["mean"]
    assert hybrid.rms <= SEED_TABLE3["ekf+rpf"]["rms"]


@pytest.mark.slow
def test_robust_lm_shrugs_off_outliers(er20: Robot) -> None:
    """5% of readings off by +-0.5 mm: plain LM degrades several-fold, robust LM does not."""
    clean, dirty, plain = [], [], []
    for seed in range(6):
        std = 0.02 / np.sqrt(3)
        g = run_seed_study(
            er20, seed=seed, methods=("lm_robust",), noise=matched_noise("gaussian", std), n_fresh=0
        )
        o = run_seed_study(er20, seed=seed, methods=("lm", "lm_robust"),
                           noise=matched_noise("gaussian_outliers", std), n_fresh=0)  # fmt: skip
        clean.append(g.methods["lm_robust"].validation_true.rms)
        dirty.append(o.methods["lm_robust"].validation_true.rms)
        plain.append(o.methods["lm"].validation_true.rms)
    assert np.median(dirty) <= 1.5 * np.median(clean)
    assert np.median(plain) > 2.0 * np.median(dirty)
