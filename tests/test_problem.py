"""The free set in any order: a reversed or shuffled list of names recovers the same known errors
name by name, and every mapping between free errors and full vectors follows the names."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import InputError
from robcal.estimators import levenberg_marquardt
from robcal.kinematics import tool_points
from robcal.measurements import DistanceStations, PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, SEED_SUBSET

ANCHOR = (1645.0, 950.0, 300.0)
START = (1647.0, 949.0, 303.0)
#: Known errors: the seed's Table 2, a sensor offset, and the anchor's error from START.
TRUTH = {**SEED_ERRORS, "sensor.offset": 12.5, "anchor.x": -2.0, "anchor.y": 1.0, "anchor.z": -3.0}
FREE = (*SEED_SUBSET, "sensor.offset")


def _problem(er20: Robot, free: tuple[str, ...]) -> Problem:
    q = random_q(er20, np.random.default_rng(0), 60)
    true = PointDistance(ANCHOR, offset=12.5)
    measured = true.predict(tool_points(er20.with_errors(SEED_ERRORS), q))
    return Problem(er20, PointDistance(START), q, measured, free)


@pytest.mark.parametrize("order", ["parameter", "reversed", "shuffled"])
def test_any_order_of_the_free_set_recovers_the_known_errors(er20: Robot, order: str) -> None:
    free = {"parameter": FREE, "reversed": FREE[::-1],
            "shuffled": tuple(np.random.default_rng(3).permutation(FREE))}[order]  # fmt: skip
    problem = _problem(er20, free)
    assert problem.free == free
    est = levenberg_marquardt(problem)
    assert est.names == free
    for name, d in zip(est.names, est.delta, strict=True):
        assert d == pytest.approx(TRUTH[name], abs=1e-7), name
    # The identified robot carries the errors where their names say.
    robot, model = problem.split(est.full)
    for name in SEED_ERRORS:
        i = er20.parameter_names().index(name)
        assert robot.to_vector()[i] - er20.to_vector()[i] == pytest.approx(TRUTH[name], abs=1e-7)
    np.testing.assert_allclose(model.anchor, ANCHOR, atol=1e-6)
    assert model.offset == pytest.approx(12.5, abs=1e-6)


def test_free_units_and_full_follow_the_names(er20: Robot) -> None:
    free = ("sensor.scale", "d[4]", "alpha[2]", "anchor.y", "theta[3]")
    problem = _problem(er20, free)
    assert problem.free_units == ("1", "mm", "rad", "mm", "rad")
    assert problem.n_free == 5
    delta = np.array([1e-3, 0.5, 2e-4, -1.5, 3e-4])
    full = problem.full(delta)
    names = er20.parameter_names() + PointDistance.parameter_names()
    x_ref = np.concatenate([er20.to_vector(), PointDistance(START).to_vector()])
    expected = x_ref.copy()
    for name, d in zip(free, delta, strict=True):
        expected[names.index(name)] += d
    np.testing.assert_array_equal(full, expected)
    np.testing.assert_array_equal(problem.full(), x_ref)
    np.testing.assert_array_equal(problem.full(None), x_ref)
    # Each column of the Jacobian is the derivative along its own name.
    J = problem.jacobian(np.zeros(5))
    for k, name in enumerate(free):
        h = 1e-6 if problem.free_units[k] != "mm" else 1e-4
        e = np.zeros(5)
        e[k] = h
        fd = (problem.residuals(e) - problem.residuals(-e)) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-5, atol=1e-7, err_msg=name)
    # Many deltas at once map the same way.
    D = np.stack([delta, -delta])
    many = problem.residuals_many(D)
    np.testing.assert_allclose(many(), [problem.residuals(delta), problem.residuals(-delta)],
                               atol=1e-9)  # fmt: skip


def test_free_names_are_checked(er20: Robot) -> None:
    with pytest.raises(InputError, match=r"unknown parameter name\(s\) \['d\[9\]'\]"):
        _problem(er20, ("d[2]", "d[9]"))
    with pytest.raises(InputError, match="named twice"):
        _problem(er20, ("d[2]", "a[1]", "d[2]"))
    problem = _problem(er20, ("d[2]", "a[1]"))
    with pytest.raises(InputError, match=r"delta has shape \(3,\), expected \(2,\)"):
        problem.full(np.zeros(3))
    with pytest.raises(InputError, match="deltas have 3 columns, expected 2"):
        problem.residuals_many(np.zeros((4, 3)))


def test_with_free_and_subset_keep_the_data(er20: Robot) -> None:
    problem = _problem(er20, FREE)
    other = problem.with_free(("d[4]", "anchor.x"))
    assert other.free == ("d[4]", "anchor.x")
    np.testing.assert_array_equal(other.measured, problem.measured)
    sub = problem.subset(np.array([5, 2, 7]))
    np.testing.assert_array_equal(sub.q, problem.q[[5, 2, 7]])
    np.testing.assert_array_equal(sub.measured, problem.measured[[5, 2, 7]])
    assert sub.free == problem.free and sub.n_poses == 3 and sub.n_measurements == 3
    d = np.zeros(problem.n_free)
    np.testing.assert_allclose(sub.residuals(d), problem.residuals(d)[[5, 2, 7]], atol=1e-12)


def test_problem_input_checks(er20: Robot) -> None:
    q = random_q(er20, np.random.default_rng(1), 4)
    m = PointDistance(ANCHOR)
    with pytest.raises(InputError, match="4 configurations but 3 readings"):
        Problem(er20, m, q, np.ones(3), ("d[2]",))
    with pytest.raises(InputError, match="4 configurations but 2 station indices"):
        Problem(er20, m, q, np.ones(4), ("d[2]",), station=np.zeros(2, dtype=int))
    two = DistanceStations((m, PointDistance((0.0, 1500.0, 0.0))), ("A", "B"))
    with pytest.raises(InputError, match=r"station indices must lie in 0..1"):
        Problem(er20, two, q, np.ones(4), ("d[2]",), station=np.array([0, 1, 2, 0]))
    with pytest.raises(InputError, match=r"station indices must lie in 0..1"):
        Problem(er20, two, q, np.ones(4), ("d[2]",), station=np.array([0, -1, 1, 0]))
    ok = Problem(er20, two, q, np.ones(4), ("d[2]",), station=np.array([0, 1, 1, 0]))
    assert ok.n_poses == 4 and ok.n_measurements == 4


def test_sizes_and_characteristic_length(er20: Robot) -> None:
    q = random_q(er20, np.random.default_rng(2), 3)
    m = PointDistance(ANCHOR)
    p = Problem(er20, m, q, np.array([3.0, 4.0, 0.0]), ("d[2]",))
    # RMS of 3, 4, 0 is sqrt(25 / 3).
    assert p.characteristic_length == pytest.approx(np.sqrt(25.0 / 3.0))
    tiny = Problem(er20, m, q, np.array([0.1, 0.2, 0.0]), ("d[2]",))
    assert tiny.characteristic_length == 1.0
    np.testing.assert_array_equal(p.pose_of_row, [0, 1, 2])


def test_predict_at_other_configurations(er20: Robot) -> None:
    two = DistanceStations((PointDistance(ANCHOR, 5.0), PointDistance((0.0, 1500.0, 0.0), -5.0)),
                           ("A", "B"))  # fmt: skip
    q = random_q(er20, np.random.default_rng(4), 6)
    problem = Problem(er20, two, q, np.ones(6), ("d[2]",), station=np.array([0, 1] * 3))
    full = problem.full(np.array([0.5]))
    robot, model = problem.split(full)
    other = random_q(er20, np.random.default_rng(5), 3)
    st = np.array([1, 1, 0])
    expected = [np.linalg.norm(p - np.array(model.sensors[k].anchor)) + model.sensors[k].offset
                for p, k in zip(tool_points(robot, other), st, strict=True)]  # fmt: skip
    np.testing.assert_allclose(problem.predict(full, other, st), expected, atol=1e-9)
    at_own = problem.predict(full)
    mine = [np.linalg.norm(p - np.array(model.sensors[k].anchor)) + model.sensors[k].offset
            for p, k in zip(tool_points(robot, q), problem.station, strict=True)]  # fmt: skip
    np.testing.assert_allclose(at_own, mine, atol=1e-9)


def test_subset_of_a_position_problem_keeps_all_three_readings(er20: Robot) -> None:
    from robcal.measurements import Position

    tracker = Position((10.0, -20.0, 5.0, 0.0, 0.0, 0.3))
    q = random_q(er20, np.random.default_rng(6), 5)
    m = tracker.predict(tool_points(er20, q))
    problem = Problem(er20, tracker, q, m, ("d[2]", "inst.x"))
    sub = problem.subset(np.array([3, 1]))
    np.testing.assert_array_equal(sub.measured, m.reshape(5, 3)[[3, 1]].reshape(-1))
    assert sub.n_measurements == 6 and sub.n_poses == 2
    np.testing.assert_array_equal(sub.pose_of_row, [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(sub.residuals(np.zeros(2)), 0.0, atol=1e-9)
    np.testing.assert_array_equal(sub.station, [0, 0])


def test_pair_and_pose_problem_input_checks(er20: Robot) -> None:
    from robcal.measurements.pair_distance import PairDistance
    from robcal.problems import CombinedProblem, PairProblem, PoseProblem

    q = random_q(er20, np.random.default_rng(7), 4)
    bar = PairDistance()
    with pytest.raises(InputError, match="3 pairs but 2 measured distances"):
        PairProblem(er20, bar, q, np.array([[0, 1], [1, 2], [2, 3]]), np.ones(2), ("d[2]",))
    for bad in ([[0, 4]], [[-1, 2]]):
        with pytest.raises(InputError, match=r"pair indices must lie in 0..3"):
            PairProblem(er20, bar, q, np.array(bad), np.ones(1), ("d[2]",))
    with pytest.raises(InputError, match="pair 1 joins a pose with itself"):
        PairProblem(er20, bar, q, np.array([[0, 1], [2, 2]]), np.ones(2), ("d[2]",))
    ok = PairProblem(er20, bar, q, np.array([[0, 3], [3, 0]]), np.ones(2), ("d[2]",))
    assert ok.n_measurements == 2
    rot = np.tile(np.eye(3), (4, 1, 1))
    for s_mm, s_rad in ((0.0, 1e-5), (0.01, 0.0), (-1.0, 1e-5)):
        with pytest.raises(InputError, match="sigma_mm and sigma_rad must be positive"):
            PoseProblem(er20, np.zeros(9), q, np.zeros((4, 3)), rot, s_mm, s_rad, ("d[2]",))
    wire = _problem(er20, ("d[2]",))
    with pytest.raises(InputError, match="give one sigma per part, and at least one part"):
        CombinedProblem((wire,), (0.01, 0.02), ("d[2]",))
    with pytest.raises(InputError, match="give one sigma per part, and at least one part"):
        CombinedProblem((), (), ("d[2]",))
    with pytest.raises(InputError, match=r"every sigma must be positive \(mm\), got \[-0.01\]"):
        CombinedProblem((wire,), (-0.01,), ("d[2]",))
    other = Problem(er20.with_tool([0.0, 0.0, 10.0]), PointDistance(ANCHOR), q, np.ones(4),
                    ("d[2]",))  # fmt: skip
    with pytest.raises(InputError, match="every part must start from the same robot"):
        CombinedProblem((wire, other), (0.01, 0.01), ("d[2]",))
