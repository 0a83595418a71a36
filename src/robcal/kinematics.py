"""Batched forward kinematics of an MDH chain and the analytic Jacobian of the tool point.

Shapes: ``q`` is ``(n_poses, n_joints)`` in rad; transforms are ``(n_poses, 4, 4)``; points are
``(n_poses, 3)`` in mm; the parameter Jacobian is ``(n_poses, 3, n_parameters)`` with columns in the
order of :meth:`robcal.robot.Robot.parameter_names`.

The chain is composed axis by axis: a frame is three unit axes ``X, Y, Z`` and an origin ``o``.
Joint ``i`` turns frame ``i-1`` by ``alpha[i-1]`` about ``X``, moves it ``a[i-1]`` along ``X``,
turns it by ``theta[i] + q[i]`` about the new ``Z`` and moves it ``d[i]`` along ``Z``.

The loops over poses are compiled with numba (``robcal._kernels``): kinematics is the hot path of
every estimator (a particle filter evaluates it for every particle and pose), and compiled loops
keep each pose's frame in registers instead of streaming ``(n_poses, 3)`` temporaries through
memory. The kernels are plain arithmetic in float64 with no fast-math, so results are the same as
the textbook formulas to round-off.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal import _kernels
from robcal.robot import Robot, geometry_layout
from robcal.rotations import rpy_axes, rpy_from_matrix, rpy_matrices, rpy_matrix

__all__ = [
    "ManyRobots",
    "base_transform",
    "forward",
    "rpy_from_matrix",
    "rpy_matrices",
    "rpy_matrix",
    "tool_point_jacobian",
    "tool_points",
    "tool_pose_jacobian",
]

FloatArray = NDArray[np.float64]


def base_transform(robot: Robot) -> FloatArray:
    """The world-from-frame-0 transform of ``robot``, shape (4, 4), mm."""
    world_T_0 = np.eye(4)
    world_T_0[:3, :3] = rpy_matrix(*robot.base[3:])
    world_T_0[:3, 3] = robot.base[:3]
    return world_T_0


def _args(robot: Robot) -> tuple[FloatArray, ...]:
    R0 = rpy_matrix(*robot.base[3:])
    return (robot.alpha, robot.a, robot.theta, robot.d, robot.beta, R0,
            np.ascontiguousarray(robot.base[:3]))  # fmt: skip


def forward(robot: Robot, q: ArrayLike) -> FloatArray:
    """World-from-flange transforms, shape ``(n_poses, 4, 4)``, mm.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    """
    qa = np.ascontiguousarray(robot.check_configurations(q))
    out = np.empty((qa.shape[0], 4, 4))
    _kernels.forward(*_args(robot), qa, out)
    return out


def tool_points(robot: Robot, q: ArrayLike) -> FloatArray:
    """World coordinates of the tool point, shape ``(n_poses, 3)``, mm."""
    qa = np.ascontiguousarray(robot.check_configurations(q))
    out = np.empty((qa.shape[0], 3))
    _kernels.tool_points(*_args(robot), robot.tool, qa, out)
    return out


def tool_point_jacobian(robot: Robot, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Tool points and their analytic Jacobian with respect to every geometric parameter.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).

    Returns
    -------
    points : array of shape (n_poses, 3)
        Tool points in the world frame (mm).
    jacobian : array of shape (n_poses, 3, n_parameters)
        ``d point / d parameter`` in mm per parameter unit (mm/rad for angles, mm/mm for lengths),
        columns in the order of ``robot.parameter_names()``.

    Notes
    -----
    A twist ``alpha[i-1]`` turns everything after it about ``X[i-1]`` through ``o[i-1]``; a length
    ``a[i-1]`` moves it along ``X[i-1]``; ``theta[i]`` turns it about ``Z[i]`` through ``o[i]``;
    ``d[i]`` moves it along ``Z[i]``. The base angles turn about the world axes of the fixed-angle
    factorisation (``Rz Ry`` x, ``Rz`` y, z) through the base origin; the base translation moves
    every point by itself; the tool point moves along the flange axes.
    """
    qa = np.ascontiguousarray(robot.check_configurations(q))
    n_poses = qa.shape[0]
    points = np.empty((n_poses, 3))
    J = np.empty((n_poses, 3, robot.n_parameters))
    none = np.empty((0, 3, robot.n_parameters))
    _kernels.tool_point_jacobian(*_args(robot), robot.tool, _base_axes(robot), _columns(robot),
                                 qa, points, J, none, np.empty((0, 3, 3)))  # fmt: skip
    return points, J


def _base_axes(robot: Robot) -> FloatArray:
    return rpy_axes(robot.base[4], robot.base[5])


def _columns(robot: Robot) -> NDArray[np.int64]:
    """First Jacobian column of each geometric block, in the kernel's order."""
    lay = geometry_layout(robot.n_joints)
    order = ("alpha", "a", "theta", "d", "base", "tool", "beta")
    return np.array([lay[f].start for f in order], dtype=np.int64)


def tool_pose_jacobian(
    robot: Robot, q: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Tool points, flange rotations, and the point and angular Jacobians of every parameter.

    Returns
    -------
    points : array (n_poses, 3), mm
    rotations : array (n_poses, 3, 3)
        World-from-flange rotations.
    J_point : array (n_poses, 3, n_parameters)
        As :func:`tool_point_jacobian`.
    J_angle : array (n_poses, 3, n_parameters)
        The flange's rotation per unit parameter, as a world-frame rotation vector (rad per rad;
        zero for lengths): the axis each angle turns about.
    """
    qa = np.ascontiguousarray(robot.check_configurations(q))
    n_poses = qa.shape[0]
    points = np.empty((n_poses, 3))
    J = np.empty((n_poses, 3, robot.n_parameters))
    Jr = np.empty((n_poses, 3, robot.n_parameters))
    Rf = np.empty((n_poses, 3, 3))
    _kernels.tool_point_jacobian(*_args(robot), robot.tool, _base_axes(robot), _columns(robot),
                                 qa, points, J, Jr, Rf)  # fmt: skip
    return points, Rf, J, Jr


class ManyRobots:
    """Many parameter vectors of one chain, prepared once and evaluated at any configurations.

    Built for particle filters: the particles change only when they are resampled, while every
    measurement needs their tool points at one more configuration.

    Parameters
    ----------
    parameters : array of shape (n_robots, n_parameters)
        Geometric parameter vectors in the order of ``Robot.parameter_names()``.
    n_joints : int
    """

    def __init__(self, parameters: ArrayLike, n_joints: int) -> None:
        P = np.asarray(parameters, dtype=np.float64)
        lay = geometry_layout(n_joints)
        if P.ndim != 2 or P.shape[1] != lay["beta"].stop:
            raise ValueError(
                f"parameters must have shape (n_robots, {lay['beta'].stop}), got {P.shape}"
            )
        base = P[:, lay["base"]]
        self._args = (
            *(np.ascontiguousarray(P[:, lay[f]]) for f in ("alpha", "a", "theta", "d", "beta")),
            rpy_matrices(base[:, 3:6]),
            np.ascontiguousarray(base[:, 0:3]),
            np.ascontiguousarray(P[:, lay["tool"]]),
        )
        self.n_robots = P.shape[0]

    def tool_points(self, q: ArrayLike) -> FloatArray:
        """Tool points at ``q``, shape (n_robots, n_poses, 3), mm.

        ``q`` (rad) is (n_poses, n), the same configurations for every robot, or
        (n_robots, n_poses, n), each robot at its own (e.g. joints deflected by its own
        compliance).
        """
        qa = np.asarray(q, dtype=np.float64)
        qa = np.ascontiguousarray(qa[None] if qa.ndim < 3 else qa).reshape(
            qa.shape[0] if qa.ndim == 3 else 1, -1, qa.shape[-1]
        )
        if qa.shape[0] not in (1, self.n_robots):
            raise ValueError(f"q holds {qa.shape[0]} sets of configurations for "
                             f"{self.n_robots} robots")  # fmt: skip
        out = np.empty((self.n_robots, qa.shape[1], 3))
        _kernels.tool_points_many(*self._args, qa, out)
        return out
