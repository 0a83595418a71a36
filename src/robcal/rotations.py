"""Rotations: fixed-axis roll-pitch-yaw, their derivatives, and the SO(3) logarithm.

The one home of robcal's rotation helpers. The angle convention everywhere is fixed axes x, then
y, then z: ``R = Rz(rz) Ry(ry) Rx(rx)`` (URDF's rpy). Angles are in rad.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError

FloatArray = NDArray[np.float64]

#: cos(pitch) below which a rotation counts as at gimbal lock (yaw set to 0).
_LOCK = 8 * np.finfo(np.float64).eps


def rpy_matrix(rx: float, ry: float, rz: float) -> FloatArray:
    """Rotation ``Rz(rz) Ry(ry) Rx(rx)`` (fixed axes x, then y, then z), shape (3, 3)."""
    return np.asarray(rpy_matrices(np.array([rx, ry, rz], dtype=np.float64))[0])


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


def rpy_derivatives(rx: float, ry: float, rz: float) -> FloatArray:
    """``d R / d (rx, ry, rz)`` for ``R = Rz Ry Rx``, shape (3, 3, 3): one matrix per angle."""
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    dRx = np.array([[0, 0, 0], [0, -sx, -cx], [0, cx, -sx]])
    dRy = np.array([[-sy, 0, cy], [0, 0, 0], [-cy, 0, -sy]])
    dRz = np.array([[-sz, -cz, 0], [cz, -sz, 0], [0, 0, 0]])
    return np.stack([Rz @ Ry @ dRx, Rz @ dRy @ Rx, dRz @ Ry @ Rx])


def rpy_axes(ry: float, rz: float) -> FloatArray:
    """The world axes (rows, shape (3, 3)) about which ``rx``, ``ry`` and ``rz`` turn ``R``.

    A small change of ``rx`` turns ``Rz Ry Rx`` about ``Rz Ry x``; of ``ry`` about ``Rz y``; of
    ``rz`` about ``z``.
    """
    return np.stack(
        [rpy_matrix(0.0, ry, rz)[:, 0], rpy_matrix(0.0, 0.0, rz)[:, 1], np.array([0.0, 0.0, 1.0])]
    )


def rpy_from_matrix(rotation: ArrayLike) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad) of a rotation matrix, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    The inverse of :func:`rpy_matrix`.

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


def hat(v: ArrayLike) -> FloatArray:
    """Skew matrices of vectors (..., 3) -> (..., 3, 3): ``hat(v) @ u = v x u``."""
    a = np.asarray(v, dtype=np.float64)
    out = np.zeros((*a.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -a[..., 2], a[..., 1]
    out[..., 1, 0], out[..., 1, 2] = a[..., 2], -a[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -a[..., 1], a[..., 0]
    return out


def rotation_log(R: ArrayLike) -> FloatArray:
    """Rotation vectors (..., 3), rad, of rotation matrices (..., 3, 3): axis times angle.

    The SO(3) logarithm, with angles in ``[0, pi]`` (scipy's quaternion route, accurate near 0
    and near pi alike).
    """
    from scipy.spatial.transform import Rotation

    M = np.asarray(R, dtype=np.float64)
    flat = M.reshape(-1, 3, 3)
    return np.asarray(Rotation.from_matrix(flat).as_rotvec().reshape(*M.shape[:-2], 3))


def left_jacobian_inverse(e: ArrayLike) -> FloatArray:
    """``J_l(e)^-1`` (..., 3, 3): how ``log(exp(u x) exp(e x))`` moves with a small ``u``."""
    ev = np.asarray(e, dtype=np.float64)
    theta = np.linalg.norm(ev, axis=-1)[..., None, None]
    E = hat(ev)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0,
        1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(np.where(small, 1.0, safe))),
    )
    return np.asarray(np.eye(3) - 0.5 * E + coef * (E @ E))
