"""Model adequacy and accuracy outside the data: the residual's structure against variables, the
residual RMS against the stated sigma, and the covariance propagated to the tool point, checked
against finite differences and Monte Carlo on an ER20-C10 draw-wire problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import random_q
from joint_scale_block import JointScale
from robcal.adequacy import (
    adequacy,
    campaign_box,
    dominant,
    outside_accuracy,
    predicted_position_std,
    residual_structure,
    sample_box,
    smoothed_trend,
)
from robcal.errors import InputError
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.report import plots
from robcal.robot import Robot
from robcal.simulation import SEED_SUBSET

ANCHOR = (1645.0, 950.0, 300.0)
TOOL = (60.0, 0.0, 120.0)
WRIST = ("alpha[4]", "alpha[5]", "a[4]", "theta[4]", "theta[5]", "theta[6]", "d[6]")


def _problem(robot: Robot, q: np.ndarray, free: tuple[str, ...], **kw: object) -> Problem:
    measured = PointDistance(ANCHOR).predict(tool_points(robot, q))
    return Problem(robot, PointDistance(ANCHOR), q, measured, free, **kw)  # type: ignore[arg-type]


def _scaled_covariance(problem: Problem, rng: np.random.Generator, scale: float) -> np.ndarray:
    """A dense, positive definite covariance: ``scale`` mm squared on lengths, (scale/1000 rad)^2
    on angles, with random correlations."""
    sd = np.array([scale / 1000 if u == "rad" else scale for u in problem.free_units])
    A = rng.normal(size=(problem.n_free, problem.n_free))
    C = A @ A.T / problem.n_free + 0.1 * np.eye(problem.n_free)
    return np.asarray(sd[:, None] * C * sd[None, :])


def _fd_position_std(problem: Problem, delta: np.ndarray, cov: np.ndarray, q: np.ndarray,
                     points) -> np.ndarray:  # type: ignore[no-untyped-def]  # fmt: skip
    """sqrt(trace(J C J^T)) with J from central differences of ``points(full, q)``."""
    J = np.empty((q.shape[0], 3, problem.n_free))
    for k in range(problem.n_free):
        h = 1e-7 if problem.free_units[k] in ("rad", "1") else 1e-5
        e = np.zeros(problem.n_free)
        e[k] = h
        plus, minus = points(problem.full(delta + e), q), points(problem.full(delta - e), q)
        J[:, :, k] = (plus - minus) / (2 * h)
    return np.sqrt(np.einsum("nci,ij,ncj->n", J, cov, J))


def _robot_points(problem: Problem):  # type: ignore[no-untyped-def]
    """The tool point as the draw-wire station sees it: relative to its anchor."""

    def points(full, q):  # type: ignore[no-untyped-def]
        robot, sensor = problem.split(full)
        return tool_points(robot, q) - np.asarray(sensor.anchor)

    return points


# --- residual structure ------------------------------------------------------------------------
def test_a_sine_of_joint_3_is_found_there_and_not_in_unrelated_variables(er20: Robot) -> None:
    rng = np.random.default_rng(1)
    q = random_q(er20, rng, 500)
    r = 0.05 * np.sin(3.0 * q[:, 2]) + rng.normal(0, 0.005, 500)
    variables = {f"joint {j + 1}": (q[:, j], "rad") for j in range(6)}
    variables["random"] = (rng.normal(size=500), "")
    found = {s.name: s for s in residual_structure(r, variables)}
    assert list(found) == [*(f"joint {j}" for j in range(1, 7)), "random"]
    # sin carries 0.05^2 / 2 of variance against 0.005^2 of noise: the trend explains ~98 %.
    assert found["joint 3"].trend_share > 0.9
    for name in ("joint 1", "joint 2", "joint 4", "joint 5", "joint 6", "random"):
        assert found[name].trend_share < 0.08, name
        assert abs(found[name].correlation) < 0.15, name
    assert [s.name for s in dominant(list(found.values()))] == ["joint 3"]
    # The trend follows the sine itself, not just its variance.
    s3 = found["joint 3"]
    inner = (s3.grid > s3.grid[2]) & (s3.grid < s3.grid[-3])
    np.testing.assert_allclose(s3.trend[inner], 0.05 * np.sin(3.0 * s3.grid[inner]), atol=0.01)


def test_dominant_sorts_by_trend_share_and_applies_the_threshold() -> None:
    rng = np.random.default_rng(2)
    x1, x2 = rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400)
    r = 1.0 * x1 + 2.0 * x2 + rng.normal(0, 0.05, 400)  # x2 carries 4/5 of the variance, x1 1/5
    structures = residual_structure(r, {"x1": (x1, "mm"), "x2": (x2, "mm")})
    shares = {s.name: s.trend_share for s in structures}
    assert shares["x2"] == pytest.approx(0.8, abs=0.06)
    assert shares["x1"] == pytest.approx(0.2, abs=0.06)
    assert [s.name for s in dominant(structures, share=0.1)] == ["x2", "x1"]
    assert [s.name for s in dominant(structures, share=0.5)] == ["x2"]
    assert dominant(structures, share=0.99) == []


@pytest.mark.parametrize("slope", [2.5, -3.0])
def test_a_linear_relation_has_correlation_of_plus_or_minus_one(slope: float) -> None:
    x = np.random.default_rng(3).uniform(0, 10, 80)
    (s,) = residual_structure(slope * x + 1.0, {"reading": (x, "mm")})
    assert s.correlation == pytest.approx(np.sign(slope), abs=1e-12)
    # A local line reproduces a global one: the trend explains everything.
    assert s.trend_share == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(s.trend, slope * s.grid + 1.0, atol=1e-9)


def test_constant_variable_or_residual_gives_zero_correlation_and_share() -> None:
    r = np.random.default_rng(4).normal(size=30)
    const, ramp = np.full(30, 2.0), np.arange(30.0)
    by_x, by_r = (
        residual_structure(r, {"c": (const, "")}),
        residual_structure(np.full(30, 0.1), {"row order": (ramp, "")}),
    )
    assert (by_x[0].correlation, by_x[0].trend_share) == (0.0, 0.0)
    np.testing.assert_array_equal(by_x[0].grid, [2.0])
    assert by_x[0].trend[0] == pytest.approx(r.mean())
    assert (by_r[0].correlation, by_r[0].trend_share) == (0.0, 0.0)


def test_smoothed_trend_with_ties_few_samples_and_none() -> None:
    # Three tied values, many samples each: the trend at each is that group's mean exactly.
    x = np.repeat([0.0, 1.0, 5.0], 40)
    r = np.repeat([1.0, -2.0, 0.5], 40)
    grid, trend = smoothed_trend(x, r)
    np.testing.assert_array_equal(grid, [0.0, 1.0, 5.0])
    np.testing.assert_allclose(trend, [1.0, -2.0, 0.5], atol=1e-12)
    # Fewer than 5 samples: the least-squares line through them, at every sample.
    grid, trend = smoothed_trend([0.0, 1.0, 2.0], [0.0, 1.0, 5.0])
    np.testing.assert_array_equal(grid, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(trend, [-0.5, 2.0, 4.5], atol=1e-12)
    for n in (0, 1):
        grid, trend = smoothed_trend(np.arange(n, dtype=float), np.ones(n))
        assert grid.shape == trend.shape == (n,)
    grid, _ = smoothed_trend(np.arange(1000.0), np.zeros(1000), n_points=7)
    np.testing.assert_allclose(grid, np.linspace(0, 999, 7))
    with pytest.raises(InputError, match="residuals"):
        smoothed_trend(np.arange(4.0), np.ones(3))
    with pytest.raises(InputError, match="not finite"):
        residual_structure([1.0, np.nan], {"x": (np.arange(2.0), "")})


# --- adequacy ratio ----------------------------------------------------------------------------
def test_adequacy_ratio_and_threshold() -> None:
    r = np.array([0.02, -0.02, 0.02, -0.02])  # RMS 0.02 mm
    a = adequacy(r, sigma=0.01)
    assert (a.residual_rms, a.sigma, a.limit) == (pytest.approx(0.02), 0.01, 3.0)
    assert a.ratio == pytest.approx(2.0)
    assert a.explained
    assert not adequacy(r, sigma=0.01, limit=1.9).explained
    # At the limit exactly (binary-exact numbers: RMS 0.5, sigma 0.25, ratio 2): explained.
    at = adequacy([0.5, -0.5], sigma=0.25, limit=2.0)
    assert at.ratio == 2.0 and at.explained
    assert not adequacy(3 * r, sigma=0.01).explained  # ratio 6
    for bad in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="sigma"):
            adequacy(r, sigma=bad)
    with pytest.raises(ValueError, match="no residuals"):
        adequacy([], sigma=0.01)


# --- predicted position error ------------------------------------------------------------------
@pytest.fixture
def campaign(er20: Robot) -> Problem:
    robot = er20.with_tool(TOOL)
    q = random_q(robot, np.random.default_rng(0), 60)
    return _problem(robot, q, (*SEED_SUBSET, "sensor.offset"))


def test_zero_covariance_gives_zero_error(campaign: Problem) -> None:
    q = random_q(campaign.robot, np.random.default_rng(5), 20)
    zero = np.zeros((campaign.n_free, campaign.n_free))
    std = predicted_position_std(campaign, np.zeros(campaign.n_free), zero, q)
    np.testing.assert_array_equal(std, np.zeros(20))


@pytest.mark.slow
def test_propagation_matches_finite_differences_and_monte_carlo(campaign: Problem) -> None:
    rng = np.random.default_rng(6)
    delta = rng.normal(0, 1e-3, campaign.n_free)
    cov = _scaled_covariance(campaign, rng, 0.05)
    q = random_q(campaign.robot, rng, 25)  # not the campaign's configurations
    std = predicted_position_std(campaign, delta, cov, q)
    assert std.shape == (25,)
    assert np.all(std > 0.01)
    fd = _fd_position_std(campaign, delta, cov, q, _robot_points(campaign))
    np.testing.assert_allclose(std, fd, rtol=1e-6)
    # Monte Carlo: the spread of tool points of parameter draws from the covariance.
    draws = rng.multivariate_normal(delta, cov, size=20000)
    relative = _robot_points(campaign)
    pts = np.stack([relative(campaign.full(d), q) for d in draws[:4000]])  # (draws, poses, 3)
    mc = np.sqrt(pts.var(axis=0).sum(axis=1))
    np.testing.assert_allclose(std, mc, rtol=0.06)


def test_the_point_is_relative_to_the_anchor_and_the_sensor_offset_moves_nothing(
    campaign: Problem,
) -> None:
    names = campaign.free
    anchor = [names.index(f"anchor.{c}") for c in "xyz"]
    offset = names.index("sensor.offset")
    cov = np.zeros((campaign.n_free, campaign.n_free))
    cov[offset, offset] = 0.25
    q = random_q(campaign.robot, np.random.default_rng(7), 30)
    zero = np.zeros(campaign.n_free)
    np.testing.assert_array_equal(predicted_position_std(campaign, zero, cov, q), np.zeros(30))
    # The anchor's uncertainty is the relative point's, whatever the pose: sqrt(4 + 1 + 9) mm.
    cov[np.ix_(anchor, anchor)] = np.diag([4.0, 1.0, 9.0])
    std = predicted_position_std(campaign, zero, cov, q)
    np.testing.assert_allclose(std, np.full(30, np.sqrt(14.0)), rtol=1e-12)
    # A shift of the robot that the anchor follows exactly is invisible: a[0] (x0 of the base)
    # and anchor.x moving together, fully correlated.
    robot_x = campaign.with_free(("a[0]", "anchor.x"))
    both = np.array([[1.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(predicted_position_std(robot_x, np.zeros(2), both, q), 0, atol=1e-9)


def test_non_finite_covariance_gives_infinite_error(campaign: Problem) -> None:
    cov = np.full((campaign.n_free, campaign.n_free), np.inf)
    q = random_q(campaign.robot, np.random.default_rng(8), 4)
    std = predicted_position_std(campaign, np.zeros(campaign.n_free), cov, q)
    np.testing.assert_array_equal(std, np.full(4, np.inf))
    cov = np.zeros((campaign.n_free, campaign.n_free))
    cov[2, 3] = np.nan
    assert np.all(np.isinf(predicted_position_std(campaign, np.zeros(campaign.n_free), cov, q)))
    out = outside_accuracy(campaign, np.zeros(campaign.n_free), cov, campaign.q,
                           campaign.robot.q_min, campaign.robot.q_max, n=10)  # fmt: skip
    assert out.inside == out.limits == np.inf
    with pytest.raises(InputError, match="covariance has shape"):
        predicted_position_std(campaign, np.zeros(campaign.n_free), np.eye(3), q)


def test_wrist_parameters_from_a_narrow_box_are_worse_known_over_the_full_limits(
    er20: Robot,
) -> None:
    """The least-squares covariance of wrist parameters identified from a +-5 deg box: their
    combination the box sees is known well, the rest is not, so outside the box the predicted
    error grows."""
    robot = er20.with_tool(TOOL)
    rng = np.random.default_rng(9)
    mid, half = 0.5 * (robot.q_min + robot.q_max), np.radians(5.0)
    q = rng.uniform(mid - half, mid + half, (60, robot.n_joints))
    problem = _problem(robot, q, WRIST)
    J = problem.jacobian(np.zeros(problem.n_free))
    cov = 0.01**2 * np.linalg.inv(J.T @ J)  # 0.01 mm draw-wire noise
    out = outside_accuracy(problem, np.zeros(problem.n_free), cov, q, robot.q_min, robot.q_max,
                           n=1000, seed=1)  # fmt: skip
    assert out.inside_per_pose.shape == out.limits_per_pose.shape == (1000,)
    assert out.inside == pytest.approx(np.sqrt(np.mean(out.inside_per_pose**2)))
    assert out.limits == pytest.approx(np.sqrt(np.mean(out.limits_per_pose**2)))
    assert out.limits > 10 * out.inside
    # The same seed, the same numbers; a generator is accepted too.
    again = outside_accuracy(problem, np.zeros(problem.n_free), cov, q, robot.q_min, robot.q_max,
                             n=1000, seed=np.random.default_rng(1))  # fmt: skip
    np.testing.assert_array_equal(again.limits_per_pose, out.limits_per_pose)


def test_sample_box_and_campaign_box() -> None:
    q = np.array([[0.1, -0.2, 0.3], [0.5, -0.4, 0.3], [0.2, 0.0, 0.3]])
    low, high = campaign_box(q)
    np.testing.assert_array_equal(low, [0.1, -0.4, 0.3])
    np.testing.assert_array_equal(high, [0.5, 0.0, 0.3])
    s = sample_box(np.random.default_rng(10), low, high, 500)
    assert s.shape == (500, 3)
    assert np.all((s >= low) & (s <= high))
    np.testing.assert_array_equal(s[:, 2], 0.3)
    assert s[:, 0].min() < 0.12 and s[:, 0].max() > 0.48  # it fills the box
    assert sample_box(np.random.default_rng(0), low, high, 0).shape == (0, 3)
    with pytest.raises(InputError, match="joint 2"):
        sample_box(np.random.default_rng(0), [0.0, 1.0], [1.0, 0.0], 3)
    with pytest.raises(InputError, match="shape"):
        campaign_box(np.zeros((0, 3)))


def test_joint_blocks_without_pose_data_propagate_at_any_configuration(er20: Robot) -> None:
    robot = er20.with_tool(TOOL)
    rng = np.random.default_rng(11)
    q = random_q(robot, rng, 40)
    block = JointScale(rng.normal(0, 1e-3, 6))
    free = ("theta[2]", "d[4]", "qscale[2]", "qscale[5]", "anchor.x")
    problem = _problem(robot, q, free, blocks=[block])
    cov = _scaled_covariance(problem, rng, 0.05)
    cov[2:4, :] *= 10  # scales: 1e-4 -> 1e-3
    cov[:, 2:4] *= 10
    q_new = random_q(robot, rng, 15)
    std = predicted_position_std(problem, np.zeros(5), cov, q_new)
    k = problem.chain.n_parameters

    def relative(full, qq):  # type: ignore[no-untyped-def]
        return problem.chain.points(full[:k], qq) - full[k : k + 3]

    fd = _fd_position_std(problem, np.zeros(5), cov, q_new, relative)
    np.testing.assert_allclose(std, fd, rtol=1e-6)


def test_joint_blocks_with_pose_data_only_at_the_problems_configurations(er20: Robot) -> None:
    robot = er20.with_tool(TOOL)
    rng = np.random.default_rng(12)
    q = random_q(robot, rng, 30)
    gain = rng.uniform(0.5, 2.0, 30)
    free = ("theta[3]", "qscale[3]", "qscale[4]")
    problem = _problem(robot, q, free, blocks=[JointScale(np.zeros(6))], pose_data={"gain": gain})
    cov = np.diag([1e-8, 1e-6, 1e-6])
    std = predicted_position_std(problem, np.zeros(3), cov, q)
    k = problem.chain.n_parameters
    fd = _fd_position_std(problem, np.zeros(3), cov, q,
                          lambda full, qq: problem.chain.points(full[:k], qq))  # fmt: skip
    np.testing.assert_allclose(std, fd, rtol=1e-6)
    with pytest.raises(InputError, match="per-pose data"):
        predicted_position_std(problem, np.zeros(3), cov, random_q(robot, rng, 30))


# --- plots -------------------------------------------------------------------------------------
def _is_png(path: Path) -> bool:
    return path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_plots_write_pngs(tmp_path: Path, er20: Robot) -> None:
    rng = np.random.default_rng(13)
    q = random_q(er20, rng, 120)
    r = 0.02 * np.sin(q[:, 4]) + rng.normal(0, 0.004, 120)
    variables = {f"joint {j + 1}": (q[:, j], "rad") for j in range(6)}
    variables["row order"] = (np.arange(120.0), "")
    variables["constant"] = (np.ones(120), "mm")
    structures = residual_structure(r, variables)
    out = plots.residual_structure(structures, tmp_path / "structure.png", "distance")
    assert out == tmp_path / "structure.png" and _is_png(out)
    assert _is_png(plots.residual_structure(structures[:1], tmp_path / "one.png"))
    assert _is_png(plots.residual_structure([], tmp_path / "none.png"))
    inside, limits = rng.uniform(0.01, 0.02, 500), rng.uniform(0.01, 2.0, 500)
    assert _is_png(plots.predicted_error(inside, limits, tmp_path / "log.png"))
    assert _is_png(plots.predicted_error(inside, 1.5 * inside, tmp_path / "linear.png"))
    zeros = np.zeros(10)
    assert _is_png(plots.predicted_error(zeros, zeros, tmp_path / "zeros.png"))
    infinite = np.full(10, np.inf)
    assert _is_png(plots.predicted_error(infinite, infinite, tmp_path / "inf.png"))


def test_tracker_points_are_predicted_in_the_trackers_frame(er20: Robot) -> None:
    """For a laser tracker the point is the tracker's reading: its pose's uncertainty counts,
    and a shift of the robot that the tracker pose follows is invisible."""
    from robcal.measurements.position import Position

    robot = er20.with_tool(TOOL)
    rng = np.random.default_rng(13)
    q = random_q(robot, rng, 40)
    model = Position((100.0, -50.0, 20.0, 0.01, -0.02, 0.03))
    free = ("a[2]", "theta[3]", "d[4]", "inst.x", "inst.rz")
    problem = Problem(robot, model, q, model.predict(tool_points(robot, q)), free)
    cov = _scaled_covariance(problem, rng, 0.05)
    q_new = random_q(robot, rng, 12)

    def reading(full, qq):  # type: ignore[no-untyped-def]
        r, m = problem.split(full)
        return m.predict(tool_points(r, qq)).reshape(-1, 3)

    std = predicted_position_std(problem, np.zeros(5), cov, q_new)
    fd = _fd_position_std(problem, np.zeros(5), cov, q_new, reading)
    np.testing.assert_allclose(std, fd, rtol=1e-6)


def test_serial_correlation_tells_a_smooth_error_from_noise() -> None:
    """A ripple along the row order has lag-1 correlation near 1, noise near 0, a sign flip
    every row -1; too few values or a constant give 0."""
    from robcal.adequacy import serial_correlation

    rng = np.random.default_rng(21)
    rows = np.arange(1000)
    assert serial_correlation(np.sin(2 * np.pi * rows / 30)) > 0.97
    assert abs(serial_correlation(rng.normal(size=1000))) < 0.1
    assert serial_correlation((-1.0) ** rows) == pytest.approx(-1.0)
    assert serial_correlation([1.0, 2.0]) == 0.0 and serial_correlation(np.ones(10)) == 0.0


def test_noise_alone_is_not_called_a_trend_on_few_poses() -> None:
    """At 120 poses a smoother explains about 1/6 of pure noise: not "the residual follows"."""
    from robcal.adequacy import noise_share

    rng = np.random.default_rng(22)
    shares = []
    for _ in range(20):
        r = rng.normal(size=120)
        found = residual_structure(r, {f"v{k}": (rng.normal(size=120), "") for k in range(8)})
        shares += [s.trend_share for s in found]
        assert dominant(found) == []
    assert np.mean(shares) == pytest.approx(noise_share(120), rel=0.4)
    # A real trend of the same size as the noise is still found.
    x = rng.uniform(-1, 1, 120)
    found = residual_structure(np.sin(3 * x) + 0.3 * rng.normal(size=120), {"x": (x, "")})
    assert [s.name for s in dominant(found)] == ["x"]
