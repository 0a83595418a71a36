"""Maximum a posteriori fits: any estimator on the readings plus a tolerance prior.

The readings are whitened by a noise level that the fit itself estimates: the stated sigma of
one reading, or the RMS residual of the fit when that is larger (a model that does not explain
the data to its noise floor must not be trusted as if it did, or the data would overrule every
tolerance). The level is found by a few passes of Levenberg-Marquardt on
:class:`~robcal.problems.prior.PriorProblem`; the requested estimator then runs once on the
whitened problem, and the covariance is the Laplace posterior at its estimate.

Readings whose residual is serially correlated along the file's row order (a smooth error the
model lacks, along a recorded path) count as the effective number of independent readings they
are worth (:mod:`robcal.effective`): the noise level is multiplied by ``sqrt(n / n_eff)``, so
that 1,000 readings that agree with their neighbours weigh as the few dozen independent ones
they carry, and cannot outvote the tolerances.

The default fit (LM, ``estimator`` None) scales the tolerances by the common factor the data's
evidence asks for (:mod:`robcal.evidence`, at most 1), re-estimated with the noise level: a
robot built better than its tolerances is not pulled toward an estimate that lies within its own
noise. The covariance stays the Laplace posterior under the stated tolerances, so that what the
data determine is judged against them. The paper's sequential estimators (``ekf``, ``rpf``, the
hybrid) and the robust LM run on the stated tolerances: a one-sweep filter on a narrower prior
settles farther from the optimum (EKF: 5x the residual on a well-conditioned campaign).
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from robcal.effective import EffectiveCount, of_problem
from robcal.estimators.base import Estimate
from robcal.estimators.lm import levenberg_marquardt, polish, robust_lm, robust_scale
from robcal.evidence import prior_scale
from robcal.problems.prior import PriorProblem, posterior_covariance
from robcal.problems.protocols import CalibrationProblem

#: Passes that re-estimate the noise level and the tolerances' scale: they settle in two or
#: three where the data determine the robot, in about six on the trajectory campaign.
NOISE_PASSES = 8


def residual_noise(problem: CalibrationProblem, delta: np.ndarray) -> float:
    """RMS residual at ``delta``, corrected for the free parameters (``m / (m - n)``)."""
    r = problem.residuals(delta)
    m, n = r.size, problem.n_free
    return float(np.sqrt(np.sum(r**2) / max(m - n, 1)))


class MapFit(NamedTuple):
    """A MAP fit: the estimate, the noise level (mm) that whitened the readings, what the
    readings were counted as (``effective``) and the evidence's scale of the tolerances."""

    estimate: Estimate
    noise: float
    effective: EffectiveCount
    scale: float = 1.0


def evidence_scale(problem: CalibrationProblem, delta: np.ndarray, noise: float,
                   factor: float) -> float:  # fmt: skip
    """:func:`robcal.evidence.prior_scale` of ``problem`` linearized at ``delta``, the readings
    whitened by ``noise`` and every tolerance times ``factor``."""
    tol = problem.space.tolerances() * factor
    rows = np.flatnonzero(np.isfinite(tol))
    J, r = problem.jacobian(delta), problem.residuals(delta)
    return prior_scale(J, r, noise, rows, 1.0 / tol[rows], delta)


def maximum_a_posteriori(
    problem: CalibrationProblem,
    estimator: object,
    rng: np.random.Generator,
    factor: float = 1.0,
    robust: bool = False,
) -> tuple[Estimate, float]:
    """:func:`map_fit` without the effective count: ``(estimate, noise)``."""
    fit = map_fit(problem, estimator, rng, factor, robust)
    return fit.estimate, fit.noise


def map_fit(
    problem: CalibrationProblem,
    estimator: object,
    rng: np.random.Generator,
    factor: float = 1.0,
    robust: bool = False,
    serial: bool = True,
) -> MapFit:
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
    serial : bool
        Count serially correlated readings as their effective number (module docstring);
        False counts every reading as independent.

    Returns
    -------
    MapFit
        The estimate (errors, the readings' residuals as ``problem`` gives them, the posterior
        covariance under the stated tolerances; ``iterations`` counts every pass), the noise
        level, the effective count and the evidence's scale of the tolerances.
    """
    stated = float(np.sqrt(problem.noise_variance))
    noise = stated
    iterations = 0
    delta = np.zeros(problem.n_free)
    m = int(problem.n_measurements)
    effective = EffectiveCount(m, float(m), 0.0)
    scale = 1.0
    for _ in range(NOISE_PASSES):
        goal = PriorProblem(problem, noise, factor * scale)
        fit = (robust_lm(goal) if robust else
               levenberg_marquardt(goal, x0=delta, with_covariance=False))  # fmt: skip
        iterations += fit.iterations
        delta = fit.delta
        residuals = problem.residuals(delta)
        spread = (robust_scale(residuals) if robust
                  else residual_noise(problem, delta))  # fmt: skip
        if serial:
            effective = of_problem(problem, residuals)
        new = max(stated, spread) * effective.inflation
        wider = evidence_scale(problem, delta, new, factor) if estimator is None else 1.0
        settled = abs(new - noise) <= 0.05 * noise and abs(wider - scale) <= 0.05 * scale
        noise, scale = new, wider
        if settled:
            break
    if estimator is None and not robust:  # the last pass's optimum, to round-off
        best = polish(goal, fit.delta)
        fit = replace(fit, delta=best, full=goal.full(best))
    wrapped = PriorProblem(problem, noise, factor * scale)
    final = fit if estimator is None else estimator(wrapped, rng)  # type: ignore[operator]
    judged = PriorProblem(problem, noise, factor)  # the stated tolerances
    cov = posterior_covariance(judged.jacobian(final.delta))
    estimate = replace(
        final,
        residuals=problem.residuals(final.delta),
        covariance=cov,
        iterations=iterations + (0 if estimator is None else final.iterations),
        prior_scale=scale,
    )
    return MapFit(estimate, noise, effective, scale)
