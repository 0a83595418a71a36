"""Pair distances (ballbar, ISO 9283) and several weighted measurement sets in one problem."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_jacobian_matches, random_q
from robcal.errors import InputError
from robcal.estimators import METHODS, levenberg_marquardt
from robcal.identifiability import analyze
from robcal.kinematics import tool_points
from robcal.measurements import DistanceStations, PointDistance, Position
from robcal.measurements.pair_distance import PairDistance, consecutive_pairs
from robcal.problems import CombinedProblem, PairProblem, Problem
from robcal.robot import Robot, mdh_names
from robcal.simulation import SEED_ERRORS


def _fd_check(problem, rng) -> None:  # type: ignore[no-untyped-def]
    assert_jacobian_matches(problem, rng)
    D = rng.normal(0, 1e-4, (3, problem.n_free))
    rows = np.array([0, 3, problem.n_measurements - 1])
    many = problem.residuals_many(D)
    np.testing.assert_allclose(many(rows), [problem.residuals(d)[rows] for d in D], atol=1e-9)


def _pairs(er20: Robot, rng: np.random.Generator, n: int = 120, noise: float = 0.005):  # type: ignore[no-untyped-def]
    true = er20.with_errors(SEED_ERRORS)
    q = random_q(er20, rng, n)
    pairs = consecutive_pairs(n)
    measured = PairDistance().predict(tool_points(true, q), pairs) + rng.normal(0, noise, n - 1)
    free = (*mdh_names(6), *PairDistance.parameter_names())
    return PairProblem(er20, PairDistance(), q, pairs, measured, free), true


def test_pair_problem_derivatives(er20: Robot, rng: np.random.Generator) -> None:
    problem, _ = _pairs(er20, rng)
    _fd_check(problem, rng)


def test_pair_distances_calibrate_the_robot(er20: Robot, rng: np.random.Generator) -> None:
    problem, true = _pairs(er20, rng)
    report = analyze(problem)
    # No instrument to absorb joint 1: pair distances are blind to the base frame outright.
    assert {"alpha[0]", "a[0]", "theta[1]", "d[1]"} <= {e.name for e in report.eliminated}
    chosen = problem.with_free(report.chosen)
    est = levenberg_marquardt(chosen)
    robot, _ = chosen.split(est.full)
    q = random_q(er20, np.random.default_rng(8), 300)
    ij = consecutive_pairs(300)
    err = PairDistance().predict(tool_points(robot, q), ij) - PairDistance().predict(
        tool_points(true, q), ij
    )
    before = PairDistance().predict(tool_points(er20, q), ij) - PairDistance().predict(
        tool_points(true, q), ij
    )
    assert np.sqrt(np.mean(err**2)) < 0.01 < 0.2 < np.sqrt(np.mean(before**2))


def _combined(er20: Robot, rng: np.random.Generator) -> tuple[CombinedProblem, Robot]:
    true = er20.with_errors(SEED_ERRORS).with_tool([0.0, 0.0, 50.0])
    nominal = er20.with_tool([0.0, 0.0, 50.0])
    # Three draw-wire stations...
    stations = DistanceStations(
        (PointDistance((1600.0, 900.0, 300.0)), PointDistance((-400.0, 1700.0, 250.0)),
         PointDistance((900.0, -1500.0, 600.0))),
        ("A", "B", "C"),
    )  # fmt: skip
    q1 = random_q(er20, rng, 90)
    st = np.arange(90) % 3
    d = stations.predict(tool_points(true, q1), st) + rng.normal(0, 0.01, 90)
    guess = DistanceStations(tuple(PointDistance(tuple(np.add(s.anchor, 2.0))) for s in
                                   stations.sensors), ("A", "B", "C"))  # fmt: skip
    wires = Problem(nominal, guess, q1, d, tuple(mdh_names(6)), st)
    # ...plus a few laser-tracker points, more precise...
    tracker = Position((100.0, -2000.0, 0.0, 0.0, 0.0, 0.5))
    q2 = random_q(er20, rng, 12)
    m = tracker.predict(tool_points(true, q2)) + rng.normal(0, 0.003, 36)
    points = Problem(nominal, Position((101.0, -1999.0, 1.0, 0.001, 0.0, 0.5)), q2, m,
                     tuple(mdh_names(6)))  # fmt: skip
    # ...and a ballbar between consecutive poses.
    q3 = random_q(er20, rng, 30)
    pairs = consecutive_pairs(30)
    lengths = PairDistance().predict(tool_points(true, q3), pairs) + rng.normal(0, 0.002, 29)
    bar = PairProblem(nominal, PairDistance(), q3, pairs, lengths, tuple(mdh_names(6)))
    names = [*mdh_names(6), "tool.x", "tool.y", "tool.z", *guess.parameter_names()[:0]]
    names += [n for n in guess.parameter_names() if n.startswith("anchor")]
    names += Position.parameter_names()
    return CombinedProblem((wires, points, bar), (0.01, 0.003, 0.002), tuple(names)), true


def test_combined_problem_derivatives(er20: Robot, rng: np.random.Generator) -> None:
    problem, _ = _combined(er20, rng)
    assert problem.n_measurements == 90 + 36 + 29
    _fd_check(problem, rng)


def test_combined_problem_calibrates_and_weights(er20: Robot, rng: np.random.Generator) -> None:
    problem, true = _combined(er20, rng)
    report = analyze(problem)
    chosen = problem.with_free(report.chosen)
    est = levenberg_marquardt(chosen)
    # Residuals are in units of each part's sigma: about 1 for a model that fits.
    assert 0.7 < est.rms_residual < 1.3
    robot = chosen.parts[0].split(chosen.split_part(est.full, 0))[0]
    q = random_q(er20, np.random.default_rng(4), 200)
    ij = consecutive_pairs(200)
    gap = PairDistance().predict(tool_points(robot, q), ij) - PairDistance().predict(
        tool_points(true, q), ij
    )
    assert np.sqrt(np.mean(gap**2)) < 0.01


@pytest.mark.parametrize("name", ["ekf", "lm_robust", "ls", "lm"])
def test_estimators_run_unchanged_on_combined_problems(name: str, er20: Robot) -> None:
    problem, _ = _combined(er20, np.random.default_rng(6))
    chosen = problem.with_free(analyze(problem).chosen)
    start = float(np.sqrt(np.mean(chosen.residuals(np.zeros(chosen.n_free)) ** 2)))
    est = METHODS[name](chosen, np.random.default_rng(1))
    assert est.residuals.shape == (155,)
    assert est.rms_residual < 0.1 * start


@pytest.mark.slow
def test_the_hybrid_runs_on_combined_problems(er20: Robot) -> None:
    """The hybrid runs unchanged on a combined problem and improves on the start. (Its RPF,
    started from the EKF's covariance, meets readings of 0.002 mm: the first update can leave one
    particle with all the weight and the cloud then never spreads again, so no claim is made
    here on how it compares with the EKF alone.)"""
    problem, _ = _combined(er20, np.random.default_rng(6))
    chosen = problem.with_free(analyze(problem).chosen)
    start = float(np.sqrt(np.mean(chosen.residuals(np.zeros(chosen.n_free)) ** 2)))
    hybrid = METHODS["ekf+rpf"](chosen, np.random.default_rng(1))
    assert hybrid.residuals.shape == (155,) and np.all(np.isfinite(hybrid.delta))
    assert [s for s, _ in hybrid.stages] == ["ekf", "rpf"]
    np.testing.assert_allclose(hybrid.residuals, chosen.residuals(hybrid.delta), atol=1e-9)
    assert hybrid.rms_residual < start


def test_parts_must_not_share_instrument_names(er20: Robot, rng: np.random.Generator) -> None:
    q = random_q(er20, rng, 10)
    m = PointDistance((1000.0, 0.0, 0.0))
    a = Problem(er20, m, q, m.predict(tool_points(er20, q)), ("d[2]",))
    with pytest.raises(InputError, match="both have parameters"):
        CombinedProblem((a, a), (0.01, 0.01), ("d[2]",))
    with pytest.raises(InputError, match="sigma must be positive"):
        CombinedProblem((a,), (0.0,), ("d[2]",))
