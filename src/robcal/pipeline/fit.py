"""Identification: the identifiability analysis, the fit (MAP or plain, dense or streamed),
the tool-fitted baseline, the robust screening and the gross-error stop."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from robcal import streamed_calibration as streamed
from robcal.checks import (
    Suspect,
    check_pose_count,
    robust_outliers,
)
from robcal.errors import DataError
from robcal.estimators import METHODS, Estimate, robust_lm
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import maximum_a_posteriori
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io.dataset import Dataset
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.metrics import robust_scale
from robcal.pipeline.build import (
    build_problem,
    per_pose,
    predict_other,
    structural_rank,
)
from robcal.pipeline.options import (
    CORRELATION_LIMIT,
    GROSS_Z,
    CalibrationOptions,
)
from robcal.problems import Problem
from robcal.problems.base import ProblemBase
from robcal.robot import Robot

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


@dataclass(frozen=True)
class Fit:
    problem: Problem  # the free set chosen, no prior: predictions and residuals in mm
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None  # the prior's whitening level (mm), None without prior
    streamed: streamed.StreamedFit | None = None

    @cached_property
    def baseline(self) -> Estimate:
        """The tool-fitted baseline on the same poses (computed once)."""
        if self.streamed is None:
            return tool_baseline(self.problem)
        return streamed.baseline(self.streamed, baseline_names(self.problem))


def is_streamed(options: CalibrationOptions) -> bool:
    return options.solver == "streamed" and options.method == "lm"


def fit_data(
    robot: Robot, data: Dataset, options: CalibrationOptions, factor: float | None = 1.0
) -> Fit:
    """Identify on ``data``: with the tolerance prior scaled by ``factor`` when the options
    ask for a prior and ``factor`` is not None, else unregularized."""
    problem = build_problem(robot, data, options)
    if problem.n_measurements <= problem.n_free:  # else enough whatever the rank (<= n_free)
        needed = len(options.subset) if options.subset else structural_rank(problem, options.seed)
        check_pose_count(problem.n_measurements, needed, data.path)
    no_prior = options.prior == "none" or factor is None
    if is_streamed(options):
        fit = streamed.identify(problem, options.subset, None if no_prior else factor)
        check_pose_count(problem.n_measurements, len(fit.report.chosen), data.path)
        return Fit(fit.stream.problem, fit.report, fit.estimate, fit.noise, fit)  # type: ignore[arg-type]
    report = analyze(problem, subset=options.subset)
    check_pose_count(problem.n_measurements, len(report.chosen), data.path)
    free = problem.with_free(report.chosen)
    estimate, noise = identify(free, options, None if no_prior else factor)
    return Fit(free, report, estimate, noise)


def identify(
    free: ProblemBase, options: CalibrationOptions, factor: float | None = 1.0
) -> tuple[Estimate, float | None]:
    """The estimate of ``free``'s free parameters (any problem: one instrument or a
    combination) and the noise level the prior whitened by: ``options.method`` on the problem
    when ``factor`` is None, else the maximum a posteriori fit with the tolerances scaled by
    ``factor`` (noise None without a prior)."""
    rng = np.random.default_rng(options.seed)
    if factor is None:
        return METHODS[options.method](free, rng), None
    method = None if options.method == "lm" else METHODS[options.method]
    robust = options.method == "lm_robust"
    return maximum_a_posteriori(free, method, rng, factor, robust=robust)


def baseline_names(problem: ProblemBase) -> list[str]:
    """The tool-fitted baseline's candidates: the instrument parameters of ``problem``'s free
    set plus ``tool.x/y/z``."""
    k = problem.chain.n_parameters
    instrument = [n for n, i in zip(problem.free, problem.free_index, strict=True) if i >= k]
    return instrument + [r.name for r in problem.space.records if r.block == "tool"]


def tool_baseline(problem: ProblemBase) -> Estimate:
    """The nominal robot with the instruments and the tool point fitted (LM, no prior): the
    instrument parameters of ``problem``'s free set plus ``tool.x/y/z``, less whatever the data
    cannot identify."""
    candidate = problem.with_free(baseline_names(problem))
    return levenberg_marquardt(candidate.with_free(analyze(candidate).chosen))


def correlations_of(estimate: Estimate) -> list[tuple[str, str, float]]:
    cov = estimate.covariance
    if not np.all(np.isfinite(cov)):
        return []
    sd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    rho = cov / np.outer(sd, sd)
    out = []
    for i in range(rho.shape[0]):
        for j in range(i + 1, rho.shape[0]):
            if abs(rho[i, j]) > CORRELATION_LIMIT:
                out.append((estimate.names[i], estimate.names[j], float(rho[i, j])))
    return sorted(out, key=lambda t: -abs(t[2]))


def screen(fit: Fit, method: str) -> Estimate:
    """A robust fit to judge readings by (the estimate itself for ``lm_robust``): a plain fit
    spreads a gross error over its neighbours and would flag good readings with it. A streamed
    fit's runs on a subsample (:func:`robcal.streamed_calibration.screening_fit`)."""
    if method == "lm_robust":
        return fit.estimate
    return robust_lm(fit.problem) if fit.streamed is None else streamed.screening_fit(fit.problem)


def suspects_of(problem: Problem, screening: Estimate, rows: NDArray[np.intp]) -> list[Suspect]:
    """Readings the robust ``screening`` fit puts far off, by file row (``rows``: those of the
    fit's poses)."""
    return robust_outliers(per_pose(problem, screening.residuals), rows)


def refuse_gross(
    problem: Problem, screening: Estimate, data: Dataset, path: str, options: CalibrationOptions
) -> None:
    """Stop on a reading, among all the poses (validation ones included), that the robust
    ``screening`` fit puts :data:`GROSS_Z` robust sigma (and 20 stated sigma) off: a
    least-squares fit spreads it over every parameter, and in a validation fold it would make
    any model look alike. ``--drop-outliers`` leaves it out and ``--method lm_robust``
    down-weights it instead."""
    if options.drop_outliers or options.method == "lm_robust":
        return
    fitted = per_pose(problem, screening.residuals)
    scale = robust_scale(fitted)
    if scale <= 0:
        return
    every = predict_other(problem, screening.full, data, options)
    score = np.abs(every - np.median(fitted)) / scale
    sigma = float(problem.model.sigma)
    gross = np.flatnonzero((score > GROSS_Z) & (np.abs(every) > 20 * sigma))
    if gross.size:
        rows = [int(r) for r in data.rows[gross]]
        shown = ", ".join(str(r) for r in rows[:10]) + (", ..." if len(rows) > 10 else "")
        i = int(gross[0])
        raise DataError(
            f"{path} row {rows[0]}: a gross error: a robust fit misses this reading by "
            f"{every[i]:+.4g} mm, {score[i]:.0f} robust sigma (scale {scale:.4g} mm); a "
            f"least-squares fit would spread it over the robot ({len(rows)} such row(s): "
            f"{shown}); correct it, leave it out with --drop-outliers, or fit with --method "
            "lm_robust"
        )
