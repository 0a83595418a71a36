"""How wide the tolerance prior is, as far as the data can tell: MacKay's evidence.

The tolerances of a robot file say how large a parameter's error *may* be, and the MAP fit
treats each as the standard deviation of that error. A robot built better than its tolerances
(the paper's Table 2 errors are a fifth of the ER20's: 0.22 tolerances RMS) is then pulled
toward the data harder than its errors warrant, along every direction the data determine but
poorly. That costs little when the data explain the robot (every direction determined), and a
great deal when a smooth error the model lacks biases the one or two directions a small
campaign does determine: the fit moves them by a full tolerance's worth of shrinkage.

This module scales every tolerance by one common factor ``s`` in ``(0, 1]``, the one that
maximizes the marginal likelihood (the *evidence*) of the readings under the linearized model:
the fixed point ``s^2 = |z|^2 / gamma`` of MacKay's re-estimation, with ``z`` the MAP's errors
in tolerances and ``gamma = sum(1 - C_ii / (s t_i)^2)`` the number of parameters the data
determine (``C`` the posterior covariance at ``s``). In one determined direction with
least-squares estimate ``b`` (in tolerances) and data information ``lam`` this is
``s^2 = b^2 - 1 / lam``: an estimate within its own noise (``lam b^2 < 1``) leaves the
parameters at their reference values, and a significant one moves them by what it shows beyond
the noise. The tolerances cap the scale (``s <= 1``, a uniform
hyperprior up to the stated tolerance): the data may say the robot is better built than stated,
never that the prior should be wider. Where every direction is determined (a campaign over the
joint limits) the data outweigh any such prior and nothing changes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: The smallest scale: the parameters with a tolerance then stay at their reference values.
SCALE_FLOOR = 1e-3
#: Points of the grid on log(s) that brackets the largest root, and bisection steps within it.
GRID = 24
STEPS = 56


def _scale_gap(
    normal: FloatArray, rhs: FloatArray, rows: IntArray, prior: FloatArray, s: float
) -> float:
    """``|z|^2 / gamma - s^2`` for the linear problem at scale ``s`` (see :func:`prior_scale`)."""
    n = normal.shape[0]
    D = np.zeros(n)
    D[rows] = (prior / s) ** 2
    A = normal + np.diag(D)
    try:
        x = np.linalg.solve(A, rhs)
        C = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return -(s**2)
    z = prior * x[rows]
    gamma = float(np.sum(1.0 - np.diag(C)[rows] * (prior / s) ** 2))
    if gamma <= 1e-12:
        return -(s**2)
    return float(np.sum(z**2)) / gamma - s**2


def prior_scale(
    A: FloatArray,
    b: FloatArray,
    noise: float,
    rows: IntArray,
    weights: FloatArray,
    delta: FloatArray,
) -> float:
    """The evidence's common scale of the tolerances, in ``[SCALE_FLOOR, 1]``.

    Parameters
    ----------
    A, b : arrays (k, n) and (k,)
        The readings' linearized residual at ``delta`` is ``A dx + b`` (the Jacobian and the
        residual, or a triangular factor of them), in the readings' units.
    noise : float
        The standard deviation of one reading the fit whitens by.
    rows : array of int
        The free parameters that have a tolerance.
    weights : array
        ``1 / tolerance`` of each (the prior's rows at scale 1).
    delta : array (n,)
        The point of linearization (the MAP estimate at scale 1).

    Returns
    -------
    float
        1 when the data ask for no narrower prior (or cannot say), :data:`SCALE_FLOOR` when the
        estimate lies within its noise in every direction, else the largest root of
        ``|z|^2 / gamma = s^2`` (a grid on ``log s``, then bisection).
    """
    if rows.size == 0:
        return 1.0
    Aw = np.asarray(A, dtype=np.float64) / noise
    # In absolute errors x = delta + dx: the readings' residual is Aw x - (Aw delta - b / noise).
    rhs_vec = Aw @ delta - np.asarray(b, dtype=np.float64) / noise
    normal, rhs = Aw.T @ Aw, Aw.T @ rhs_vec
    w = np.asarray(weights, dtype=np.float64)
    if _scale_gap(normal, rhs, rows, w, 1.0) >= 0.0:
        return 1.0
    if _scale_gap(normal, rhs, rows, w, SCALE_FLOOR) <= 0.0:
        return SCALE_FLOOR
    # The largest root: step down from s = 1 to the first sign change, then bisect there.
    grid = np.linspace(0.0, np.log(SCALE_FLOOR), GRID)
    gaps = [_scale_gap(normal, rhs, rows, w, float(np.exp(u))) for u in grid]
    k = next(i for i, g in enumerate(gaps) if g > 0.0)
    lo, hi = grid[k], grid[k - 1]
    for _ in range(STEPS):
        mid = 0.5 * (lo + hi)
        if _scale_gap(normal, rhs, rows, w, float(np.exp(mid))) > 0.0:
            lo = mid
        else:
            hi = mid
    return float(np.exp(0.5 * (lo + hi)))
