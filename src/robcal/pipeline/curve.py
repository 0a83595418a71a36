"""The prior-strength curve: blocked-fold validation at several tolerance scalings, then none."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from robcal.estimators.base import Estimate
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import residual_noise
from robcal.estimators.streamed import Prior, start_at
from robcal.estimators.streamed import fit as fit_streamed
from robcal.io.dataset import Dataset
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.pipeline.build import (
    build_problem,
    predict_other,
    same_reference,
)
from robcal.pipeline.fit import (
    Fit,
    tool_baseline,
)
from robcal.pipeline.options import (
    CURVE_FACTORS,
    CURVE_FOLDS,
    CURVE_POSES,
    CalibrationOptions,
)
from robcal.problems import Problem
from robcal.problems.base import ProblemBase
from robcal.problems.prior import PriorProblem
from robcal.problems.streamed import Stream
from robcal.robot import Robot
from robcal.splits import blocked_folds

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


@dataclass(frozen=True)
class PriorSummary:
    """The prior used and the prior-strength curve.

    ``curve``: (tolerance factor or None for no prior, blocked-validation RMS in mm) with LM
    fits; ``baseline``: the tool-fitted baseline's RMS on the same blocked folds (nan without
    a curve); ``noise``: the noise level (mm) the readings were whitened by (None without
    prior); ``poses``: the poses the curve was computed on (every k-th of a long campaign,
    :data:`CURVE_POSES`; 0 without a curve); ``unconverged``: the tolerance factors (None: no
    prior) at which a fold's fit stopped before converging, so that its figure depends on where
    the optimizer stopped (an unconstrained fit that runs away along undetermined directions).
    """

    kind: str
    noise: float | None
    curve: tuple[tuple[float | None, float], ...]
    baseline: float = float("nan")
    poses: int = 0
    unconverged: tuple[float | None, ...] = ()


class Curve(NamedTuple):
    points: tuple[tuple[float | None, float], ...]
    baseline: float
    poses: int
    unconverged: tuple[float | None, ...]


def _rms(errors: list[FloatArray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))


def fold_curve(
    trains: Sequence[ProblemBase],
    held: Sequence[Callable[[FloatArray], list[FloatArray]]],
    start: FloatArray,
    noise: float,
    baseline: Estimate | None,
    say: Callable[[str], None],
) -> tuple[tuple[tuple[float | None, float], ...], float, tuple[float | None, ...]]:
    """The curve's fits on blocked folds, for a file or a campaign alike.

    Parameters
    ----------
    trains : sequence of problems
        Each fold's problem on its training rows, with the main fit's free set.
    held : sequence of callables ``full -> [errors (mm)]``
        Each fold's held-out rows' errors under a full vector of its problem.
    start : array
        The main estimate's free errors.
    noise : float
        The level the readings are whitened by with a prior (the problem's residual unit).
    baseline : Estimate or None
        The main tool-fitted baseline, for streamed folds (each fold's LM on
        :class:`~robcal.problems.streamed.Stream` then starts at the main estimate, and its
        baseline at the main baseline, so ``trains`` must share the main fit's reference);
        None for dense folds, which start at each fold's own reference.

    Returns
    -------
    points, baseline_rms, unconverged
        As :class:`Curve` holds them. Each tolerance scaling starts from the last one's fit.
    """
    streams = [Stream.of(t) for t in trains] if baseline is not None else []
    points = [start_at(s, start) for s in streams]
    deltas = [np.zeros(t.n_free) for t in trains]
    out: list[tuple[float | None, float]] = []
    unconverged: list[float | None] = []
    for factor in (*CURVE_FACTORS, None):
        say(f"prior-strength curve: tolerances x{factor}" if factor else
            "prior-strength curve: no prior")  # fmt: skip
        errors = []
        for k, train in enumerate(trains):
            if streams:
                prior = None if factor is None else Prior.of(train, factor)
                points[k], ok, _ = fit_streamed(streams[k], points[k], 1.0 if factor is None
                                                else noise, prior)  # fmt: skip
                deltas[k] = points[k].delta
            else:
                goal = train if factor is None else PriorProblem(train, noise, factor)
                fit = levenberg_marquardt(goal, x0=deltas[k], with_covariance=False)
                deltas[k], ok = fit.delta, fit.converged
            errors += held[k](train.full(deltas[k]))
            if not ok and factor not in unconverged:
                unconverged.append(factor)
        out.append((factor, _rms(errors)))
    base = []
    for train, errs in zip(trains, held, strict=True):
        if baseline is None:
            base += errs(tool_baseline(train).full)
            continue
        tool = train.with_free(baseline.names)
        stream = Stream.of(tool)
        point = fit_streamed(stream, start_at(stream, baseline.delta))[0]
        base += errs(tool.full(point.delta))
    return tuple(out), _rms(base), tuple(unconverged)


def prior_curve(
    robot: Robot,
    data: Dataset,
    options: CalibrationOptions,
    fitted: Fit,
    say: Callable[[str], None],
) -> Curve:
    """Blocked 5-fold validation RMS (mm) of LM fits with the tolerances scaled by
    :data:`CURVE_FACTORS`, then without a prior; and the tool-fitted baseline's on the same
    folds (:func:`fold_curve`).

    Each fold fits the main fit's free set, and the readings are whitened by the main fit's
    noise level (or, without a prior, the noise its residual shows): one LM fit per fold and
    scaling, not a new identifiability analysis each time.
    """
    noise = fitted.noise
    if noise is None:
        stated = float(np.sqrt(fitted.problem.noise_variance))
        noise = max(stated, residual_noise(fitted.problem, fitted.estimate.delta))
    if fitted.streamed is not None:
        return _streamed_curve(data, options, fitted, noise, say)
    folds = blocked_folds(data.n_poses, CURVE_FOLDS)
    every = np.arange(data.n_poses)
    trains = [build_problem(robot, data.select(np.setdiff1d(every, fold)), options)
              .with_free(fitted.problem.free) for fold in folds]  # fmt: skip
    pairs = zip(folds, trains, strict=True)
    held = [_held(train, data.select(fold), options) for fold, train in pairs]
    points, base, unconverged = fold_curve(trains, held, fitted.estimate.delta, noise, None, say)
    return Curve(points, base, data.n_poses, unconverged)


def _subset(problem: Problem, poses: IntArray) -> Problem:
    """``problem`` on ``poses``, with its parameter records (reference, tolerances, free set)."""
    out = problem.subset(poses)
    out.space = problem.space
    return out


def _held(problem: Problem, held: Dataset, options: CalibrationOptions) -> Callable[
        [FloatArray], list[FloatArray]]:  # fmt: skip
    """The errors (mm) of the ``held`` poses under a full vector of ``problem``."""
    return lambda full: [predict_other(problem, full, held, options)]


def _streamed_curve(
    data: Dataset,
    options: CalibrationOptions,
    fitted: Fit,
    noise: float,
    say: Callable[[str], None],
) -> Curve:
    """:func:`prior_curve` for a streamed fit.

    Each fold's fits are iterated streamed LM from the main fit (and from the main baseline),
    each tolerance scaling warm-started from the last, as the dense curve does. Above
    :data:`CURVE_POSES` poses it runs on every ``k``-th pose (in row order, so the blocked folds
    stay runs of the campaign): the curve compares prior strengths, and one linearized step is
    not enough where the data leave directions weak (it moved a no-prior fit's validation RMS
    fourfold on a campaign whose wrist hardly moves).
    """
    step = -(-data.n_poses // CURVE_POSES)
    thin = data if step == 1 else data.select(np.arange(0, data.n_poses, step))
    folds = blocked_folds(thin.n_poses, CURVE_FOLDS)
    main = same_reference(fitted.problem, thin, options).with_free(fitted.problem.free)
    trains = [_subset(main, np.setdiff1d(np.arange(thin.n_poses), fold)) for fold in folds]
    held = [_held(main, thin.select(fold), options) for fold in folds]
    points, base, unconverged = fold_curve(trains, held, fitted.estimate.delta, noise,
                                           fitted.baseline, say)  # fmt: skip
    return Curve(points, base, thin.n_poses, unconverged)
