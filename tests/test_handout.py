"""The hand-out decision and its causes (robcal.handout) and the effective count of serially
correlated readings (robcal.effective), each against a case whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.assessment import Implausible
from robcal.effective import autocorrelation_time, combined, effective_count
from robcal.handout import (
    TAIL_FACTOR,
    another_robot,
    closest_robot,
    judge,
    latency,
    latency_cause,
    metres_tool,
    tail,
)
from robcal.io import load_robot


def _ar1(n: int, rho: float, rng: np.random.Generator) -> np.ndarray:
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0]
    for t in range(1, n):
        x[t] = rho * x[t - 1] + np.sqrt(1 - rho**2) * e[t]
    return x


def test_white_noise_keeps_every_reading() -> None:
    rng = np.random.default_rng(0)
    kept = [effective_count(rng.standard_normal(500)).n_eff for _ in range(50)]
    # The gate (3 standard errors of the lag-1 correlation) lets almost no white series through.
    assert sum(k == 500 for k in kept) >= 49


def test_an_ar1_series_counts_as_its_variance_inflation() -> None:
    """For AR(1) the variance of the mean is (1 + rho) / (1 - rho) times the white one."""
    rng = np.random.default_rng(1)
    x = _ar1(20_000, 0.9, rng)
    tau, rho1 = autocorrelation_time(x)
    assert rho1 == pytest.approx(0.9, abs=0.01)
    assert tau == pytest.approx(19.0, rel=0.1)
    c = effective_count(x)
    assert c.n == 20_000 and c.n_eff == pytest.approx(20_000 / 19.0, rel=0.1)
    assert c.inflation == pytest.approx(np.sqrt(19.0), rel=0.05)


def test_the_variance_of_a_mean_matches_the_effective_count() -> None:
    """Independent check: the spread of the means of many AR(1) series is that of n_eff
    independent readings."""
    rng = np.random.default_rng(2)
    means, counts = [], []
    for _ in range(400):
        x = _ar1(400, 0.8, rng)
        means.append(x.mean())
        counts.append(effective_count(x).n_eff)
    assert np.var(means) == pytest.approx(1 / np.median(counts), rel=0.25)


def test_several_components_and_parts() -> None:
    rng = np.random.default_rng(3)
    xyz = np.column_stack([_ar1(3000, 0.9, rng) for _ in range(3)])
    c = effective_count(xyz)
    assert c.n == 9000 and c.n_eff == pytest.approx(9000 / 19.0, rel=0.15)
    both = combined([c, effective_count(rng.standard_normal(1000))])
    assert both.n == 10_000 and both.n_eff == pytest.approx(c.n_eff + 1000)


def test_the_map_counts_a_smooth_residual_as_few_readings() -> None:
    """A tracker-free check on the estimator: the same problem, its readings' errors drawn
    white or smooth along the row order, gives a larger noise level when smooth."""
    from robcal.estimators.map import map_fit
    from robcal.measurements import PointDistance
    from robcal.problems import Problem

    robot = load_robot("er20_c10")
    rng = np.random.default_rng(4)
    q = rng.uniform(robot.q_min, robot.q_max, (400, 6))
    truth = robot.with_errors({"a[2]": 0.5, "d[4]": -0.4})  # within the free set
    from robcal.kinematics import tool_points

    anchor = np.array([1500.0, 200.0, 300.0])
    d = np.linalg.norm(tool_points(truth, q) - anchor, axis=1)
    fits = {}
    for name, err in (("white", 0.3 * rng.standard_normal(400)),
                      ("smooth", 0.3 * _ar1(400, 0.95, rng))):  # fmt: skip
        problem = Problem(robot, PointDistance(tuple(anchor), sigma=0.01), q, d + err, ())
        problem = problem.with_free(["a[1]", "a[2]", "d[4]", "anchor.x", "anchor.y", "anchor.z"])
        fits[name] = map_fit(problem, None, np.random.default_rng(0))
    assert fits["white"].effective.n_eff == 400
    assert fits["smooth"].effective.n_eff < 40
    assert fits["smooth"].noise > 2.5 * fits["white"].noise


def test_tail_fails_when_the_worst_errors_grow() -> None:
    base = np.linspace(-0.5, 0.5, 50)
    after = base * 0.3
    assert not tail(after, base, 0.01).fails
    worse = after.copy()
    worse[[3, 17, 40]] = [1.4, -1.37, 1.2]  # a few poses far worse: the RMS may still fall
    t = tail(worse, base, 0.01)
    assert t.fails and t.max_after == pytest.approx(1.4) and t.factor == TAIL_FACTOR
    # At the noise floor a larger maximum by chance is not a failure.
    assert not tail(np.full(10, 0.03), np.full(10, 0.015), 0.01).fails


def test_a_tool_in_metres_is_named_with_the_fix() -> None:
    cause = metres_tool([0.0, 0.0, 0.15])
    assert cause is not None and "rerun with --tool 0,0,150" in cause.sentence
    assert metres_tool([0.0, 0.0, 150.0]) is None
    assert metres_tool([0.0, 0.0, 0.0]) is None


def _moved(names_errors: dict[str, float]) -> list[Implausible]:
    return [Implausible(n, e, 2.0, abs(e) / 2.0, "") for n, e in names_errors.items()]


def test_another_robot_is_named() -> None:
    ur5, ur10 = load_robot("ur5"), load_robot("ur10")
    robots = {n: load_robot(n) for n in ("ur5", "ur10", "er20_c10", "puma560")}
    assert closest_robot(ur5, robots) == ("ur5", 0.0)
    moved = _moved({"a[2]": 187.2, "a[3]": 180.2, "d[2]": -55.0, "d[6]": -6.9})
    cause = another_robot(ur10, ur5, moved, robots)
    assert cause is not None and "is this the right --robot?" in cause.sentence
    assert "built-in ur5" in cause.sentence
    # One link length (a tool length in d[6]) is not another robot.
    assert another_robot(ur10, ur10, _moved({"d[6]": 150.0}), robots) is None


def test_latency_is_detected_from_the_rows_and_not_invented() -> None:
    t = np.linspace(0, 20, 800)
    reading = 1000 + 50 * np.sin(t)
    late = np.concatenate([[reading[0]], reading[:-1]])  # each reading one row late
    residual = reading - late  # predicted (at the joints' time) minus measured
    corr, lag = latency(residual, reading)
    assert corr > 0.99 and lag == pytest.approx(1.0, rel=0.02)
    cause = latency_cause(residual, reading)
    assert cause is not None and "after their joints" in cause.sentence
    noise = np.random.default_rng(5).normal(0, 0.01, 800)
    assert latency_cause(noise, reading) is None


def test_judge_refuses_implausible_or_a_grown_tail() -> None:
    assert judge([], None, [None]).allowed
    h = judge(_moved({"d[6]": 150.0}), None, [metres_tool([0, 0, 0.15])])
    assert not h.allowed and "beyond 3 tolerances (d[6])" in h.refusals[0]
    assert h.causes[0].kind == "unit"
    base = np.linspace(-0.5, 0.5, 50)
    grown = base.copy()
    grown[0] = 3.0
    assert not judge([], tail(grown, base, 0.01), []).allowed


def test_positions_refused_when_the_campaign_does_not_shrink_them() -> None:
    from robcal.handout import POSITION_RATIO

    assert judge([], None, [], positions=(14.0, 0.02)).allowed
    h = judge([], None, [], positions=(14.0, POSITION_RATIO * 14.0 * 1.01))
    assert not h.allowed and "improves distance predictions, not positions" in h.refusals[0]
    assert judge([], None, [], positions=(14.0, POSITION_RATIO * 14.0 * 0.99)).allowed
