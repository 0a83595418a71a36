"""Compiled per-pose loops behind :mod:`robcal.kinematics` (numba, float64, no fast-math).

Each kernel writes into arrays its caller allocated. Arguments: MDH arrays ``alpha, a, theta, d``
of shape (n,), the base rotation ``R0`` (3, 3) and translation ``t0`` (3,), the tool point (3,)
and joint angles ``q`` (n_poses, n). Not part of the public API.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

_JIT: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(**_JIT, inline="always")
def _frames(alpha, a, theta, d, R0, t0, qi, ca, sa, cb, sb, F, keep, xp, op, zs, os, ym, om):  # type: ignore[no-untyped-def]
    """Compose one pose: flange axes into F[:, 0..2] and origin into F[:, 3].

    With ``keep``, also the X axis and origin before each joint (xp, op, shape (n, 3)), the Z
    axis and origin after it (zs, os), and the Y axis and origin about which its beta turns
    (ym, om), which the Jacobian needs. ``cb, sb`` are cos and sin of beta.
    """
    n = alpha.shape[0]
    x0, x1, x2 = R0[0, 0], R0[1, 0], R0[2, 0]
    y0, y1, y2 = R0[0, 1], R0[1, 1], R0[2, 1]
    z0, z1, z2 = R0[0, 2], R0[1, 2], R0[2, 2]
    o0, o1, o2 = t0[0], t0[1], t0[2]
    for j in range(n):
        if keep:
            xp[j, 0], xp[j, 1], xp[j, 2] = x0, x1, x2
            op[j, 0], op[j, 1], op[j, 2] = o0, o1, o2
        o0 += a[j] * x0
        o1 += a[j] * x1
        o2 += a[j] * x2
        c = ca[j]
        s = sa[j]
        w0 = c * y0 + s * z0
        w1 = c * y1 + s * z1
        w2 = c * y2 + s * z2
        z0, z1, z2 = c * z0 - s * y0, c * z1 - s * y1, c * z2 - s * y2
        if keep:
            ym[j, 0], ym[j, 1], ym[j, 2] = w0, w1, w2
            om[j, 0], om[j, 1], om[j, 2] = o0, o1, o2
        if sb[j] != 0.0:  # Rot(y, beta): X and Z turn about the new Y (w)
            c = cb[j]
            s = sb[j]
            x0, x1, x2, z0, z1, z2 = (
                c * x0 - s * z0, c * x1 - s * z1, c * x2 - s * z2,
                s * x0 + c * z0, s * x1 + c * z1, s * x2 + c * z2,
            )  # fmt: skip
        ang = qi[j] + theta[j]
        ct = np.cos(ang)
        st = np.sin(ang)
        x0, x1, x2, y0, y1, y2 = (
            ct * x0 + st * w0, ct * x1 + st * w1, ct * x2 + st * w2,
            ct * w0 - st * x0, ct * w1 - st * x1, ct * w2 - st * x2,
        )  # fmt: skip
        o0 += d[j] * z0
        o1 += d[j] * z1
        o2 += d[j] * z2
        if keep:
            zs[j, 0], zs[j, 1], zs[j, 2] = z0, z1, z2
            os[j, 0], os[j, 1], os[j, 2] = o0, o1, o2
    F[0, 0], F[1, 0], F[2, 0] = x0, x1, x2
    F[0, 1], F[1, 1], F[2, 1] = y0, y1, y2
    F[0, 2], F[1, 2], F[2, 2] = z0, z1, z2
    F[0, 3], F[1, 3], F[2, 3] = o0, o1, o2


@njit(**_JIT)
def forward(alpha, a, theta, d, beta, R0, t0, q, out):  # type: ignore[no-untyped-def]
    """World-from-flange transforms into ``out`` (n_poses, 4, 4)."""
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    cb = np.cos(beta)
    sb = np.sin(beta)
    none = np.empty((0, 3))
    for i in range(q.shape[0]):
        _frames(alpha, a, theta, d, R0, t0, q[i], ca, sa, cb, sb, out[i], False,
                none, none, none, none, none, none)  # fmt: skip
        out[i, 3, 0] = 0.0
        out[i, 3, 1] = 0.0
        out[i, 3, 2] = 0.0
        out[i, 3, 3] = 1.0


@njit(**_JIT)
def tool_points(alpha, a, theta, d, beta, R0, t0, tool, q, out):  # type: ignore[no-untyped-def]
    """Tool points into ``out`` (n_poses, 3)."""
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    cb = np.cos(beta)
    sb = np.sin(beta)
    none = np.empty((0, 3))
    F = np.empty((3, 4))
    for i in range(q.shape[0]):
        _frames(alpha, a, theta, d, R0, t0, q[i], ca, sa, cb, sb, F, False,
                none, none, none, none, none, none)  # fmt: skip
        for r in range(3):
            out[i, r] = F[r, 3] + F[r, 0] * tool[0] + F[r, 1] * tool[1] + F[r, 2] * tool[2]


@njit(**_JIT, inline="always")
def _mdh_columns(Ji, p, xp, op, zs, os, n, c_al, c_a, c_th, c_d):  # type: ignore[no-untyped-def]
    """The alpha, a, theta and d columns of one pose's point Jacobian ``Ji`` (3, P).

    ``p`` (3,) is the tool point; ``xp, op, zs, os`` (n, 3) are the frames :func:`_frames` keeps.
    """
    for j in range(n):
        # alpha[j]: turn about X_prev through o_prev; a[j]: along X_prev.
        v0 = p[0] - op[j, 0]
        v1 = p[1] - op[j, 1]
        v2 = p[2] - op[j, 2]
        Ji[0, c_al + j] = xp[j, 1] * v2 - xp[j, 2] * v1
        Ji[1, c_al + j] = xp[j, 2] * v0 - xp[j, 0] * v2
        Ji[2, c_al + j] = xp[j, 0] * v1 - xp[j, 1] * v0
        Ji[0, c_a + j] = xp[j, 0]
        Ji[1, c_a + j] = xp[j, 1]
        Ji[2, c_a + j] = xp[j, 2]
        # theta[j+1]: turn about Z through o; d[j+1]: along Z.
        v0 = p[0] - os[j, 0]
        v1 = p[1] - os[j, 1]
        v2 = p[2] - os[j, 2]
        Ji[0, c_th + j] = zs[j, 1] * v2 - zs[j, 2] * v1
        Ji[1, c_th + j] = zs[j, 2] * v0 - zs[j, 0] * v2
        Ji[2, c_th + j] = zs[j, 0] * v1 - zs[j, 1] * v0
        Ji[0, c_d + j] = zs[j, 0]
        Ji[1, c_d + j] = zs[j, 1]
        Ji[2, c_d + j] = zs[j, 2]


@njit(**_JIT, inline="always")
def _base_columns(Ji, p, t0, base_axes, c_b):  # type: ignore[no-untyped-def]
    """The six base columns (x, y, z, rx, ry, rz) of one pose's point Jacobian ``Ji`` (3, P).

    ``p`` (3,) is the tool point, ``t0`` (3,) the base translation, ``base_axes`` (3, 3) the
    world axes of rx, ry, rz as rows.
    """
    for r in range(3):
        for c in range(3):
            Ji[r, c_b + c] = 1.0 if r == c else 0.0
    v0 = p[0] - t0[0]
    v1 = p[1] - t0[1]
    v2 = p[2] - t0[2]
    for c in range(3):
        e0, e1, e2 = base_axes[c, 0], base_axes[c, 1], base_axes[c, 2]
        Ji[0, c_b + 3 + c] = e1 * v2 - e2 * v1
        Ji[1, c_b + 3 + c] = e2 * v0 - e0 * v2
        Ji[2, c_b + 3 + c] = e0 * v1 - e1 * v0


@njit(**_JIT, inline="always")
def _tool_columns(Ji, F, c_t):  # type: ignore[no-untyped-def]
    """The three tool columns of ``Ji`` (3, P): the flange axes, columns 0..2 of ``F`` (3, 4)."""
    for r in range(3):
        for c in range(3):
            Ji[r, c_t + c] = F[r, c]


@njit(**_JIT, inline="always")
def _beta_columns(Ji, p, ym, om, n, c_be):  # type: ignore[no-untyped-def]
    """The beta columns of one pose's point Jacobian ``Ji`` (3, P) at tool point ``p`` (3,).

    ``ym, om`` (n, 3) are the Y axes and origins about which each beta turns.
    """
    for j in range(n):
        # beta[j]: turn about the Y axis after alpha[j] through the origin after a[j].
        v0 = p[0] - om[j, 0]
        v1 = p[1] - om[j, 1]
        v2 = p[2] - om[j, 2]
        Ji[0, c_be + j] = ym[j, 1] * v2 - ym[j, 2] * v1
        Ji[1, c_be + j] = ym[j, 2] * v0 - ym[j, 0] * v2
        Ji[2, c_be + j] = ym[j, 0] * v1 - ym[j, 1] * v0


@njit(**_JIT, inline="always")
def _angular_columns(Jri, Rfi, F, xp, zs, ym, base_axes, n, c_al, c_th, c_be, c_b):  # type: ignore[no-untyped-def]
    """One pose's flange rotation into ``Rfi`` (3, 3) and angular Jacobian into ``Jri`` (3, P).

    Each angle's column is the world axis it turns about (``xp``, ``zs``, ``ym`` (n, 3) for
    alpha, theta, beta; rows of ``base_axes`` (3, 3) for rx, ry, rz); all others are zero.
    """
    for r in range(3):
        for c in range(3):
            Rfi[r, c] = F[r, c]
        for c in range(Jri.shape[1]):
            Jri[r, c] = 0.0
        for j in range(n):
            Jri[r, c_al + j] = xp[j, r]
            Jri[r, c_th + j] = zs[j, r]
            Jri[r, c_be + j] = ym[j, r]
        for c in range(3):
            Jri[r, c_b + 3 + c] = base_axes[c, r]


@njit(**_JIT)
def tool_point_jacobian(  # type: ignore[no-untyped-def]
    alpha, a, theta, d, beta, R0, t0, tool, base_axes, cols, q, points, J, Jr, Rf
):
    """Tool points into ``points`` (n_poses, 3) and their Jacobian into ``J`` (n_poses, 3, P).

    ``cols`` (7,) holds the first column of each geometric block in ``J``: alpha, a, theta, d,
    base (x, y, z, rx, ry, rz), tool (x, y, z), beta (see ``robcal.robot.geometry_layout``).
    ``base_axes`` (3, 3) holds, as rows, the world axes the base angles rx, ry, rz turn about.
    If ``Jr`` has rows, it receives the flange's angular Jacobian (world-frame rotation axis of
    each parameter, zero for lengths) and ``Rf`` the flange rotations (n_poses, 3, 3).
    """
    rot = Jr.shape[0] > 0
    c_al, c_a, c_th, c_d = cols[0], cols[1], cols[2], cols[3]
    c_b, c_t, c_be = cols[4], cols[5], cols[6]
    n_poses, n = q.shape
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    cb = np.cos(beta)
    sb = np.sin(beta)
    xp = np.empty((n, 3))
    op = np.empty((n, 3))
    zs = np.empty((n, 3))
    os = np.empty((n, 3))
    ym = np.empty((n, 3))
    om = np.empty((n, 3))
    F = np.empty((3, 4))
    p = np.empty(3)
    for i in range(n_poses):
        _frames(alpha, a, theta, d, R0, t0, q[i], ca, sa, cb, sb, F, True, xp, op, zs, os, ym, om)
        for r in range(3):
            p[r] = F[r, 3] + F[r, 0] * tool[0] + F[r, 1] * tool[1] + F[r, 2] * tool[2]
            points[i, r] = p[r]
        _mdh_columns(J[i], p, xp, op, zs, os, n, c_al, c_a, c_th, c_d)
        _base_columns(J[i], p, t0, base_axes, c_b)
        _tool_columns(J[i], F, c_t)
        _beta_columns(J[i], p, ym, om, n, c_be)
        if rot:
            _angular_columns(Jr[i], Rf[i], F, xp, zs, ym, base_axes, n, c_al, c_th, c_be, c_b)


@njit(**_JIT)
def tool_points_many(alpha, a, theta, d, beta, R0, t0, tool, q, out):  # type: ignore[no-untyped-def]
    """Tool points of many robots at the same configurations: one robot per row.

    ``alpha, a, theta, d, beta`` are (n_robots, n), ``R0`` (n_robots, 3, 3), ``t0`` and ``tool``
    (n_robots, 3), ``q`` (n_sets, n_poses, n) with ``n_sets`` 1 (the same configurations for
    every robot) or ``n_robots`` (each robot its own); ``out`` is (n_robots, n_poses, 3).
    """
    n_robots = alpha.shape[0]
    n = alpha.shape[1]
    none = np.empty((0, 3))
    F = np.empty((3, 4))
    ca = np.empty(n)
    sa = np.empty(n)
    cb = np.empty(n)
    sb = np.empty(n)
    for r in range(n_robots):
        for j in range(n):
            ca[j] = np.cos(alpha[r, j])
            sa[j] = np.sin(alpha[r, j])
            cb[j] = np.cos(beta[r, j])
            sb[j] = np.sin(beta[r, j])
        tx, ty, tz = tool[r, 0], tool[r, 1], tool[r, 2]
        qr = q[r] if q.shape[0] > 1 else q[0]
        for i in range(qr.shape[0]):
            _frames(alpha[r], a[r], theta[r], d[r], R0[r], t0[r], qr[i], ca, sa, cb, sb, F, False,
                    none, none, none, none, none, none)  # fmt: skip
            for c in range(3):
                out[r, i, c] = F[c, 3] + F[c, 0] * tx + F[c, 1] * ty + F[c, 2] * tz
