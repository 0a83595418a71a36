"""Gravity torques of a serial robot: what its links' and payload's weight does to each joint.

Frames are robcal's MDH frames (:mod:`robcal.robot`): frame ``i`` moves with joint ``i``, its
``z`` axis is joint ``i``'s axis and its origin lies on it; it is reached from frame ``i-1`` by
``Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(y, beta[i-1]) Rot(z, theta[i] + q[i]) Trans(z, d[i])``
and frame 0 from the world by ``robot.base``. Frame ``n`` is the flange.

Masses are in kg, centres of mass in mm in the frame of their own link (a :class:`LinkMass` per
link, ``masses[i]`` for the body that joint ``i + 1`` turns), the payload's in the flange frame
(:class:`Payload`), gravity in m/s^2 in the world frame (:data:`GRAVITY`: ``-z``). The torque
gravity exerts about joint ``j``'s axis (positive about ``+z_j``, N m) sums the bodies beyond it::

    tau_j = z_j . sum_{k >= j} (r_k - o_j) x (m_k g)        (r, o in metres)

which is ``-dV/dq_j`` of the potential energy ``V = -sum_k m_k g . r_k``. With the total mass
``M_j`` and first moment ``S_j = sum_k m_k r_k`` beyond joint ``j`` it is
``z_j . ((S_j - M_j o_j) x g)``: one pass over the joints, vectorized over poses.

A *lumped* model (:func:`lumped_masses`) stands in where a robot's link masses are not
published: each link's mass sits at one stated point (by default the middle of the segment from
its joint's origin to the next one). It gets the torques of the payload right, and the links'
only roughly: what it cannot represent is how each link's own weight is distributed about the
axes (its true centre of mass, often offset across the link), so compliance estimated with it
absorbs the difference between the true and the lumped weight moment -- the ``c_j`` are then
effective values for the links' weight as modelled, not the joints' true stiffness. With the
payload only (no link masses at all), a compliance estimate absorbs the links' whole weight
moment wherever it correlates with the payload's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal import _kernels
from robcal.errors import InputError
from robcal.masses import GRAVITY as GRAVITY  # the mass data, re-exported
from robcal.masses import LinkMass as LinkMass
from robcal.masses import Payload as Payload
from robcal.masses import finite_point
from robcal.robot import Robot
from robcal.rotations import rpy_matrix

FloatArray = NDArray[np.float64]

#: Metres per millimetre: torques are N m, lengths inside robcal mm.
_M_PER_MM = 1e-3


def frames(robot: Robot, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """World rotations and origins of the MDH frames 1..n at the configurations ``q``.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).

    Returns
    -------
    rotations : array of shape (n_poses, n_joints, 3, 3)
        ``world_R_i``: columns are frame ``i``'s axes in the world frame.
    origins : array of shape (n_poses, n_joints, 3)
        ``o_i`` in the world frame (mm); frame ``n``'s is the flange.

    Frame ``i`` is the flange of the chain of the first ``i`` joints: the compiled forward
    kinematics of :mod:`robcal.kinematics` gives every frame, so that gravity and kinematics
    share one composition of the MDH transforms.
    """
    qa = np.ascontiguousarray(robot.check_configurations(q))
    n_poses, n = qa.shape
    R0 = rpy_matrix(*robot.base[3:])
    t0 = np.ascontiguousarray(robot.base[:3])
    rotations = np.empty((n_poses, n, 3, 3))
    origins = np.empty((n_poses, n, 3))
    T = np.empty((n_poses, 4, 4))
    for j in range(1, n + 1):  # frame j ends the chain of the first j joints
        _kernels.forward(robot.alpha[:j], robot.a[:j], robot.theta[:j], robot.d[:j],
                         robot.beta[:j], R0, t0, np.ascontiguousarray(qa[:, :j]), T)  # fmt: skip
        rotations[:, j - 1] = T[:, :3, :3]
        origins[:, j - 1] = T[:, :3, 3]
    return rotations, origins


def _per_pose_mass(payload_mass: ArrayLike, n_poses: int) -> FloatArray:
    m = np.asarray(payload_mass, dtype=np.float64)
    if m.ndim == 0:
        m = np.full(n_poses, float(m))
    if m.shape != (n_poses,):
        raise InputError(f"payload mass has shape {m.shape}; expected a number or ({n_poses},)")
    bad = np.flatnonzero(~np.isfinite(m) | (m < 0.0))
    if bad.size:
        k = int(bad[0])
        raise InputError(f"payload mass of pose {k} is {m[k]:g} kg; expected 0 kg or more")
    return m


def _per_pose_com(payload_com: ArrayLike | None, n_poses: int) -> FloatArray:
    if payload_com is None:
        return np.zeros((n_poses, 3))
    c = np.asarray(payload_com, dtype=np.float64)
    if c.shape == (3,):
        c = np.broadcast_to(c, (n_poses, 3))
    if c.shape != (n_poses, 3):
        raise InputError(f"payload centre of mass has shape {c.shape}; expected (3,) or "
                         f"({n_poses}, 3), mm in the flange frame")  # fmt: skip
    if not np.all(np.isfinite(c)):
        raise InputError("payload centre of mass holds a value that is not finite")
    return c


def gravity_torques(
    robot: Robot,
    q: ArrayLike,
    masses: Sequence[LinkMass] = (),
    payload_mass: ArrayLike = 0.0,
    payload_com: ArrayLike | None = None,
    gravity: ArrayLike = GRAVITY,
) -> FloatArray:
    """The torque gravity exerts about each joint axis, shape (n_poses, n_joints), N m.

    Parameters
    ----------
    robot : Robot
        The geometry (its MDH parameters, ``beta`` and base).
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    masses : sequence of LinkMass
        One per joint (``masses[i]`` is the body joint ``i + 1`` turns, its centre of mass in
        frame ``i + 1``), or empty for none.
    payload_mass : float or array of shape (n_poses,)
        kg.
    payload_com : array of shape (3,) or (n_poses, 3), optional
        The payload's centre of mass in the flange frame (mm); default the flange origin.
    gravity : array of shape (3,)
        m/s^2 in the world frame (default :data:`GRAVITY`).

    Returns
    -------
    array of shape (n_poses, n_joints)
        ``tau_j``, positive about ``+z_j``: the torque the joint's drive must resist (it holds
        the robot with ``-tau_j``). ``-dV/dq_j`` of the potential energy.
    """
    qa = robot.check_configurations(q)
    n_poses, n = qa.shape
    if len(masses) not in (0, n):
        raise InputError(f"{len(masses)} link masses for a robot of {n} joints; expected {n}")
    g = finite_point(gravity, "gravity")
    m_pay = _per_pose_mass(payload_mass, n_poses)
    c_pay = _per_pose_com(payload_com, n_poses)
    R, o = frames(robot, qa)
    # payload: the first moment (kg mm) and mass beyond every joint start with it
    S = m_pay[:, None] * (o[:, n - 1] + np.einsum("pij,pj->pi", R[:, n - 1], c_pay))
    M = m_pay.copy()
    tau = np.empty((n_poses, n))
    for j in range(n - 1, -1, -1):
        if masses:
            link = masses[j]
            S += link.mass * (o[:, j] + R[:, j] @ link.com)
            M += link.mass
        lever = (S - M[:, None] * o[:, j]) * _M_PER_MM  # kg m
        tau[:, j] = np.einsum("pi,pi->p", R[:, j, :, 2], np.cross(lever, g))
    return tau


def lumped_masses(
    robot: Robot, masses_kg: Sequence[float], at: float = 0.5
) -> tuple[LinkMass, ...]:
    """Link masses lumped at one point of each link, for robots whose mass data are unknown.

    Link ``i``'s mass sits the fraction ``at`` of the way from frame ``i``'s origin to frame
    ``i + 1``'s (both fixed in link ``i``: ``(a[i], 0, 0) + Rx(alpha[i]) Ry(beta[i]) (0, 0,
    d[i+1])`` in frame ``i``), the last link's at the flange origin. See the module notes for
    what such a model cannot represent.

    Parameters
    ----------
    robot : Robot
    masses_kg : sequence of float
        One mass per link (kg).
    at : float
        Where along each link (0: at its joint's origin, 1: at the next joint's).

    Returns
    -------
    tuple of LinkMass
    """
    n = robot.n_joints
    if len(masses_kg) != n:
        raise InputError(f"{len(masses_kg)} lumped masses for a robot of {n} joints")
    out = []
    for i in range(n):
        if i + 1 < n:
            ca, sa = math.cos(robot.alpha[i + 1]), math.sin(robot.alpha[i + 1])
            cb, sb = math.cos(robot.beta[i + 1]), math.sin(robot.beta[i + 1])
            d = robot.d[i + 1]
            # Rx(alpha) Ry(beta) (0, 0, d) = d (sb, -sa cb, ca cb)
            nxt = np.array([robot.a[i + 1] + sb * d, -sa * cb * d, ca * cb * d])
        else:
            nxt = np.zeros(3)
        out.append(LinkMass(float(masses_kg[i]), at * nxt))
    return tuple(out)
