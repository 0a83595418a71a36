"""The prior-strength curve: blocked-fold validation at several tolerance scalings, then none."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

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


def prior_curve(
    robot: Robot,
    data: Dataset,
    options: CalibrationOptions,
    fitted: Fit,
    say: Callable[[str], None],
) -> Curve:
    """Blocked 5-fold validation RMS (mm) of LM fits with the tolerances scaled by
    :data:`CURVE_FACTORS`, then without a prior; and the tool-fitted baseline's on the same
    folds.

    Each fold fits the main fit's free set, and the readings are whitened by the main fit's
    noise level (or, without a prior, the noise its residual shows): one LM fit per fold and
    scaling, not a new identifiability analysis each time.
    """
    noise = fitted.noise
    if noise is None:
        stated = float(np.sqrt(fitted.problem.noise_variance))
        noise = max(stated, residual_noise(fitted.problem, fitted.estimate.delta))
    if fitted.streamed is not None:
        return _streamed_curve(robot, data, options, fitted, noise, say)
    folds = blocked_folds(data.n_poses, CURVE_FOLDS)
    every = np.arange(data.n_poses)
    trains = [build_problem(robot, data.select(np.setdiff1d(every, fold)), options)
              .with_free(fitted.problem.free) for fold in folds]  # fmt: skip
    out: list[tuple[float | None, float]] = []
    unconverged: list[float | None] = []
    starts = [np.zeros(fitted.problem.n_free) for _ in folds]  # each fold from its last fit
    for factor in (*CURVE_FACTORS, None):
        say(f"prior-strength curve: tolerances x{factor}" if factor else
            "prior-strength curve: no prior")  # fmt: skip
        errors = []
        for k, (fold, train) in enumerate(zip(folds, trains, strict=True)):
            goal = train if factor is None else PriorProblem(train, noise, factor)
            fit = levenberg_marquardt(goal, x0=starts[k], with_covariance=False)
            starts[k] = fit.delta
            errors.append(predict_other(train, fit.full, data.select(fold), options))
            if not fit.converged and factor not in unconverged:
                unconverged.append(factor)
        out.append((factor, _rms(errors)))
    baseline = [predict_other(train, tool_baseline(train).full, data.select(fold), options)
                for fold, train in zip(folds, trains, strict=True)]  # fmt: skip
    return Curve(tuple(out), _rms(baseline), data.n_poses, tuple(unconverged))


def _streamed_curve(
    robot: Robot,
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
    whole = same_reference(fitted.problem, thin, options)
    main = whole.with_free(fitted.problem.free)
    trains = [np.setdiff1d(np.arange(thin.n_poses), fold) for fold in folds]
    held = [thin.select(fold) for fold in folds]
    streams = [Stream.of(main.subset(train)) for train in trains]
    points = [start_at(s, fitted.estimate.delta) for s in streams]
    out: list[tuple[float | None, float]] = []
    unconverged: list[float | None] = []
    for factor in (*CURVE_FACTORS, None):
        say(f"prior-strength curve: tolerances x{factor}" if factor else
            "prior-strength curve: no prior")  # fmt: skip
        for k, stream in enumerate(streams):
            prior = None if factor is None else Prior.of(main, factor)
            points[k], ok, _ = fit_streamed(stream, points[k], 1.0 if factor is None else noise,
                                            prior)  # fmt: skip
            if not ok and factor not in unconverged:
                unconverged.append(factor)
        errors = [predict_other(main, main.full(p.delta), h, options) for p, h in
                  zip(points, held, strict=True)]  # fmt: skip
        out.append((factor, _rms(errors)))
    base = fitted.baseline
    tool = whole.with_free(base.names)
    errors = []
    for train, h in zip(trains, held, strict=True):
        stream = Stream.of(tool.subset(train))
        point = fit_streamed(stream, start_at(stream, base.delta))[0]
        errors.append(predict_other(tool, tool.full(point.delta), h, options))
    return Curve(tuple(out), _rms(errors), thin.n_poses, tuple(unconverged))
