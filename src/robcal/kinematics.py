"""Batched forward kinematics of an MDH chain and the analytic Jacobian of the tool point.

Shapes: ``q`` is ``(n_poses, n_joints)`` in rad; transforms are ``(n_poses, 4, 4)``; points are
``(n_poses, 3)`` in mm; the parameter Jacobian is ``(n_poses, 3, n_parameters)`` with columns in the
order of :meth:`robcal.robot.Robot.parameter_names`.

The chain is composed column by column: a frame is three unit axes ``X, Y, Z`` of shape
``(n_poses, 3)`` and an origin ``o``. Joint ``i`` turns frame ``i-1`` by ``alpha[i-1]`` about ``X``,
moves it ``a[i-1]`` along ``X``, turns it by ``theta[i] + q[i]`` about the new ``Z`` and moves it
``d[i]`` along ``Z``. The only loop is over joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


def base_transform(robot: Robot) -> FloatArray:
    """The world-from-frame-0 transform of ``robot``, shape (4, 4), mm."""
    world_T_0 = np.eye(4)
    world_T_0[:3, :3] = rpy_matrix(*robot.base[3:])
    world_T_0[:3, 3] = robot.base[:3]
    return world_T_0


@dataclass(frozen=True)
class Chain:
    """Every frame of a batch of configurations, in the world frame.

    Attributes
    ----------
    x_prev, o_prev : arrays of shape (n_joints, n_poses, 3)
        X axis and origin of frame ``i-1`` for joint ``i`` (frame 0 for joint 1).
    z, o : arrays of shape (n_joints, n_poses, 3)
        Z axis (the joint axis) and origin of frame ``i``.
    flange_R : array of shape (n_poses, 3, 3)
        Orientation of the flange frame ``n``.
    flange_o : array of shape (n_poses, 3)
        Origin of the flange frame (mm).
    """

    x_prev: FloatArray
    o_prev: FloatArray
    z: FloatArray
    o: FloatArray
    flange_R: FloatArray
    flange_o: FloatArray


def _compose(robot: Robot, q: FloatArray, keep: bool) -> Chain:
    n_poses, n = q.shape
    R0 = rpy_matrix(*robot.base[3:])
    X = np.broadcast_to(R0[:, 0], (n_poses, 3))
    Y = np.broadcast_to(R0[:, 1], (n_poses, 3))
    Z = np.broadcast_to(R0[:, 2], (n_poses, 3))
    o = np.broadcast_to(robot.base[:3], (n_poses, 3))
    if keep:
        x_prev = np.empty((n, n_poses, 3))
        o_prev = np.empty((n, n_poses, 3))
        z_all = np.empty((n, n_poses, 3))
        o_all = np.empty((n, n_poses, 3))
    angles = q + robot.theta
    cos_t = np.cos(angles)
    sin_t = np.sin(angles)
    for j in range(n):
        if keep:
            x_prev[j] = X
            o_prev[j] = o
        ca, sa = np.cos(robot.alpha[j]), np.sin(robot.alpha[j])
        # Rot(x, alpha): X stays, Y and Z turn.
        Y1 = ca * Y + sa * Z
        Z = ca * Z - sa * Y
        o = o + robot.a[j] * X
        # Rot(z, theta + q): X and Y turn, Z stays.
        c = cos_t[:, j : j + 1]
        s = sin_t[:, j : j + 1]
        X, Y = c * X + s * Y1, c * Y1 - s * X
        o = o + robot.d[j] * Z
        if keep:
            z_all[j] = Z
            o_all[j] = o
    flange_R = np.stack([X, Y, Z], axis=-1)
    if not keep:
        empty = np.empty((0, n_poses, 3))
        return Chain(empty, empty, empty, empty, flange_R, np.asarray(o))
    return Chain(x_prev, o_prev, z_all, o_all, flange_R, np.asarray(o))


def chain(robot: Robot, q: ArrayLike) -> Chain:
    """Every joint frame for a batch of configurations ``q`` (n_poses, n_joints), rad."""
    return _compose(robot, robot.check_configurations(q), keep=True)


def forward(robot: Robot, q: ArrayLike) -> FloatArray:
    """World-from-flange transforms, shape ``(n_poses, 4, 4)``, mm.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    """
    qa = robot.check_configurations(q)
    ch = _compose(robot, qa, keep=False)
    T = np.zeros((qa.shape[0], 4, 4))
    T[:, :3, :3] = ch.flange_R
    T[:, :3, 3] = ch.flange_o
    T[:, 3, 3] = 1.0
    return T


def _tool_point(ch: Chain, tool: FloatArray) -> FloatArray:
    return ch.flange_o + ch.flange_R @ tool


def tool_points(robot: Robot, q: ArrayLike) -> FloatArray:
    """World coordinates of the tool point, shape ``(n_poses, 3)``, mm."""
    ch = _compose(robot, robot.check_configurations(q), keep=False)
    return _tool_point(ch, robot.tool)


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    """Cross product over the last axis (faster than ``np.cross`` for small last axes)."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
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
    ``d[i]`` moves it along ``Z[i]``. Base angles turn about the world axes of the fixed-angle
    factorisation, the base translation moves every point by itself, and the tool point moves along
    the flange axes.
    """
    qa = robot.check_configurations(q)
    n_poses, n = qa.shape
    ch = _compose(robot, qa, keep=True)
    p = _tool_point(ch, robot.tool)
    J = np.empty((robot.n_parameters, n_poses, 3))
    J[0:n] = _cross(ch.x_prev, p - ch.o_prev)
    J[n : 2 * n] = ch.x_prev
    J[2 * n : 3 * n] = _cross(ch.z, p - ch.o)
    J[3 * n : 4 * n] = ch.z
    k = 4 * n
    J[k : k + 3] = 0.0
    J[k, :, 0] = 1.0
    J[k + 1, :, 1] = 1.0
    J[k + 2, :, 2] = 1.0
    ry, rz = robot.base[4], robot.base[5]
    rel = p - robot.base[:3]
    ez = np.array([0.0, 0.0, 1.0])
    ey_turned = rpy_matrix(0.0, 0.0, rz)[:, 1]
    ex_turned = rpy_matrix(0.0, ry, rz)[:, 0]
    J[k + 3] = _cross(ex_turned, rel)
    J[k + 4] = _cross(ey_turned, rel)
    J[k + 5] = _cross(ez, rel)
    J[k + 6 : k + 9] = np.moveaxis(ch.flange_R, -1, 0)
    return p, np.moveaxis(J, 0, -1)
