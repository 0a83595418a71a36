"""The rank of every built-in robot, checked against an independent finite-difference rank, and a
problem whose weakest direction lies between the rank tolerance and the "weak" tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.identifiability import DEFAULT_RTOL, WEAK_RTOL, analyze, numerical_rank
from robcal.io import builtin_names, load_robot
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.study import candidate_parameters

ANCHOR = (1500.0, 900.0, 300.0)


def _problem(robot: Robot, seed: int = 0, n: int = 60) -> Problem:
    q = random_q(robot, np.random.default_rng(seed), n)
    m = PointDistance(ANCHOR)
    return Problem(
        robot, m, q, m.predict(tool_points(robot, q)), tuple(candidate_parameters(robot))
    )


def _parallel_runs(robot: Robot) -> int:
    """Pairs of consecutive parallel axes among joints 2..n: each makes one d redundant."""
    return sum(1 for j in range(2, robot.n_joints) if abs(np.sin(robot.alpha[j])) < 1e-9)


def _expected_rank(robot: Robot) -> int:
    """27 candidates (24 MDH + the anchor) minus what distances to a fixed point cannot see: the
    four parameters of joint 1 (they move the whole robot relative to the anchor), three at the
    wrist when the tool point lies on axis 6 (theta[6]; a[5] acts like theta[5]; d[5] like
    alpha[5]), and one d per pair of consecutive parallel axes. The PUMA 560's tool point is its
    wrist centre (a[5] = d[6] = 0 and no tool), so its three wrist rotations move nothing that is
    measured either: 15."""
    if robot.name.lower().startswith("puma"):
        return 15
    return 27 - 4 - 3 - _parallel_runs(robot)


def _fd_rank(robot: Robot, q: np.ndarray) -> int:
    """Rank of the distance Jacobian from central differences of a hand-written distance,
    columns scaled to unit norm, counted above 1e-6 (round-off here is ~1e-9)."""
    x0 = robot.to_vector()
    names = robot.parameter_names()
    cols = []
    for name in candidate_parameters(robot):
        if name.startswith("anchor."):
            k = "xyz".index(name[-1])
            a = np.array(ANCHOR)
            e = np.zeros(3)
            e[k] = 1.0
            plus = np.linalg.norm(tool_points(robot, q) - (a + e), axis=1)
            minus = np.linalg.norm(tool_points(robot, q) - (a - e), axis=1)
            cols.append((plus - minus) / 2.0)
            continue
        i = names.index(name)
        h = 1e-6 if robot.parameter_units()[i] == "rad" else 1e-3
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        dp = np.linalg.norm(tool_points(robot.with_vector(xp), q) - np.array(ANCHOR), axis=1)
        dm = np.linalg.norm(tool_points(robot.with_vector(xm), q) - np.array(ANCHOR), axis=1)
        cols.append((dp - dm) / (2 * h))
    J = np.column_stack(cols)
    norms = np.linalg.norm(J, axis=0)
    J = J[:, norms > 1e-7 * norms.max()] / norms[norms > 1e-7 * norms.max()]
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > 1e-6 * s[0]))


@pytest.mark.parametrize("name", builtin_names())
def test_rank_of_each_builtin_robot(name: str) -> None:
    robot = load_robot(name)
    problem = _problem(robot)
    report = analyze(problem)
    assert len(report.candidates) == 27
    assert report.rank == _expected_rank(robot) == _fd_rank(robot, problem.q)
    assert report.weak == ()
    # The chosen subset alone keeps the rank, and every eliminated one adds nothing to it.
    assert analyze(problem, subset=report.chosen).rank == report.rank
    for e in report.eliminated[:3]:
        assert analyze(problem, candidates=[*report.chosen, e.name]).rank == report.rank


def test_the_seed_robot_is_19() -> None:
    assert _expected_rank(load_robot("er20_c10")) == 19  # the seed's eq. 28 has 19 names
    assert _parallel_runs(load_robot("ur5")) == 2  # axes 2, 3 and 4 are parallel


def _tilted(eps: float) -> Problem:
    """ER20-C10 whose axes 2 and 3 are not quite parallel: alpha[2] = eps (rad)."""
    robot = load_robot("er20_c10")
    v = robot.to_vector().copy()
    v[robot.parameter_names().index("alpha[2]")] += eps
    return _problem(robot.with_vector(v))


def test_tilted_axes_give_a_weak_direction_between_the_tolerances() -> None:
    """Tilting axis 3 by eps separates d[3] from d[2] only to second order: the new singular
    value grows as eps^2. At eps = 1e-3 it is ~4e-8 of the largest: above the rank tolerance
    (1e-9), below the weak one (1e-6)."""
    assert (DEFAULT_RTOL, WEAK_RTOL) == (1e-9, 1e-6)
    report = analyze(_tilted(1e-3))
    s = report.singular_values / report.singular_values[0]
    assert DEFAULT_RTOL < s[19] < WEAK_RTOL
    assert report.rank == 20 and report.weak == (19,)
    assert "d[3]" in report.chosen and "d[2]" in report.chosen
    # Quadratic growth: twice the tilt, four times the singular value.
    s2 = analyze(_tilted(2e-3)).singular_values
    assert s2[19] / s2[0] / s[19] == pytest.approx(4.0, rel=0.05)
    # A looser rank tolerance above it drops the direction; a tighter one keeps it weak.
    loose = analyze(_tilted(1e-3), rtol=1e-7)
    assert loose.rank == 19 and loose.weak == () and "d[3]" not in loose.chosen
    tight = analyze(_tilted(1e-3), rtol=1e-8)
    assert tight.rank == 20 and tight.weak == (19,)


def test_parallel_and_clearly_tilted_axes_have_no_weak_direction() -> None:
    flat = analyze(_tilted(0.0))
    assert flat.rank == 19 and flat.weak == ()
    steep = analyze(_tilted(0.05))  # s ~ 1e-4: identifiable outright
    assert steep.rank == 20 and steep.weak == ()


def test_numerical_rank_at_the_tolerance() -> None:
    s = np.array([2.0, 1.0, 2e-9, 1e-9])
    assert numerical_rank(s, rtol=1e-9) == 2  # 2e-9 = rtol * 2: not above it
    assert numerical_rank(s, rtol=np.nextafter(1e-9, 0.0)) == 3
    assert numerical_rank(s, rtol=0.5) == 1
    assert numerical_rank(s, rtol=np.nextafter(0.5, 0.0)) == 2
    assert numerical_rank(np.zeros(3)) == 0
    assert numerical_rank(np.zeros(0)) == 0
    assert numerical_rank(np.array([1.0, 1e-10])) == 1
