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

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal import _kernels
from robcal.errors import InputError
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def rpy_matrix(rx: float, ry: float, rz: float) -> FloatArray:
    """Rotation ``Rz(rz) Ry(ry) Rx(rx)`` (fixed axes x, then y, then z), shape (3, 3)."""
    cx, sx = np.cos(rx), np.sin(rx)
    cy, sy = np.cos(ry), np.sin(ry)
    cz, sz = np.cos(rz), np.sin(rz)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    rot_y = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rot_z = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(rot_z @ rot_y @ rot_x, dtype=np.float64)


#: cos(pitch) below which a rotation counts as at gimbal lock (yaw set to 0).
_LOCK = 8 * np.finfo(np.float64).eps


def rpy_from_matrix(rotation: ArrayLike) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad) of a rotation matrix, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    The inverse of :func:`robcal.kinematics.rpy_matrix` (fixed axes x, then y, then z).

    Parameters
    ----------
    rotation : array of shape (3, 3)
        A proper rotation matrix.

    Returns
    -------
    roll, pitch, yaw : float
        Angles in rad; ``pitch`` in ``[-pi/2, pi/2]``, ``roll`` and ``yaw`` in ``[-pi, pi]``.

    Raises
    ------
    InputError
        If ``rotation`` is not a finite 3x3 rotation matrix (to 1e-9).

    Notes
    -----
    The yaw is taken first, from the first column, and removed: ``M = Rz(yaw)^T R`` is then
    ``Ry(pitch) Rx(roll)`` and pitch and roll are read from entries of ``M`` whose sizes stay
    near 1. Near the gimbal lock (``pitch = +-pi/2``) the yaw is poorly determined, but the roll
    is computed from it, so the product of the three rotations still equals ``R`` to round-off.
    At the lock itself (``cos(pitch)`` below ``8 eps``) the yaw is set to 0 and the roll takes
    the whole rotation about the common axis; the rest of the rotation is unchanged, so the result
    still reproduces ``R`` to about ``1e-15``.
    """
    R = np.asarray(rotation, dtype=np.float64)
    if R.shape != (3, 3):
        raise InputError(f"rotation has shape {R.shape}, expected (3, 3)")
    if not np.all(np.isfinite(R)):
        raise InputError("rotation holds a value that is not finite")
    if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-9 or np.linalg.det(R) <= 0.0:
        raise InputError("rotation is not a proper rotation matrix (R^T R = I, det R = +1)")
    # At (or within round-off of) the lock the first column is (0, 0, -+1): put the whole
    # rotation about the common axis into the roll.
    yaw = 0.0 if math.hypot(R[0, 0], R[1, 0]) < _LOCK else math.atan2(R[1, 0], R[0, 0])
    cz, sz = math.cos(yaw), math.sin(yaw)
    # M = Rz(yaw)^T R = [[cy, sy sx, sy cx], [0, cx, -sx], [-sy, cy sx, cy cx]]
    m00 = math.hypot(R[0, 0], R[1, 0])  # = cz R00 + sz R10 = cos(pitch) >= 0
    m11 = -sz * R[0, 1] + cz * R[1, 1]
    m12 = -sz * R[0, 2] + cz * R[1, 2]
    pitch = math.atan2(-R[2, 0], m00)
    roll = math.atan2(-m12, m11)
    return roll, pitch, yaw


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
    _kernels.tool_point_jacobian(
        *_args(robot), robot.tool, _base_axes(robot), qa, points, J, none, np.empty((0, 3, 3))
    )
    return points, J


def _base_axes(robot: Robot) -> FloatArray:
    _, ry, rz = robot.base[3:]
    return np.stack(
        [rpy_matrix(0.0, ry, rz)[:, 0], rpy_matrix(0.0, 0.0, rz)[:, 1], np.array([0.0, 0.0, 1.0])]
    )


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
    _kernels.tool_point_jacobian(*_args(robot), robot.tool, _base_axes(robot), qa, points, J,
                                 Jr, Rf)  # fmt: skip
    return points, Rf, J, Jr


def rpy_matrices(angles: ArrayLike) -> FloatArray:
    """Rotations ``Rz Ry Rx`` for rows of ``angles`` (n, 3) = (rx, ry, rz); shape (n, 3, 3)."""
    ang = np.asarray(angles, dtype=np.float64).reshape(-1, 3)
    cx, cy, cz = np.cos(ang).T
    sx, sy, sz = np.sin(ang).T
    R = np.empty((ang.shape[0], 3, 3))
    R[:, 0, 0] = cz * cy
    R[:, 0, 1] = cz * sy * sx - sz * cx
    R[:, 0, 2] = cz * sy * cx + sz * sx
    R[:, 1, 0] = sz * cy
    R[:, 1, 1] = sz * sy * sx + cz * cx
    R[:, 1, 2] = sz * sy * cx - cz * sx
    R[:, 2, 0] = -sy
    R[:, 2, 1] = cy * sx
    R[:, 2, 2] = cy * cx
    return R


class ManyRobots:
    """Many parameter vectors of one chain, prepared once and evaluated at any configurations.

    Built for particle filters: the particles change only when they are resampled, while every
    measurement needs their tool points at one more configuration.

    Parameters
    ----------
    parameters : array of shape (n_robots, 5 n + 9)
        Geometric parameter vectors in the order of ``Robot.parameter_names()``.
    n_joints : int
    """

    def __init__(self, parameters: ArrayLike, n_joints: int) -> None:
        P = np.asarray(parameters, dtype=np.float64)
        n = n_joints
        if P.ndim != 2 or P.shape[1] != 5 * n + 9:
            raise ValueError(f"parameters must have shape (n_robots, {5 * n + 9}), got {P.shape}")
        self._args = (
            np.ascontiguousarray(P[:, 0:n]),
            np.ascontiguousarray(P[:, n : 2 * n]),
            np.ascontiguousarray(P[:, 2 * n : 3 * n]),
            np.ascontiguousarray(P[:, 3 * n : 4 * n]),
            np.ascontiguousarray(P[:, 4 * n + 9 :]),
            rpy_matrices(P[:, 4 * n + 3 : 4 * n + 6]),
            np.ascontiguousarray(P[:, 4 * n : 4 * n + 3]),
            np.ascontiguousarray(P[:, 4 * n + 6 : 4 * n + 9]),
        )
        self.n_robots = P.shape[0]

    def tool_points(self, q: ArrayLike) -> FloatArray:
        """Tool points at ``q`` (n_poses, n), rad; shape (n_robots, n_poses, 3), mm."""
        qa = np.ascontiguousarray(np.atleast_2d(q), dtype=np.float64)
        out = np.empty((self.n_robots, qa.shape[0], 3))
        _kernels.tool_points_many(*self._args, qa, out)
        return out
