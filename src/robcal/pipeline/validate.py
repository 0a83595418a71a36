"""Validation on poses the fit never saw: the two baselines, the calibrated model, the verdict."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal.estimators import Estimate
from robcal.io.dataset import Dataset
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.metrics import ErrorStats, error_stats
from robcal.pipeline.build import (
    predict_other,
)
from robcal.pipeline.fit import (
    Fit,
    fit_data,
)
from robcal.pipeline.options import (
    HELPS_P,
    CalibrationOptions,
)
from robcal.robot import Robot
from robcal.splits import SplitSpec, describe

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


@dataclass(frozen=True)
class Validation:
    """Errors (predicted - measured, mm; a position's length) on poses the fit did not use.

    ``before``: the nominal robot with the instruments fitted; ``tool``: the nominal robot with
    the instruments and the tool point fitted (what a TCP calibration alone gives); ``after``:
    the calibrated model.
    """

    kind: str
    rows: NDArray[np.intp]
    before: FloatArray
    after: FloatArray
    tool: FloatArray

    @property
    def stats_before(self) -> ErrorStats:
        """Max, mean, RMS of the nominal model's errors."""
        return error_stats(self.before)

    @property
    def stats_tool(self) -> ErrorStats:
        """Max, mean, RMS of the nominal model's errors with the tool point fitted."""
        return error_stats(self.tool)

    @property
    def stats_after(self) -> ErrorStats:
        """Max, mean, RMS of the calibrated model's errors."""
        return error_stats(self.after)

    @property
    def reduction(self) -> float:
        """Relative reduction of the RMS error against the tool-fitted baseline (the headline;
        0.8 = 80% less, negative when calibration made it worse)."""
        b = self.stats_tool.rms
        return 1.0 - self.stats_after.rms / b if b > 0 else float("nan")

    @property
    def reduction_nominal(self) -> float:
        """Relative reduction against the nominal robot with only the instruments fitted."""
        b = self.stats_before.rms
        return 1.0 - self.stats_after.rms / b if b > 0 else float("nan")


@dataclass(frozen=True)
class Verdict:
    """Whether the calibration helped: ``helps`` False with ``reason`` when the validation RMS is
    not below the better baseline's, or the calibrated model is closer on too few validation
    poses to rule out chance (one-sided sign test, ``p`` >= :data:`HELPS_P`), or the estimator
    did not converge. ``better``: the share of validation poses the calibrated model gets
    closer."""

    helps: bool
    reason: str | None
    p: float
    better: float


def verdict(validation: Validation, estimate: Estimate) -> Verdict:
    """Judge a calibration against the better of the two baselines, pose by pose.

    A sign test, not a test on squared errors: with a good fit the gain per pose is the
    baseline's own error squared, whose spread over a dozen poses says nothing about the fit.
    """
    from scipy.stats import binom

    base_label, base = min(
        (("the nominal robot with the instruments fitted", validation.before),
         ("the nominal robot with the instruments and tool point fitted", validation.tool)),
        key=lambda item: float(np.mean(item[1] ** 2)),
    )  # fmt: skip
    n = int(base.size)
    wins = int(np.sum(np.abs(validation.after) < np.abs(base)))
    p = float(binom.sf(wins - 1, n, 0.5)) if n else 1.0
    better = wins / n if n else 0.0
    if not estimate.converged:
        return Verdict(False, f"the estimator did not converge ({estimate.message})", p, better)
    after = float(np.sqrt(np.mean(validation.after**2)))
    rms = float(np.sqrt(np.mean(base**2)))
    if after >= rms or p >= HELPS_P:
        worse = "above" if after >= rms else "not clearly below"
        few = (f"; {n} validation poses are too few to show it, --kfold 5 validates on all"
               if n < 8 and after < rms else "")  # fmt: skip
        return Verdict(
            False,
            f"the calibrated model's validation error ({after:.4g} mm RMS) is {worse} that of "
            f"{base_label} ({rms:.4g} mm; closer on {wins} of {n} poses, sign test "
            f"p = {p:.2g}){few}",
            p,
            better,
        )
    return Verdict(True, None, p, better)


def validate(
    robot: Robot,
    data: Dataset,
    folds: list[IntArray],
    fitted: Fit,
    options: CalibrationOptions,
    spec: SplitSpec,
    say: Callable[[str], None],
) -> Validation:
    """Errors of the two baselines and of the calibrated model on poses the fit did not use.

    Hold-out: the ``fitted`` problem and estimate on the one fold. k-fold: each fold predicted
    by a fit on the other folds. The tool-fitted baseline is fitted on the same poses.
    """
    kfold = options.kfold > 1
    before, tool, after, val_rows = [], [], [], []
    for k, fold in enumerate(folds):
        if kfold:
            say(f"validating fold {k + 1} of {len(folds)}")
            train = np.setdiff1d(np.arange(data.n_poses), fold)
            fit = fit_data(robot, data.select(train), options)
        else:
            say("validating")
            fit = fitted
        held = data.select(np.sort(fold))
        baseline = fit.baseline
        before.append(predict_other(fit.problem, fit.problem.full(), held, options))
        tool.append(predict_other(fit.problem, baseline.full, held, options))
        after.append(predict_other(fit.problem, fit.estimate.full, held, options))
        val_rows.append(held.rows)
    return Validation(
        describe(spec, options.holdout, options.kfold, folds),
        np.concatenate(val_rows),
        np.concatenate(before),
        np.concatenate(after),
        np.concatenate(tool),
    )
