"""Model adequacy and accuracy outside the data: what a calibration's residuals and covariance say.

Two questions a fitted model must answer before it is trusted:

- **Does the model explain the data?** The residual RMS against the instrument's stated sigma
  (:func:`adequacy`), and whether what is left still follows a variable, a joint angle, the
  reading itself, the order the rows were taken in (:func:`residual_structure`,
  :func:`dominant`). A residual that follows joint 5 points to an error the model lacks; one that
  follows the row order points to drift.
- **How well is the tool point known where there are no data?** The covariance of the free
  parameters propagated to the tool point (:func:`predicted_position_std`), inside the campaign's
  joint ranges and over the full joint limits (:func:`outside_accuracy`).

Lengths are mm, angles rad; nothing here prints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.problems.base import ProblemBase
from robcal.problems.chain import Chain

__all__ = [
    "Adequacy",
    "OutsideAccuracy",
    "Structure",
    "adequacy",
    "campaign_box",
    "dominant",
    "outside_accuracy",
    "predicted_position_std",
    "residual_structure",
    "sample_box",
    "smoothed_trend",
]

FloatArray = NDArray[np.float64]


# --- residual structure ----------------------------------------------------------------------
def _vector(values: ArrayLike, what: str) -> FloatArray:
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(v)):
        raise InputError(f"{what} entry {int(np.flatnonzero(~np.isfinite(v))[0])} is not finite")
    return v


def _pair(x: ArrayLike, r: ArrayLike, what: str = "x") -> tuple[FloatArray, FloatArray]:
    xa, ra = _vector(x, what), _vector(r, "residuals")
    if xa.size != ra.size:
        raise InputError(f"{what} has {xa.size} values but there are {ra.size} residuals")
    return xa, ra


@njit(cache=True)
def _trend_at(xs: FloatArray, rs: FloatArray, a: float, k: int, span: float) -> float:
    """The local linear fit at ``a`` over sorted samples ``xs``, ``rs`` (see
    :func:`_local_linear`)."""
    n = xs.size
    right = np.searchsorted(xs, a)
    left = right - 1
    h = 0.0
    for _ in range(k):  # merge outwards from a: the k-th nearest sample's distance
        if left < 0:
            h = xs[right] - a
            right += 1
        elif right >= n:
            h = a - xs[left]
            left -= 1
        elif a - xs[left] <= xs[right] - a:
            h = a - xs[left]
            left -= 1
        else:
            h = xs[right] - a
            right += 1
    reach = h * (1.0 + 1e-3)  # the k-th nearest gets a small weight rather than none
    lo = np.searchsorted(xs, a - reach) if h > 0 else np.searchsorted(xs, a)
    hi = (
        np.searchsorted(xs, a + reach, side="right")
        if h > 0
        else np.searchsorted(xs, a, side="right")
    )
    w = np.ones(hi - lo)
    if h > 0:
        for j in range(lo, hi):
            u = abs(xs[j] - a) / reach
            t = 1.0 - u * u * u
            w[j - lo] = t * t * t if u < 1.0 else 0.0
    sw = swx = swr = 0.0
    for j in range(hi - lo):  # plain loops: np.dot would wake BLAS threads for every point
        sw += w[j]
        swx += w[j] * xs[lo + j]
        swr += w[j] * rs[lo + j]
    xm, rm = swx / sw, swr / sw
    sxx = sxr = 0.0
    for j in range(hi - lo):
        dx = xs[lo + j] - xm
        sxx += w[j] / sw * dx * dx
        sxr += w[j] / sw * dx * rs[lo + j]
    slope = sxr / sxx if sxx > (1e-12 * span) ** 2 else 0.0
    return float(rm + slope * (a - xm))


def _local_linear(x: FloatArray, r: FloatArray, at: FloatArray, k: int) -> FloatArray:
    """Tricube-weighted linear fit of ``r`` on ``x`` over the ``k`` samples nearest each point of
    ``at`` (and every sample tied with the ``k``-th), evaluated there; the weighted mean where
    those samples share one ``x``.

    The samples are sorted once; the ``k`` nearest to a point are found by walking outwards
    from it in that order, and every sample with a weight lies in one contiguous run, so each
    point costs ``O(k)`` rather than ``O(n)`` (compiled: a million residuals take a fraction
    of a second).
    """
    order = np.argsort(x, kind="stable")
    xs, rs = np.ascontiguousarray(x[order]), np.ascontiguousarray(r[order])
    span = float(np.ptp(x))
    return np.array([_trend_at(xs, rs, float(a), k, span) for a in at])


def smoothed_trend(x: ArrayLike, r: ArrayLike, n_points: int = 50) -> tuple[FloatArray, FloatArray]:
    """A smoothed trend of residuals ``r`` against a variable ``x`` (LOWESS-like, one pass).

    At each point of the grid, a tricube-weighted straight line is fitted to the
    ``max(5, n / 10)`` samples nearest in ``x`` and evaluated there; ties in ``x`` are fine (a
    neighbourhood of one ``x`` value gives its weighted mean).

    Parameters
    ----------
    x : array of shape (n,)
        The variable (any unit).
    r : array of shape (n,)
        The residuals (mm).
    n_points : int
        Largest number of grid points.

    Returns
    -------
    grid : array of shape (m,)
        Up to ``n_points`` distinct, increasing, evenly spaced quantiles of ``x``: one point when
        ``x`` is constant, none when there are no samples.
    trend : array of shape (m,)
        The trend at ``grid`` (mm); with fewer than 5 samples, a line fitted to all of them.
    """
    if n_points < 1:
        raise InputError(f"n_points must be at least 1, got {n_points}")
    xa, ra = _pair(x, r)
    n = xa.size
    if n == 0:
        return np.empty(0), np.empty(0)
    if np.ptp(xa) == 0.0:
        return xa[:1].copy(), np.array([ra.mean()])
    grid = np.unique(np.quantile(xa, np.linspace(0.0, 1.0, min(n_points, n))))
    if n < 5:  # too few for a local fit: the least-squares line through all of them
        slope, intercept = np.polyfit(xa, ra, 1)
        line: FloatArray = intercept + slope * grid
        return grid, line
    return grid, _local_linear(xa, ra, grid, max(5, round(n / 10)))


def _pearson(x: FloatArray, r: FloatArray) -> float:
    dx, dr = x - x.mean(), r - r.mean()
    sxx, srr = float(dx @ dx), float(dr @ dr)
    if x.size < 2 or np.ptp(x) == 0.0 or np.ptp(r) == 0.0 or sxx <= 0.0 or srr <= 0.0:
        return 0.0
    return float(np.clip((dx @ dr) / np.sqrt(sxx * srr), -1.0, 1.0))


#: Residuals a trend is fitted to at most (:func:`residual_structure`).
TREND_SAMPLES = 100_000


def _trend_share(x: FloatArray, r: FloatArray, grid: FloatArray, trend: FloatArray) -> float:
    var = float(np.var(r))
    if r.size == 0 or np.ptp(r) == 0.0 or var <= 0.0:
        return 0.0
    left = r - np.interp(x, grid, trend)
    return float(np.clip(1.0 - float(np.var(left)) / var, 0.0, 1.0))


@dataclass(frozen=True, eq=False)
class Structure:
    """How the residuals follow one variable.

    Attributes
    ----------
    name : str
        The variable, e.g. ``"joint 3"``, ``"reading"``, ``"row order"``.
    unit : str
        Its internal unit (``"rad"``, ``"mm"``, ``""`` for an index).
    correlation : float
        Pearson correlation of the residual with the variable (0.0 when either is constant).
    trend_share : float
        Fraction of the residual's variance the smoothed trend explains,
        ``1 - var(r - trend(x)) / var(r)`` clipped to [0, 1], the trend interpolated at every
        sample.
    x, r : arrays of shape (n,)
        The variable and the residuals (mm), kept for plotting.
    grid, trend : arrays of shape (m,)
        The smoothed trend (:func:`smoothed_trend`).
    """

    name: str
    unit: str
    correlation: float
    trend_share: float
    x: FloatArray = field(repr=False)
    r: FloatArray = field(repr=False)
    grid: FloatArray = field(repr=False)
    trend: FloatArray = field(repr=False)


def residual_structure(
    residuals: ArrayLike, variables: Mapping[str, tuple[ArrayLike, str]]
) -> list[Structure]:
    """The residuals' correlation with, and smoothed trend against, each variable.

    Parameters
    ----------
    residuals : array of shape (n_poses,)
        One residual per pose (mm).
    variables : mapping of str to (array of shape (n_poses,), str)
        Each variable's name to its values and internal unit, e.g.
        ``{"joint 1": (q[:, 0], "rad"), "reading": (measured, "mm"), "row order": (rows, "")}``.

    Returns
    -------
    list of Structure
        One per variable, in the mapping's order.

    Notes
    -----
    Above :data:`TREND_SAMPLES` residuals the trend is fitted to every ``k``-th of them (in the
    given order, ``k`` the smallest step that leaves at most that many): with ten thousand
    neighbours per grid point it is already smooth to a hundredth of the noise. The
    correlation and the trend share use every residual.
    """
    out = []
    for name, (values, unit) in variables.items():
        x, r = _pair(values, residuals, f"variable {name!r}")
        step = -(-x.size // TREND_SAMPLES)
        grid, trend = smoothed_trend(x[::step], r[::step])
        out.append(Structure(name, unit, _pearson(x, r), _trend_share(x, r, grid, trend),
                             x, r, grid, trend))  # fmt: skip
    return out


def noise_share(n: int) -> float:
    """The trend share that noise alone gives, on average, with ``n`` samples.

    A local straight line over ``k = max(5, n / 10)`` neighbours has about ``2 n / k`` degrees
    of freedom, so it explains about ``2 / k`` of pure noise's variance (0.17 at 120 poses,
    0.02 at 1000).
    """
    return 2.0 / max(5, round(n / 10)) if n >= 5 else 1.0


def dominant(structures: Sequence[Structure], share: float = 0.2) -> list[Structure]:
    """The variables whose trend explains at least ``share`` of the residual variance, and at
    least twice what noise alone would (:func:`noise_share`), the strongest first (what to name
    in "the residual follows joint 5 and the row order")."""
    floor = [max(share, 2.0 * noise_share(min(s.r.size, TREND_SAMPLES))) for s in structures]
    kept = [s for s, f in zip(structures, floor, strict=True) if s.trend_share >= f]
    return sorted(kept, key=lambda s: s.trend_share, reverse=True)


def serial_correlation(residuals: ArrayLike) -> float:
    """Lag-1 correlation of residuals in row order: about 0 for noise, near 1 for an error that
    varies smoothly along a recorded path (0.0 with fewer than 3 values or a constant residual).

    A smoothed trend against the row order misses a ripple faster than its window; this does
    not.
    """
    r = _vector(residuals, "residuals")
    if r.size < 3:
        return 0.0
    a, b = r[:-1] - r.mean(), r[1:] - r.mean()
    denom = float(np.sqrt(np.sum(a**2) * np.sum(b**2)))
    return float(np.sum(a * b) / denom) if denom > 0 else 0.0


#: Lag-1 correlation above which the residual is called smooth along the row order.
SERIAL_LIMIT = 0.5


# --- adequacy ratio ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Adequacy:
    """The residual RMS against the instrument's stated accuracy.

    Attributes
    ----------
    residual_rms : float
        RMS of the residuals (mm).
    sigma : float
        Stated standard deviation of one reading (mm).
    ratio : float
        ``residual_rms / sigma``: about 1 when the model explains the data to the noise.
    explained : bool
        ``ratio <= limit``.
    limit : float
        The ratio above which the model is said not to explain the data.
    """

    residual_rms: float
    sigma: float
    ratio: float
    explained: bool
    limit: float


def adequacy(residuals: ArrayLike, sigma: float, limit: float = 3.0) -> Adequacy:
    """Whether the residuals are as small as the instrument's noise allows.

    Parameters
    ----------
    residuals : array of shape (n,)
        Residuals (mm).
    sigma : float
        Stated standard deviation of one reading (mm), positive and finite.
    limit : float
        Largest ``residual_rms / sigma`` said to be explained.

    Raises
    ------
    ValueError
        ``sigma`` is not positive and finite, or there are no residuals.
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma must be positive and finite (mm), got {sigma}")
    r = _vector(residuals, "residuals")
    if r.size == 0:
        raise ValueError("no residuals to judge the model by")
    rms = float(np.sqrt(np.mean(r**2)))
    ratio = rms / float(sigma)
    return Adequacy(rms, float(sigma), ratio, bool(ratio <= limit), float(limit))


# --- predicted position error ------------------------------------------------------------------
def _own_configurations(problem: ProblemBase) -> FloatArray | None:
    q = getattr(problem, "q", None)
    if q is None:  # a combination evaluates its chain at its first part's configurations
        parts = getattr(problem, "parts", ())
        q = getattr(parts[0], "q", None) if parts else None
    return None if q is None else np.asarray(q, dtype=np.float64)


def _chain_at(problem: ProblemBase, q: FloatArray, default_loads: bool = False) -> Chain:
    chain = problem.chain
    if not chain.blocks:
        return chain
    own = _own_configurations(problem)
    if own is not None and own.shape == q.shape and np.array_equal(own, q):
        return chain
    if not chain.pose_data or default_loads:
        return Chain(chain.robot, chain.blocks, pose_data={})
    raise InputError(
        f"the joint blocks {[b.name for b in chain.blocks]} need per-pose data "
        f"{sorted(chain.pose_data)} that configurations other than the problem's own do not "
        "come with; predict the position error at the problem's configurations only"
    )


def _in_instrument_frame(
    problem: ProblemBase, Jf: FloatArray, full: FloatArray, points: FloatArray, k: int
) -> FloatArray:
    """``Jf`` (n, 3, n_free) of the tool point in the robot's frame, turned into the Jacobian
    of the point in the instrument's frame (see :func:`predicted_position_std`)."""
    model = getattr(problem, "model", None)
    parts = getattr(problem, "parts", ())
    if model is None and parts:  # a combination is seen in its first part's frame
        model = getattr(parts[0], "model", None)
    if model is None or not hasattr(model, "frame_jacobians"):
        return Jf
    free = np.asarray(problem.free_index, dtype=np.intp)
    own = {int(i) - k: col for col, i in enumerate(free) if i >= k}
    at = model.with_vector(full[k : k + model.to_vector().size])
    d_point, d_own = at.frame_jacobians(points)
    out: FloatArray = np.einsum("ab,nbi->nai", d_point, Jf)
    for i, col in own.items():
        if i < d_own.shape[2]:  # a combination's other parts do not move this frame
            out[:, :, col] += d_own[:, :, i]
    return out


def predicted_position_std(
    problem: ProblemBase,
    delta: ArrayLike,
    covariance: ArrayLike,
    q: ArrayLike,
    default_loads: bool = False,
) -> FloatArray:
    """The 1-sigma position error of the calibrated tool point at configurations ``q``, as the
    instrument sees it.

    The covariance of the free parameters is propagated through the Jacobian of the tool point
    at the identified parameters: ``sigma = sqrt(trace(J C J^T))``, the root of the summed
    variances of x, y and z. The point is taken in the instrument's frame, because that is all
    the data can fix: for a laser tracker the point in the tracker's frame (the tracker pose's
    columns included), for draw-wire stations the point relative to the first anchor (a shift
    of the whole robot that the anchors follow changes no reading, and no prediction either);
    for a combination, in its first part's instrument's frame.
    A sensor's offset or scale does not move the point.

    Parameters
    ----------
    problem : ProblemBase
        The calibration problem (any problem class).
    delta : array of shape (n_free,)
        Identified free-parameter errors (rad, mm).
    covariance : array of shape (n_free, n_free)
        Their covariance (rad and mm squared).
    q : array of shape (n_poses, n_joints)
        Configurations (rad). Other than the problem's own only if the chain's joint blocks
        need no per-pose data, or with ``default_loads``.
    default_loads : bool
        At configurations other than the problem's own, evaluate the joint blocks without
        per-pose data (each block's default: for compliance, the robot's stated payload)
        instead of refusing.

    Returns
    -------
    array of shape (n_poses,)
        Standard deviation of the position (mm); all inf when the covariance is not finite.

    Raises
    ------
    InputError
        Wrong shapes, or configurations the chain's per-pose data do not cover.
    """
    qa = problem.robot.check_configurations(q)
    n_free = problem.n_free
    cov = np.asarray(covariance, dtype=np.float64)
    if cov.shape != (n_free, n_free):
        raise InputError(f"covariance has shape {cov.shape}; expected ({n_free}, {n_free})")
    if not np.all(np.isfinite(cov)):
        return np.full(qa.shape[0], np.inf)
    k = problem.chain.n_parameters
    free = np.asarray(problem.free_index, dtype=np.intp)
    on_chain = free < k
    chain = _chain_at(problem, qa, default_loads)
    points, J = chain.points_and_jacobian(problem.full(delta)[:k], qa)  # (n, 3, k)
    Jf = np.zeros((qa.shape[0], 3, n_free))
    Jf[:, :, on_chain] = J[:, :, free[on_chain]]
    Jf = _in_instrument_frame(problem, Jf, problem.full(delta), points, k)
    var = np.einsum("nci,ij,ncj->n", Jf, cov, Jf, optimize=True)
    # A positive semi-definite covariance gives var >= 0 up to round-off.
    out: FloatArray = np.sqrt(np.maximum(var, 0.0))
    return out


def sample_box(rng: np.random.Generator, low: ArrayLike, high: ArrayLike, n: int) -> FloatArray:
    """``n`` configurations (n, n_joints), rad, uniform in the box ``low <= q <= high``."""
    lo = np.asarray(low, dtype=np.float64).reshape(-1)
    hi = np.asarray(high, dtype=np.float64).reshape(-1)
    if lo.shape != hi.shape:
        raise InputError(f"box bounds have {lo.size} and {hi.size} joints")
    if n < 0 or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("the box needs finite bounds and a non-negative number of samples")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        raise InputError(f"box joint {int(bad[0]) + 1}: lower bound above upper bound")
    out: FloatArray = rng.uniform(lo, hi, (n, lo.size))
    return out


def campaign_box(q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Per-joint min and max (rad) of the campaign's configurations ``q`` (n_poses, n_joints)."""
    qa = np.asarray(q, dtype=np.float64)
    if qa.ndim != 2 or qa.shape[0] == 0:
        raise InputError(f"campaign configurations have shape {qa.shape}; need (n_poses >= 1, "
                         "n_joints)")  # fmt: skip
    return qa.min(axis=0), qa.max(axis=0)


@dataclass(frozen=True, eq=False)
class OutsideAccuracy:
    """Predicted 1-sigma position error inside the campaign's joint box and over the limits.

    Attributes
    ----------
    inside : float
        RMS over sampled configurations in the campaign's joint ranges (mm).
    limits : float
        RMS over sampled configurations within the full joint limits (mm).
    inside_per_pose, limits_per_pose : arrays of shape (n,)
        Each sampled configuration's error (mm).
    """

    inside: float
    limits: float
    inside_per_pose: FloatArray = field(repr=False)
    limits_per_pose: FloatArray = field(repr=False)


def _rms(values: FloatArray) -> float:
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def outside_accuracy(
    problem: ProblemBase,
    delta: ArrayLike,
    covariance: ArrayLike,
    q_campaign: ArrayLike,
    q_min: ArrayLike,
    q_max: ArrayLike,
    n: int = 2000,
    seed: int | np.random.Generator = 0,
) -> OutsideAccuracy:
    """How well the calibrated tool point is known inside the data's joint ranges and beyond.

    Parameters
    ----------
    problem, delta, covariance
        As for :func:`predicted_position_std`.
    q_campaign : array of shape (n_poses, n_joints)
        The campaign's configurations (rad); their per-joint ranges make the inner box.
    q_min, q_max : arrays of shape (n_joints,)
        Joint limits (rad).
    n : int
        Configurations sampled in each box.
    seed : int or numpy.random.Generator
        The draws' seed, or the generator to draw from.
    """
    rng = np.random.default_rng(seed)
    low, high = campaign_box(q_campaign)
    inside = predicted_position_std(problem, delta, covariance, sample_box(rng, low, high, n),
                                    default_loads=True)  # fmt: skip
    limits = predicted_position_std(problem, delta, covariance, sample_box(rng, q_min, q_max, n),
                                    default_loads=True)  # fmt: skip
    return OutsideAccuracy(_rms(inside), _rms(limits), inside, limits)


# --- positions: what the campaign did to the tool point's uncertainty -------------------------
@dataclass(frozen=True)
class PositionGain:
    """The predicted 1-sigma position error over the joint limits (RMS over sampled
    configurations, mm) from the tolerances alone (``prior``) and after the campaign
    (``posterior``), both over the free parameters that have a tolerance (the instrument's
    frame and the tool point, which no tolerance bounds, are left out of both)."""

    prior: float
    posterior: float

    @property
    def ratio(self) -> float:
        return self.posterior / self.prior if self.prior > 0 else float("nan")


def position_gain(
    problem: ProblemBase,
    delta: ArrayLike,
    covariance: ArrayLike,
    q_min: ArrayLike,
    q_max: ArrayLike,
    n: int = 2000,
    seed: int | np.random.Generator = 0,
) -> PositionGain:
    """Compare the tool point's predicted position error over the joint limits with the
    tolerances alone against the calibrated model's posterior (module :class:`PositionGain`)."""
    tol = problem.space.tolerances()
    bounded = np.isfinite(tol)
    cov = np.asarray(covariance, dtype=np.float64)
    keep = np.outer(bounded, bounded)
    post = np.where(keep, cov, 0.0)
    prior = np.diag(np.where(bounded, tol, 0.0) ** 2)
    rng = np.random.default_rng(seed)
    q = sample_box(rng, q_min, q_max, n)
    a = predicted_position_std(problem, delta, prior, q, default_loads=True)
    b = predicted_position_std(problem, delta, post, q, default_loads=True)
    return PositionGain(_rms(a), _rms(b))
