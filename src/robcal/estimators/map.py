"""Maximum a posteriori fits: any estimator on the readings plus a tolerance prior.

The readings are whitened by a noise level that the fit itself estimates: the stated sigma of
one reading, or the RMS residual of the fit when that is larger (a model that does not explain
the data to its noise floor must not be trusted as if it did, or the data would overrule every
tolerance). The level is found by a few passes of Levenberg-Marquardt on
:class:`~robcal.problems.prior.PriorProblem`; the requested estimator then runs once on the
whitened problem, and the covariance is the Laplace posterior at its estimate.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from robcal.estimators.base import Estimate
from robcal.estimators.lm import levenberg_marquardt, robust_lm, robust_scale
from robcal.problems.prior import PriorProblem, posterior_covariance
from robcal.problems.protocols import CalibrationProblem

#: Passes that re-estimate the noise level; it settles in two or three.
NOISE_PASSES = 4


def residual_noise(problem: CalibrationProblem, delta: np.ndarray) -> float:
    """RMS residual at ``delta``, corrected for the free parameters (``m / (m - n)``)."""
    r = problem.residuals(delta)
    m, n = r.size, problem.n_free
    return float(np.sqrt(np.sum(r**2) / max(m - n, 1)))


def maximum_a_posteriori(
    problem: CalibrationProblem,
    estimator: object,
    rng: np.random.Generator,
    factor: float = 1.0,
    robust: bool = False,
) -> tuple[Estimate, float]:
    """A MAP estimate of ``problem``'s free parameters and the noise level used (as its
    residuals are given: mm for an unweighted problem).

    Parameters
    ----------
    problem : CalibrationProblem
    estimator : callable ``(problem, rng) -> Estimate``
        Run once on the whitened problem after the noise level is found; ``None`` keeps the LM
        estimate.
    rng : numpy.random.Generator
    factor : float
        Every tolerance multiplied by it.
    robust : bool
        Find the noise level with robust fits (:func:`robcal.estimators.lm.robust_lm`) and the
        residuals' robust scale, so that a few gross errors do not inflate it (for a robust
        estimator: with the RMS, one 300 mm reading would make every tolerance dominate).

    Returns
    -------
    estimate : Estimate
        Errors, the readings' residuals (as ``problem`` gives them), and the posterior
        covariance; ``iterations`` counts every pass.
    noise : float
    """
    stated = float(np.sqrt(problem.noise_variance))
    noise = stated
    iterations = 0
    delta = np.zeros(problem.n_free)
    for _ in range(NOISE_PASSES):
        goal = PriorProblem(problem, noise, factor)
        fit = (robust_lm(goal) if robust else
               levenberg_marquardt(goal, x0=delta, with_covariance=False))  # fmt: skip
        iterations += fit.iterations
        delta = fit.delta
        scale = (robust_scale(problem.residuals(delta)) if robust
                 else residual_noise(problem, delta))  # fmt: skip
        new = max(stated, scale)
        settled = abs(new - noise) <= 0.05 * noise
        noise = new
        if settled:
            break
    wrapped = PriorProblem(problem, noise, factor)
    final = fit if estimator is None else estimator(wrapped, rng)  # type: ignore[operator]
    cov = posterior_covariance(wrapped.jacobian(final.delta))
    return (
        replace(
            final,
            residuals=problem.residuals(final.delta),
            covariance=cov,
            iterations=iterations + (0 if estimator is None else final.iterations),
        ),
        noise,
    )
