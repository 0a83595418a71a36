"""Helpers shared by the tests."""

from __future__ import annotations

import numpy as np

from robcal.robot import Robot


def random_q(robot: Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` configurations uniform within the robot's limits (rad)."""
    return rng.uniform(robot.q_min, robot.q_max, (n, robot.n_joints))


def perturbed(robot: Robot, rng: np.random.Generator) -> Robot:
    """The robot with a non-trivial base, tool and small errors on every parameter."""
    v = robot.to_vector().copy()
    units = robot.parameter_units()
    for i, u in enumerate(units):
        v[i] += rng.normal(0, 0.01) if u == "rad" else rng.normal(0, 1.0)
    n = robot.n_joints
    v[4 * n : 4 * n + 6] = [120.0, -80.0, 45.0, 0.3, -0.2, 1.1]
    v[4 * n + 6 :] = [15.0, -7.0, 110.0]
    return robot.with_vector(v)
