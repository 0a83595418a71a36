"""The laser-tracker position model, and the estimators running on it unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_jacobian_matches, random_q
from robcal.estimators import METHODS, levenberg_marquardt
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements.position import Position
from robcal.problems import Problem
from robcal.robot import Robot, mdh_names
from robcal.simulation import SEED_ERRORS

INST = (250.0, -1800.0, 400.0, 0.02, -0.03, 2.5)  # tracker pose: mm, rad


def test_reading_is_the_instrument_frame_point() -> None:
    m = Position((10.0, 20.0, 30.0, 0.0, 0.0, np.pi / 2))
    np.testing.assert_allclose(m.predict([[1.0, 0.0, 0.0]]), [10.0, 21.0, 30.0], atol=1e-12)


def test_jacobians_match_differences(rng: np.random.Generator) -> None:
    m = Position(INST)
    p = rng.normal(0, 800, (6, 3))
    _, d_point, d_own = m.jacobians(p)
    h = 1e-6
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        fd = (m.with_vector(m.to_vector() + e).predict(p) - m.with_vector(m.to_vector() - e)
              .predict(p)) / (2 * h)  # fmt: skip
        np.testing.assert_allclose(d_own[:, k], fd, rtol=1e-6, atol=1e-6)
    for c in range(3):
        e = np.zeros(3)
        e[c] = 1e-3  # readings are linear in the point: a large step has no truncation error
        fd = (m.predict(p + e) - m.predict(p - e)) / 2e-3
        np.testing.assert_allclose(d_point[:, c], fd, rtol=1e-6, atol=1e-9)


def _problem(robot: Robot, rng: np.random.Generator, noise: float = 0.0) -> tuple[Problem, Robot]:
    true = robot.with_errors(SEED_ERRORS).with_tool([5.0, -3.0, 120.0])
    q = random_q(robot, rng, 60)
    measured = Position(INST).predict(tool_points(true, q)) + rng.normal(0, noise, 180)
    start = Position((252.0, -1797.0, 398.0, 0.021, -0.031, 2.501))
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    return Problem(robot.with_tool([0.0, 0.0, 120.0]), start, q, measured, free), true


def test_position_problem_jacobian_and_particles(er20: Robot, rng: np.random.Generator) -> None:
    problem, _ = _problem(er20, rng)
    assert problem.n_measurements == 180 and problem.n_poses == 60
    assert_jacobian_matches(problem, rng)
    D = rng.normal(0, 1e-4, (3, problem.n_free))
    rows = np.array([0, 4, 5, 179])  # x of pose 0, y and z of pose 1, z of pose 59
    many = problem.residuals_many(D)
    np.testing.assert_allclose(many(rows), [problem.residuals(d)[rows] for d in D], atol=1e-9)
    np.testing.assert_allclose(many(), [problem.residuals(d) for d in D], atol=1e-9)


def test_lm_identifies_robot_tool_and_tracker(er20: Robot, rng: np.random.Generator) -> None:
    problem, true = _problem(er20, rng)
    report = analyze(problem)
    fit = levenberg_marquardt(problem.with_free(report.chosen))
    assert fit.rms_residual < 1e-8  # noise-free data are explained exactly
    robot, model = problem.with_free(report.chosen).split(fit.full)
    q = random_q(er20, np.random.default_rng(5), 100)
    predicted = model.predict(tool_points(robot, q))
    np.testing.assert_allclose(predicted, Position(INST).predict(tool_points(true, q)), atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_estimator_runs_on_the_position_model(name: str, er20: Robot) -> None:
    """The estimators of the EKF/RPF issue, unchanged, on tracker positions."""
    problem, _ = _problem(er20, np.random.default_rng(2), noise=0.01)
    report = analyze(problem)
    free = problem.with_free(report.chosen)
    start = float(np.sqrt(np.mean(free.residuals(np.zeros(free.n_free)) ** 2)))
    est = METHODS[name](free, np.random.default_rng(3))
    assert est.residuals.shape == (180,)
    if name == "rpf":  # started from the seed's narrow prior it cannot reach mm errors
        assert est.rms_residual < start
    else:
        assert est.rms_residual < 0.05 * start, (name, start, est.rms_residual)


def test_ur5_position_rank() -> None:
    ur5 = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    q = random_q(ur5, np.random.default_rng(0), 80)
    m = Position()
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(ur5, m, q, m.predict(tool_points(ur5, q)), free)
    report = analyze(problem)
    # 24 MDH + 3 tool + 6 tracker = 33, less: joint 1's four (the tracker pose absorbs them),
    # d[3] and d[4] (parallel axes 2-3-4), a[5] and d[5] (the tool lies on axis 6), theta[6],
    # and d[6] (the same as tool.z, which is kept: the tool has no drawing to be held to).
    assert report.rank == 23
    eliminated = {e.name: e.reason for e in report.eliminated}
    assert set(eliminated) == {"alpha[0]", "a[0]", "theta[1]", "d[1]", "d[3]", "d[4]", "a[5]",
                               "d[5]", "theta[6]", "d[6]"}  # fmt: skip
    # The sentence names the instrument used, not the draw-wire's "distances".
    assert "whole robot relative to the laser tracker" in eliminated["theta[1]"]
    assert "own frame" in eliminated["theta[1]"] and "distances" not in eliminated["theta[1]"]
    assert "axes 2 and 4 are parallel" in eliminated["d[4]"]
    assert "along axis 6" in eliminated["d[6]"]


def _pose_problem(robot: Robot, rng: np.random.Generator, noise: bool = True):  # type: ignore[no-untyped-def]
    from robcal.kinematics import forward, rpy_matrix
    from robcal.problems import POSE_NAMES, PoseProblem

    true = robot.with_errors(SEED_ERRORS).with_tool([5.0, -3.0, 120.0])
    inst = np.array([*INST, 0.01, -0.02, 0.3])  # tracker pose, then the probe on the flange
    q = random_q(robot, rng, 40)
    R_inst, R_probe = rpy_matrix(*inst[3:6]), rpy_matrix(*inst[6:9])
    positions = tool_points(true, q) @ R_inst.T + inst[:3]
    rotations = R_inst @ forward(true, q)[:, :3, :3] @ R_probe
    if noise:
        from scipy.spatial.transform import Rotation

        positions = positions + rng.normal(0, 0.01, positions.shape)
        jitter = Rotation.from_rotvec(rng.normal(0, 1e-5, (40, 3))).as_matrix()
        rotations = jitter @ rotations
    start = inst + np.array([2.0, -3.0, 1.0, 0.001, -0.002, 0.001, 0.002, 0.001, -0.001])
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *POSE_NAMES)
    nominal = robot.with_tool([0.0, 0.0, 120.0])
    return PoseProblem(nominal, start, q, positions, rotations, 0.01, 1e-5, free), true


def test_pose_problem_jacobian_is_exact(er20: Robot, rng: np.random.Generator) -> None:
    problem, _ = _pose_problem(er20, rng)
    delta = rng.normal(0, 1e-3, problem.n_free)  # far from the solution: large rotation residuals
    J = problem.jacobian(delta)
    fd = np.empty_like(J)
    for k in range(problem.n_free):
        h = 1e-7 if problem.free_units[k] == "rad" else 1e-5
        e = np.zeros(problem.n_free)
        e[k] = h
        fd[:, k] = (problem.residuals(delta + e) - problem.residuals(delta - e)) / (2 * h)
    scale = np.maximum(np.abs(J).max(axis=0), 1e-3 * np.abs(J).max())
    rel = np.abs(J - fd).max(axis=0) / scale
    assert rel.max() < 1e-5, problem.free[int(np.argmax(rel))]


def test_orientation_makes_more_identifiable_and_fits(
    er20: Robot, rng: np.random.Generator
) -> None:
    problem, true = _pose_problem(er20, rng)
    report = analyze(problem)
    assert "theta[6]" in report.chosen  # turning about the last axis is seen by orientation
    chosen = problem.with_free(report.chosen)
    est = levenberg_marquardt(chosen)
    assert 0.7 < est.rms_residual < 1.3  # weighted residuals: about one sigma each
    robot, _ = chosen.split(est.full)
    q = random_q(er20, np.random.default_rng(3), 100)
    rel = tool_points(robot, q) - tool_points(robot, q)[:1]
    rel_true = tool_points(true, q) - tool_points(true, q)[:1]
    assert np.abs(np.linalg.norm(rel, axis=1) - np.linalg.norm(rel_true, axis=1)).max() < 0.02
    ekf_est = METHODS["ekf"](chosen, np.random.default_rng(0))
    assert ekf_est.rms_residual < 0.05 * float(np.sqrt(np.mean(chosen.residuals(
        np.zeros(chosen.n_free)) ** 2)))  # fmt: skip


def test_points_on_one_line_take_the_rotation_from_orientations() -> None:
    """A tracker path along a straight line leaves the rotation about it free: positions alone
    are refused with what would fix it, a 6D probe's orientations fix it."""
    from scipy.spatial.transform import Rotation

    from robcal.errors import InputError
    from robcal.measurements import fit_instrument
    from robcal.rotations import rpy_matrix

    rng = np.random.default_rng(3)
    points = np.outer(np.linspace(-300, 300, 40), [0.6, 0.0, 0.8]) + np.array([800.0, 100.0, 500.0])
    truth = (150.0, -2000.0, 30.0, 0.02, -0.01, 0.6)
    R = rpy_matrix(*truth[3:])
    measured = points @ R.T + np.array(truth[:3])
    with pytest.raises(InputError, match=r"lie on one line.*record orientations too"):
        fit_instrument(points, measured)
    flange = Rotation.random(40, random_state=4).as_matrix()
    seen = np.einsum("ij,njk->nik", R, flange)
    seen = seen @ Rotation.from_rotvec(rng.normal(0, 1e-4, (40, 3))).as_matrix()  # probe noise
    fitted = fit_instrument(points, measured, (flange, seen))
    got = np.array(fitted.to_vector())
    assert np.allclose(got[:3], truth[:3], atol=0.5)
    assert np.allclose(got[3:], truth[3:], atol=1e-3)
