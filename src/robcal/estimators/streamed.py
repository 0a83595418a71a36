"""Levenberg-Marquardt and the maximum a posteriori fit on a streamed problem.

The same fits as :func:`robcal.estimators.lm.levenberg_marquardt` and
:func:`robcal.estimators.map.maximum_a_posteriori` with the default LM, but every pass over the
readings goes through :class:`robcal.problems.streamed.Stream`: the data are seen only as the
triangular factor of ``[J | r]``, a chunk of poses at a time, so memory does not grow with the
Jacobian and a million readings need a few passes of the compiled model.

Each iteration makes one pass, at the trial point: the step is solved from the current factor
(``min |A dx + b|^2 + lambda |D dx|^2``, ``D`` the column norms, as ``x_scale="jac"`` does), and a
trial that lowers the cost is kept together with the factor computed there. The fit stops when
the step it would take next promises less than ``tol`` of the cost, so the last pass is at the
estimate and its factor gives the covariance. With a prior, the noise level that whitens the
readings and the evidence's scale of the tolerances are re-estimated when a fit has converged,
as in
:func:`~robcal.estimators.map.maximum_a_posteriori`; the next fit starts from that factor
without a new pass.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from robcal.effective import EffectiveCount, of_problem
from robcal.estimators.base import Estimate
from robcal.estimators.lm import ROUNDOFF
from robcal.estimators.map import NOISE_PASSES, MapFit
from robcal.evidence import prior_scale
from robcal.problems.prior import posterior_covariance
from robcal.problems.protocols import CalibrationProblem
from robcal.problems.streamed import Reduced, Stream

FloatArray = NDArray[np.float64]

#: Relative cost reduction below which the next step is not worth a pass.
TOLERANCE = 1e-12
#: Passes allowed in one fit.
MAX_PASSES = 100


@dataclass(frozen=True)
class Point:
    """A point of a streamed fit: free errors, the factor there and the residuals there."""

    delta: FloatArray
    reduced: Reduced
    residuals: FloatArray


@dataclass(frozen=True)
class Prior:
    """Prior rows ``w_i delta_i`` over the free parameters that have a tolerance.

    Attributes
    ----------
    rows : array of int
        Indices into the free vector.
    weights : array
        ``1 / (factor * tolerance)`` for each.
    """

    rows: NDArray[np.intp]
    weights: FloatArray

    @classmethod
    def of(cls, problem: CalibrationProblem, factor: float) -> Prior:
        """The tolerance prior of ``problem``'s free set, every tolerance times ``factor``."""
        tol = problem.space.tolerances() * factor
        rows = np.flatnonzero(np.isfinite(tol))
        return cls(rows, 1.0 / tol[rows])

    def matrix(self, n: int) -> FloatArray:
        """The prior rows' Jacobian (k, n)."""
        P = np.zeros((self.rows.size, n))
        P[np.arange(self.rows.size), self.rows] = self.weights
        return P


def _linear(
    point: Point, noise: float, prior: Prior | None
) -> tuple[FloatArray, FloatArray, float]:
    """The whitened linearized problem at ``point``: ``A``, ``b`` and the constant part of the
    cost, so that the cost after a step ``dx`` is ``|A dx + b|^2 + rest``."""
    red = point.reduced
    A, b = red.factor / noise, red.z / noise
    rest = max(red.sum_of_squares - float(red.z @ red.z), 0.0) / noise**2
    if prior is not None and prior.rows.size:
        A = np.vstack([A, prior.matrix(red.n)])
        b = np.concatenate([b, prior.weights * point.delta[prior.rows]])
    return A, b, rest


def _cost(point: Point, noise: float, prior: Prior | None) -> float:
    cost = point.reduced.sum_of_squares / noise**2
    if prior is not None:
        cost += float(np.sum((prior.weights * point.delta[prior.rows]) ** 2))
    return cost


def _step(A: FloatArray, b: FloatArray, lam: float) -> FloatArray:
    """``argmin |A dx + b|^2 + lam |D dx|^2`` with ``D`` the column norms of ``A``."""
    d = np.linalg.norm(A, axis=0)
    d = np.where(d > 0, d, 1.0)
    if lam > 0:
        A = np.vstack([A, np.diag(np.sqrt(lam) * d)])
        b = np.concatenate([b, np.zeros(d.size)])
    return np.asarray(np.linalg.lstsq(A, -b, rcond=None)[0], dtype=np.float64)


def fit(
    stream: Stream,
    start: Point,
    noise: float = 1.0,
    prior: Prior | None = None,
    tol: float = TOLERANCE,
    max_passes: int = MAX_PASSES,
) -> tuple[Point, bool, str]:
    """Levenberg-Marquardt from ``start`` on the readings over ``noise`` (and ``prior``'s rows).

    Returns
    -------
    point : Point
        The estimate, with the factor and residuals there.
    converged : bool
    message : str
    """
    point = start
    cost = _cost(point, noise, prior)
    lam, nu = 0.0, 2.0
    for _ in range(max_passes):
        A, b, rest = _linear(point, noise, prior)
        dx = _step(A, b, lam)
        predicted = cost - (float(np.sum((A @ dx + b) ** 2)) + rest)
        scale = np.linalg.norm(A, axis=0)
        if predicted <= tol * cost or np.linalg.norm(scale * dx) <= tol * (
            np.linalg.norm(scale * point.delta) + tol
        ):
            return point, True, "the next step promises less than the tolerance"
        trial_delta = point.delta + dx
        red, r = stream.reduce(trial_delta)
        trial = Point(trial_delta, red, r)
        trial_cost = _cost(trial, noise, prior)
        ratio = (cost - trial_cost) / predicted if np.isfinite(trial_cost) else -1.0
        if ratio > 0:
            point, cost = trial, trial_cost
            lam = lam * max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            nu = 2.0
        else:
            lam = max(lam * nu, 1e-9)
            nu *= 2.0
    return point, False, f"stopped after {max_passes} passes over the data"


def polish(stream: Stream, point: Point, noise: float, prior: Prior | None) -> Point:
    """One Gauss-Newton step from a converged ``point``, kept unless it raises the cost beyond
    round-off (one more pass over the data), as :func:`robcal.estimators.lm.polish`: the fit
    stops when the next step promises less than its tolerance of the cost, which leaves the
    estimate up to a few millionths of its standard deviation short of the optimum."""
    A, b, _ = _linear(point, noise, prior)
    trial_delta = point.delta + _step(A, b, 0.0)
    red, r = stream.reduce(trial_delta)
    trial = Point(trial_delta, red, r)
    better = _cost(trial, noise, prior) <= _cost(point, noise, prior) * (1.0 + ROUNDOFF)
    return trial if better else point


def least_squares_covariance(reduced: Reduced) -> FloatArray:
    """``s^2 (J^T J)^-1`` from the factor, ``s^2 = |r|^2 / (m - n)``; infinite when the data do
    not determine every column (as :func:`robcal.estimators.base.least_squares_covariance`)."""
    n, m = reduced.n, reduced.m
    if m <= n:
        return np.full((n, n), np.inf)
    _, s, Vt = np.linalg.svd(reduced.factor, full_matrices=False)
    if s[-1] <= s[0] * 1e-12:
        return np.full((n, n), np.inf)
    W = Vt.T / s
    return np.asarray(reduced.sum_of_squares / (m - n) * (W @ W.T))


def _estimate(
    stream: Stream,
    point: Point,
    covariance: FloatArray,
    passes: int,
    wall: float,
    converged: bool,
    message: str,
) -> Estimate:
    problem = stream.problem
    return Estimate(
        method="lm",
        names=tuple(problem.free),
        delta=point.delta,
        full=problem.full(point.delta),
        covariance=covariance,
        residuals=point.residuals,
        iterations=passes,
        wall_s=wall,
        converged=converged,
        message=message,
    )


def start_at(stream: Stream, delta: FloatArray | None = None) -> Point:
    """A starting point: one pass at ``delta`` (default the reference model)."""
    d = np.zeros(stream.problem.n_free) if delta is None else np.asarray(delta, dtype=np.float64)
    red, r = stream.reduce(d)
    return Point(d, red, r)


def streamed_lm(stream: Stream, start: Point | None = None) -> Estimate:
    """Least squares without a prior (as ``levenberg_marquardt``), covariance from the factor."""
    t = time.perf_counter()
    passes = stream.passes
    point, ok, message = fit(stream, start or start_at(stream))
    return _estimate(stream, point, least_squares_covariance(point.reduced),
                     stream.passes - passes, time.perf_counter() - t, ok, message)  # fmt: skip


def residual_noise(point: Point) -> float:
    """RMS residual corrected for the free parameters (as ``map.residual_noise``)."""
    m, n = point.reduced.m, point.reduced.n
    return float(np.sqrt(point.reduced.sum_of_squares / max(m - n, 1)))


def streamed_map(
    stream: Stream, start: Point | None = None, factor: float = 1.0
) -> tuple[Estimate, float]:
    """The maximum a posteriori fit of :func:`robcal.estimators.map.maximum_a_posteriori` with
    the default LM: the estimate (residuals in mm, the Laplace posterior covariance) and the
    noise level (mm) that whitened the readings."""
    fit_ = streamed_map_fit(stream, start, factor)
    return fit_.estimate, fit_.noise


def streamed_map_fit(
    stream: Stream, start: Point | None = None, factor: float = 1.0, serial: bool = True
) -> MapFit:
    """:func:`streamed_map` with the effective count of the readings
    (:func:`robcal.estimators.map.map_fit`: serially correlated readings weigh as the
    independent ones they are worth, and the tolerances are scaled by the evidence's factor;
    the covariance is the posterior under the stated tolerances)."""
    t = time.perf_counter()
    passes = stream.passes
    stated = float(np.sqrt(stream.problem.noise_variance))
    prior = Prior.of(stream.problem, factor)
    noise = stated
    point = start or start_at(stream)
    ok, message = True, ""
    m = int(stream.problem.n_measurements)
    effective = EffectiveCount(m, float(m), 0.0)
    scale = 1.0
    for _ in range(NOISE_PASSES):
        goal = (noise, Prior.of(stream.problem, factor * scale))
        point, ok, message = fit(stream, point, *goal)
        if serial:
            effective = of_problem(stream.problem, point.residuals)
        new = max(stated, residual_noise(point)) * effective.inflation
        red = point.reduced
        wider = prior_scale(red.factor, red.z, new, prior.rows, prior.weights, point.delta)
        settled = abs(new - noise) <= 0.05 * noise and abs(wider - scale) <= 0.05 * scale
        noise, scale = new, wider
        if settled:
            break
    point = polish(stream, point, *goal)
    A, _, _ = _linear(point, noise, prior)
    used = stream.passes - passes
    estimate = _estimate(stream, point, posterior_covariance(A), used, time.perf_counter() - t,
                         ok, message)  # fmt: skip
    return MapFit(replace(estimate, prior_scale=scale), noise, effective, scale)
