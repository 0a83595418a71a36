"""Levenberg-Marquardt on the nonlinear model, and the seed's one-step linearized least squares."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from robcal.estimators.base import Estimate, make_estimate
from robcal.problem import Problem


def levenberg_marquardt(
    problem: Problem,
    max_iterations: int = 100,
    tol: float = 1e-12,
    loss: str = "linear",
    f_scale: float = 1.0,
) -> Estimate:
    """Nonlinear least squares over the free parameters, iterated to convergence.

    ``scipy.optimize.least_squares`` with the analytic Jacobian and Jacobian-based variable
    scaling (so radians and millimetres need no hand-set scales). With the default linear loss
    the method is Levenberg-Marquardt (``method="lm"``); a robust ``loss`` (``"soft_l1"``,
    ``"huber"``) switches to the trust-region reflective solver, which supports it.

    Parameters
    ----------
    problem : Problem
    max_iterations : int
        Cap on residual evaluations, in units of ``n_free + 1``.
    tol : float
        ``ftol``, ``xtol`` and ``gtol`` of ``least_squares``.
    loss, f_scale
        As in ``scipy.optimize.least_squares`` (``f_scale`` in mm).
    """
    start = time.perf_counter()
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
    n_jac = 0

    def evaluate(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = delta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = problem.residuals_and_jacobian(delta)
        return cache[key]

    def fun(delta: np.ndarray) -> np.ndarray:
        return evaluate(delta)[0]

    def jac(delta: np.ndarray) -> np.ndarray:
        nonlocal n_jac
        n_jac += 1
        return evaluate(delta)[1]

    solver = "lm" if loss == "linear" else "trf"
    res = least_squares(
        fun,
        np.zeros(problem.n_free),
        jac=jac,
        method=solver,
        x_scale="jac",
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_iterations * (problem.n_free + 1),
        loss=loss,
        f_scale=f_scale,
    )
    wall = time.perf_counter() - start
    name = "lm" if loss == "linear" else "lm_robust"
    return make_estimate(problem, name, res.x, n_jac, wall, bool(res.status > 0), str(res.message))


def linearized_step(problem: Problem) -> Estimate:
    """The seed's "LS": one linearized least-squares step from the reference model.

    Solves ``J0 delta = -(predicted0 - measured)`` with the Jacobian ``J0`` at the reference
    (nominal) parameters, column-scaled for conditioning, and stops: no re-linearization.
    """
    start = time.perf_counter()
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    norms = np.linalg.norm(J0, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    step = np.linalg.lstsq(J0 / norms, -r0, rcond=None)[0] / norms
    wall = time.perf_counter() - start
    return make_estimate(problem, "ls", step, 1, wall, True, "one linearized step")
