"""Many robots at once against one robot at a time, and the base transform against scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import perturbed, random_q
from robcal.kinematics import (
    ManyRobots,
    base_transform,
    forward,
    rpy_from_matrix,
    rpy_matrices,
    rpy_matrix,
    tool_points,
    tool_pose_jacobian,
)
from robcal.robot import Robot


def _robots(builtin: Robot, rng: np.random.Generator, k: int = 3) -> list[Robot]:
    return [perturbed(builtin, rng, beta=True) for _ in range(k)]


def test_many_robots_equal_one_at_a_time(builtin: Robot, rng: np.random.Generator) -> None:
    robots = _robots(builtin, rng)
    many = ManyRobots(np.stack([r.to_vector() for r in robots]), builtin.n_joints)
    assert many.n_robots == 3
    q = random_q(builtin, rng, 5)
    shared = many.tool_points(q)
    assert shared.shape == (3, 5, 3)
    own_q = np.stack([random_q(builtin, rng, 5) for _ in robots])
    own = many.tool_points(own_q)
    for i, r in enumerate(robots):
        np.testing.assert_allclose(shared[i], tool_points(r, q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(own[i], tool_points(r, own_q[i]), rtol=0, atol=1e-9)
    one = many.tool_points(q[0])  # a single configuration
    np.testing.assert_allclose(one[:, 0], shared[:, 0], atol=1e-12)


def test_many_robots_check_shapes(er20: Robot) -> None:
    with pytest.raises(ValueError, match=r"parameters must have shape \(n_robots, \d+\), got"):
        ManyRobots(np.zeros((2, 5)), 6)
    with pytest.raises(ValueError, match="must have shape"):
        ManyRobots(er20.to_vector(), 6)
    many = ManyRobots(np.stack([er20.to_vector()] * 2), 6)
    with pytest.raises(ValueError, match="q holds 3 sets of configurations for 2 robots"):
        many.tool_points(np.zeros((3, 4, 6)))


def _scipy_rpy(r: float, p: float, y: float) -> np.ndarray:
    return Rotation.from_euler("ZYX", [y, p, r]).as_matrix()


def test_rotations_against_scipy(rng: np.random.Generator) -> None:
    angles = rng.uniform(-3.0, 3.0, (6, 3))
    angles[:, 1] = rng.uniform(-1.5, 1.5, 6)
    many = rpy_matrices(angles)
    for a, R in zip(angles, many, strict=True):
        np.testing.assert_allclose(rpy_matrix(*a), _scipy_rpy(*a), atol=1e-14)
        np.testing.assert_allclose(R, _scipy_rpy(*a), atol=1e-14)
        np.testing.assert_allclose(rpy_from_matrix(_scipy_rpy(*a)), a, atol=1e-12)


def test_base_transform_and_flange_rotations(er20: Robot, rng: np.random.Generator) -> None:
    robot = perturbed(er20, rng)
    T = base_transform(robot)
    np.testing.assert_allclose(T[:3, :3], _scipy_rpy(*robot.base[3:]), atol=1e-14)
    np.testing.assert_array_equal(T[:3, 3], robot.base[:3])
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    q = random_q(robot, rng, 4)
    points, Rf, J, Jr = tool_pose_jacobian(robot, q)
    F = forward(robot, q)
    np.testing.assert_allclose(Rf, F[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(points, F[:, :3, :3] @ robot.tool + F[:, :3, 3], atol=1e-9)
    assert J.shape == Jr.shape == (4, 3, robot.n_parameters)
    # Lengths do not turn the flange.
    units = np.array(robot.parameter_units())
    assert not Jr[:, :, units == "mm"].any()
