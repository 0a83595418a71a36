"""The result every estimator returns, and the covariance of a least-squares fit."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robcal.problems.protocols import CalibrationProblem

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Estimate:
    """Identified free-parameter errors and what came with them.

    Attributes
    ----------
    method : str
        Registry name of the estimator, e.g. ``"lm"``.
    names : tuple of str
        The free parameters, in the order of ``delta``.
    delta : array of shape (n_free,)
        Identified errors from the problem's reference values (rad, mm).
    full : array of shape (n_parameters_total,)
        Every parameter of the identified model.
    covariance : array of shape (n_free, n_free)
        Covariance of ``delta`` (rad and mm squared).
    residuals : array of shape (n_measurements,)
        ``predicted - measured`` at the estimate (mm).
    iterations : int
        Iterations (Jacobian evaluations) the estimator used.
    wall_s : float
        Wall-clock time of the estimator (s).
    converged : bool
    message : str
    history : array
        The estimator's objective along its iterations (e.g. mean squared residual per pass).
    stages : tuple of (str, float)
        For estimators run in stages (EKF then RPF): each stage's name and wall time (s).
    prior_scale : float or None
        For a fit with the tolerance prior: the common factor the data's evidence scaled every
        tolerance by (:mod:`robcal.evidence`, 1 when not narrowed); None without a prior.
    """

    method: str
    names: tuple[str, ...]
    delta: FloatArray
    full: FloatArray
    covariance: FloatArray
    residuals: FloatArray
    iterations: int
    wall_s: float
    converged: bool
    message: str
    history: FloatArray = field(default_factory=lambda: np.zeros(0))
    stages: tuple[tuple[str, float], ...] = ()
    prior_scale: float | None = None

    @property
    def std(self) -> FloatArray:
        """Standard deviation of each identified error, shape (n_free,)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def rms_residual(self) -> float:
        """RMS of the fit residuals (mm)."""
        return float(np.sqrt(np.mean(self.residuals**2)))


#: The seed's measurement noise variance R (mm^2): 0.01 mm standard deviation.
SEED_R = 1e-4


def reading_variance(problem: CalibrationProblem) -> float:
    """The variance the filters assume for one residual: the problem's ``noise_variance``
    (1 for sigma-weighted residuals; the stated sigma squared, by default the paper's
    ``R = 1e-4`` mm^2, for residuals in mm)."""
    return float(problem.noise_variance)


def least_squares_covariance(J: FloatArray, residuals: FloatArray) -> FloatArray:
    """``s^2 (J^T J)^-1`` from the SVD of ``J``, with ``s^2 = |r|^2 / (m - n)``.

    Parameters
    ----------
    J : array of shape (m, n)
        Residual Jacobian at the solution.
    residuals : array of shape (m,)

    Returns
    -------
    covariance : array of shape (n, n)
        Infinite on the diagonal if ``J`` is rank deficient or ``m <= n``.
    """
    m, n = J.shape
    if m <= n:
        return np.full((n, n), np.inf)
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    if s[-1] <= s[0] * 1e-12:
        return np.full((n, n), np.inf)
    s2 = float(residuals @ residuals) / (m - n)
    W = Vt.T / s
    return np.asarray(s2 * (W @ W.T))


def make_estimate(
    problem: CalibrationProblem,
    method: str,
    delta: FloatArray,
    iterations: int,
    wall_s: float,
    converged: bool,
    message: str,
    covariance: FloatArray | None = None,
    history: FloatArray | None = None,
) -> Estimate:
    """Package ``delta`` as an :class:`Estimate` with its residuals.

    ``covariance`` defaults to the least-squares one at ``delta``
    (:func:`least_squares_covariance`); filters pass their own.
    """
    r, J = problem.residuals_and_jacobian(delta)
    return Estimate(
        method=method,
        names=problem.free,
        delta=np.asarray(delta, dtype=np.float64),
        full=problem.full(delta),
        covariance=least_squares_covariance(J, r) if covariance is None else covariance,
        residuals=r,
        iterations=iterations,
        wall_s=wall_s,
        converged=converged,
        message=message,
        history=np.zeros(0) if history is None else history,
    )
