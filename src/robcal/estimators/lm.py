"""Levenberg-Marquardt on the nonlinear model, and the seed's one-step linearized least squares."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from robcal import metrics
from robcal.estimators.base import Estimate, make_estimate
from robcal.problems.protocols import CalibrationProblem


def levenberg_marquardt(
    problem: CalibrationProblem,
    rng: np.random.Generator | None = None,
    *,
    max_iterations: int = 100,
    tol: float = 1e-12,
    loss: str = "linear",
    f_scale: float = 1.0,
    x0: np.ndarray | None = None,
    with_covariance: bool = True,
) -> Estimate:
    """Nonlinear least squares over the free parameters, iterated to convergence.

    ``scipy.optimize.least_squares`` with the analytic Jacobian and Jacobian-based variable
    scaling (so radians and millimetres need no hand-set scales). With the default linear loss
    the method is Levenberg-Marquardt (``method="lm"``); a robust ``loss`` (``"soft_l1"``,
    ``"huber"``, ``"cauchy"``) switches to the trust-region reflective solver, which supports it.

    Parameters
    ----------
    problem : Problem
    rng : numpy.random.Generator, optional
        Unused (LM draws nothing); accepted so that every estimator has one signature.
    max_iterations : int
        Cap on residual evaluations, in units of ``n_free + 1``.
    tol : float
        ``ftol``, ``xtol`` and ``gtol`` of ``least_squares``.
    loss, f_scale
        As in ``scipy.optimize.least_squares`` (``f_scale`` in mm).
    x0 : array of shape (n_free,), optional
        Starting error (default zeros: the reference model).
    with_covariance : bool
        False skips the covariance (NaN): for intermediate fits whose caller computes its own.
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
        np.zeros(problem.n_free) if x0 is None else np.asarray(x0, dtype=np.float64),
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
    skipped = None if with_covariance else np.full((problem.n_free, problem.n_free), np.nan)
    return make_estimate(problem, name, res.x, n_jac, wall, bool(res.status > 0), str(res.message),
                         covariance=skipped)  # fmt: skip


#: Relative rise of the cost that :func:`polish` takes for round-off.
ROUNDOFF = 1e-9


def polish(problem: CalibrationProblem, delta: np.ndarray, steps: int = 3) -> np.ndarray:
    """Gauss-Newton steps from a converged estimate ``delta``, kept while they lower the cost.

    ``least_squares`` stops when a step promises less than its tolerance of the cost: on a
    campaign of a few hundred readings that leaves the estimate up to a few millionths of its
    own standard deviation from the optimum, and which millionths depends on the path the solver
    took, so that the same readings written in metres and in millimetres (equal to the last bit
    but one) came out 2e-6 sigma apart. Near the optimum the model is almost linear and one or
    two full steps (columns scaled to unit norm, solved by QR) reach it to round-off. The cost
    cannot tell those last millionths (they change it by 1e-12 of itself, below the round-off
    of residuals that are differences of metre-sized lengths), so a step is kept unless it
    raises the cost by more than :data:`ROUNDOFF` of itself.
    """
    r, J = problem.residuals_and_jacobian(delta)
    cost = float(r @ r)
    for _ in range(steps):
        norms = np.linalg.norm(J, axis=0)
        norms[norms == 0.0] = 1.0
        step = np.linalg.lstsq(J / norms, -r, rcond=None)[0] / norms
        trial = delta + step
        r_t, J_t = problem.residuals_and_jacobian(trial)
        cost_t = float(r_t @ r_t)
        if not cost_t <= cost * (1.0 + ROUNDOFF):  # a cost that rose beyond round-off
            break
        delta, r, J, cost = trial, r_t, J_t, cost_t
        if np.all(np.abs(step * norms) <= 1e-14 * (1.0 + np.abs(delta * norms))):
            break
    return delta


#: Cauchy scale for 95% efficiency at Gaussian noise, in units of the noise standard deviation.
CAUCHY_C = 2.385


def robust_scale(residuals: np.ndarray) -> float:
    """``1.4826 * MAD`` of ``residuals``, at least 1e-12 mm (see ``metrics.robust_scale``)."""
    return metrics.robust_scale(residuals, floor=1e-12)


def robust_lm(problem: CalibrationProblem, rng: np.random.Generator | None = None) -> Estimate:
    """Least squares with a Cauchy loss whose scale comes from the data.

    A plain LM fit gives residuals, their median absolute deviation a robust noise scale ``s``;
    the fit is redone from there with a Cauchy loss of scale ``2.385 s`` (95% efficiency for
    Gaussian noise), ``s`` is re-estimated from that fit and the fit redone once more. The Cauchy
    loss is redescending: a reading far off the model ends up with almost no weight, where a
    Huber loss would still let it pull linearly (on the seed scenario with 5% outliers of +-0.5 mm
    Huber left about 3x the outlier-free error, Cauchy about 1x). The covariance is the
    M-estimator's sandwich (:func:`cauchy_covariance`). ``rng`` is unused.
    """
    start = time.perf_counter()
    fit = levenberg_marquardt(problem)
    iterations = fit.iterations
    for _ in range(2):
        scale = robust_scale(fit.residuals)
        fit = levenberg_marquardt(problem, loss="cauchy", f_scale=CAUCHY_C * scale, x0=fit.delta)
        iterations += fit.iterations
    scale = robust_scale(fit.residuals)
    c = CAUCHY_C * scale
    r, J = problem.residuals_and_jacobian(fit.delta)
    weights = 1.0 / (1.0 + (r / c) ** 2)
    n_down = int(np.sum(weights < 0.1))
    message = f"Cauchy scale {c:.4g} mm; {n_down} reading(s) weighted below 0.1; {fit.message}"
    wall = time.perf_counter() - start
    return make_estimate(
        problem, "lm_robust", fit.delta, iterations, wall, fit.converged, message,
        covariance=cauchy_covariance(r, J, c),
    )  # fmt: skip


def cauchy_covariance(r: np.ndarray, J: np.ndarray, c: float) -> np.ndarray:
    """Covariance of a Cauchy-loss fit: the M-estimator's sandwich ``A^-1 B A^-1 m / (m - n)``.

    With ``psi(r) = r / (1 + (r / c)^2)`` (the loss's influence, mm) and ``psi'`` its slope,
    ``A = J^T diag(psi') J`` and ``B = J^T diag(psi^2) J`` (Huber 1981, ch. 7). A reading far off
    the model has ``psi`` near 0 and adds nothing, so the outliers that the fit ignored do not
    shrink the covariance. ``m / (m - n)`` is the usual small-sample correction. On clean
    Gaussian data its standard deviations match the scatter of the estimates as plain LM's do
    (``s^2 (J^T W J)^-1`` with the final weights, used before, understated it 1.6x). If ``A`` is
    not positive definite (many readings beyond ``c``, where ``psi' < 0``), Huber's scalar form
    ``[sum psi^2 / (m - n)] / [mean psi']^2 (J^T J)^-1`` is used instead.
    """
    m, n = J.shape
    if m <= n:
        return np.full((n, n), np.inf)
    u2 = (r / c) ** 2
    psi = r / (1.0 + u2)
    slope = (1.0 - u2) / (1.0 + u2) ** 2
    A = J.T @ (slope[:, None] * J)
    B = J.T @ ((psi**2)[:, None] * J)
    try:
        L = np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        _, sv, Vt = np.linalg.svd(J, full_matrices=False)
        W = Vt.T / sv
        factor = float(psi @ psi) / (m - n) / max(float(np.mean(slope)), 1e-12) ** 2
        return np.asarray(factor * (W @ W.T))
    from scipy.linalg import cho_solve

    Ainv_B = cho_solve((L, True), B)
    cov = cho_solve((L, True), Ainv_B.T).T * (m / (m - n))
    return np.asarray(0.5 * (cov + cov.T))


def linearized_step(
    problem: CalibrationProblem, rng: np.random.Generator | None = None
) -> Estimate:
    """The seed's "LS": one linearized least-squares step from the reference model.

    Solves ``J0 delta = -(predicted0 - measured)`` with the Jacobian ``J0`` at the reference
    (nominal) parameters, column-scaled for conditioning, and stops: no re-linearization.
    ``rng`` is unused.
    """
    start = time.perf_counter()
    r0, J0 = problem.residuals_and_jacobian(np.zeros(problem.n_free))
    norms = np.linalg.norm(J0, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    step = np.linalg.lstsq(J0 / norms, -r0, rcond=None)[0] / norms
    wall = time.perf_counter() - start
    return make_estimate(problem, "ls", step, 1, wall, True, "one linearized step")
