"""Calibrate a robot from a measurement file: check, analyse, identify, validate.

:func:`calibrate` takes a nominal :class:`~robcal.robot.Robot` and a
:class:`~robcal.io.dataset.Dataset` of draw-wire readings (one or several stations) and returns a
:class:`CalibrationResult`. It prints nothing; the CLI and ``report/`` present the result.

Validation is on poses the fit never saw: a hold-out fraction (default 20%) or k-fold
cross-validation, split at random, in contiguous blocks of the row order, or by a column
(:mod:`robcal.splits`). Two baselines: the nominal robot with the anchors (or tracker pose) that
best fit the calibration poses, and the nominal robot with the instruments *and the tool point*
fitted, which is what a TCP calibration alone gives; the headline reduction is against the
second. By default the fit is a maximum a posteriori one with each parameter's tolerance as its
prior (:mod:`robcal.estimators.map`); the result says which parameters the data determine,
which changes are implausible, whether the model explains the data to the instrument's stated
accuracy, and how accurate the model is predicted to be outside the campaign
(:mod:`robcal.assessment`, :mod:`robcal.adequacy`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from robcal.checks import (
    Suspect,
)
from robcal.errors import InputError
from robcal.estimators import Estimate
from robcal.handout import Handout, of_calibration
from robcal.identifiability import IdentifiabilityReport
from robcal.io.dataset import Dataset
from robcal.io.robot_file import builtin_names, load_robot
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.measurements.position import Position
from robcal.pipeline.assess import (
    ParameterRow,
    Trust,
    assess_trust,
    data_warnings,
    filter_warning,
    parameter_rows,
    trust_warnings,
    with_blocks,
)
from robcal.pipeline.build import (
    build_problem,
    candidates,
    is_number,
    per_pose,
    pose_loads,
    predict_other,
    reading_sigma,
    same_reference,
    start_model,
    structural_rank,
)
from robcal.pipeline.curve import (
    Curve,
    PriorSummary,
    prior_curve,
)
from robcal.pipeline.fit import (
    Fit,
    baseline_names,
    correlations_of,
    fit_data,
    identify,
    is_streamed,
    refuse_gross,
    screen,
    suspects_of,
    tool_baseline,
)
from robcal.pipeline.options import (
    ADEQUACY_LIMIT,
    CORRELATION_LIMIT,
    CURVE_FACTORS,
    CURVE_FOLDS,
    CURVE_MUCH_BETTER,
    CURVE_POSES,
    EXTRAS,
    GROSS_Z,
    HELPS_P,
    INSTRUMENT_SIGMA,
    OUTSIDE_SAMPLES,
    PAYLOAD_COLUMN,
    PRIORS,
    SENSOR_EXTRAS,
    SOLVERS,
    CalibrationOptions,
    block_names,
    joint_blocks,
    known_extras,
    parse_extras,
)
from robcal.pipeline.prepare import (
    impossible,
    prepare,
    split_poses,
    thin,
    without_rows,
)
from robcal.pipeline.validate import (
    Validation,
    Verdict,
    validate,
    verdict,
)
from robcal.problems import Problem
from robcal.problems.chain import JOINT_BLOCKS
from robcal.problems.streamed import one_thread
from robcal.robot import Robot, mdh_names, parallel_betas
from robcal.simulation import sample_configurations
from robcal.splits import parse_split

#: The names this module has always offered, most of them now at home in :mod:`robcal.pipeline`.
__all__ = [
    "ADEQUACY_LIMIT",
    "CORRELATION_LIMIT",
    "CURVE_FACTORS",
    "CURVE_FOLDS",
    "CURVE_MUCH_BETTER",
    "CURVE_POSES",
    "EXTRAS",
    "GROSS_Z",
    "HELPS_P",
    "INSTRUMENT_SIGMA",
    "OUTSIDE_SAMPLES",
    "PAYLOAD_COLUMN",
    "PRIORS",
    "SENSOR_EXTRAS",
    "SOLVERS",
    "CalibrationOptions",
    "CalibrationResult",
    "Curve",
    "Fit",
    "ParameterRow",
    "PriorSummary",
    "Trust",
    "Validation",
    "Verdict",
    "assess_trust",
    "baseline_names",
    "block_names",
    "build_problem",
    "calibrate",
    "candidates",
    "correlations_of",
    "data_warnings",
    "filter_warning",
    "fit_data",
    "identify",
    "impossible",
    "is_number",
    "is_streamed",
    "joint_blocks",
    "known_extras",
    "parameter_rows",
    "parse_extras",
    "per_pose",
    "pose_loads",
    "predict_other",
    "prepare",
    "prior_curve",
    "reading_sigma",
    "refuse_gross",
    "same_reference",
    "screen",
    "split_poses",
    "start_model",
    "station_candidates",
    "station_problem",
    "structural_rank",
    "suspects_of",
    "thin",
    "tool_baseline",
    "trust_warnings",
    "validate",
    "verdict",
    "without_rows",
]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


def station_candidates(robot: Robot, extras: Sequence[str]) -> list[str]:
    """Candidates for one draw-wire station named ``anchor``/``sensor`` (no data file).

    The MDH parameters, ``anchor.x/y/z``, then each extra in the order given: ``tool``
    (``tool.x/y/z``), ``offset`` (``sensor.offset``), ``scale`` (``sensor.scale``),
    ``sensor-poly`` (``sensor.quad``), ``pulley`` (``sensor.radius``) and ``beta``
    (:func:`robcal.robot.parallel_betas`). What ``robcal identifiability`` analyses.
    """
    names = [*mdh_names(robot.n_joints), "anchor.x", "anchor.y", "anchor.z"]
    for extra in extras:
        if extra == "tool":
            names += ["tool.x", "tool.y", "tool.z"]
        elif extra in SENSOR_EXTRAS:
            names += PointDistance.term_names(SENSOR_EXTRAS[extra])
        elif extra == "beta":
            names += parallel_betas(robot)
        elif extra.partition(":")[0] in JOINT_BLOCKS:
            names += block_names(robot, joint_blocks(robot, [extra]))
        else:
            known = ", ".join(known_extras())
            raise InputError(f"unknown extra candidate {extra!r}; expected {known}")
    return names


def station_problem(
    robot: Robot,
    anchor: tuple[float, float, float],
    n_poses: int,
    extras: Sequence[str] = (),
    seed: int = 0,
) -> Problem:
    """A noise-free problem for one draw-wire station at random poses within the joint limits.

    The readings are the nominal robot's distances to ``anchor`` (mm); the candidates are
    :func:`station_candidates`. What ``robcal identifiability`` analyses, without a data file.
    """
    if n_poses < 1:
        raise InputError(f"--poses must be at least 1, got {n_poses}")
    rng = np.random.default_rng(seed)
    q = sample_configurations(rng, np.stack([robot.q_min, robot.q_max], axis=1), n_poses)
    sensor = PointDistance(anchor)
    names = station_candidates(robot, extras)
    blocks = joint_blocks(robot, extras)
    return Problem(robot, sensor, q, sensor.predict(tool_points(robot, q)), tuple(names),
                   blocks=blocks)  # fmt: skip


@dataclass(frozen=True)
class CalibrationResult:
    """Everything :func:`calibrate` found. Rows are the file's row numbers (header = 1)."""

    nominal: Robot
    calibrated: Robot
    model: PointDistance | DistanceStations | Position
    report: IdentifiabilityReport
    estimate: Estimate
    parameters: list[ParameterRow]
    correlations: list[tuple[str, str, float]]
    outliers: list[Suspect]
    tcp_flags: list[Suspect]
    dropped_rows: list[int]
    calibration_rows: NDArray[np.intp]
    fit_before: FloatArray
    fit_after: FloatArray
    validation: Validation
    dataset: Dataset
    options: CalibrationOptions
    prior: PriorSummary
    trust: Trust
    split: str
    verdict: Verdict
    warnings: list[str] = field(default_factory=list)
    handout: Handout | None = None

    @property
    def writes_model(self) -> bool:
        """Whether the calibrated model is written without ``--force``: the fit helped and
        nothing the output itself calls implausible or harmful stands against it."""
        return self.verdict.helps and (self.handout is None or self.handout.allowed)


def builtin_robots() -> dict[str, Robot]:
    """The built-in robot models by name (what a model that moved like another robot's is
    compared with)."""
    return {name: load_robot(name) for name in builtin_names()}


def calibrate(
    robot: Robot,
    dataset: Dataset,
    options: CalibrationOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> CalibrationResult:
    """Check the data, identify the robot on part of it, validate on the rest, say what the
    result can be trusted for.

    Parameters
    ----------
    robot : Robot
        The nominal model.
    dataset : Dataset
        From :func:`robcal.io.dataset.read_dataset`.
    options : CalibrationOptions, optional
    progress : callable ``(stage) -> None``, optional
        Told the name of each stage as it starts.

    Returns
    -------
    CalibrationResult
    """
    opts = options or CalibrationOptions()
    # The streamed path's matrices are all small or tall and narrow: BLAS threads only contend.
    with one_thread() if is_streamed(opts) else nullcontext():
        return _calibrate(robot, dataset, opts, progress or (lambda stage: None))


def _calibrate(
    robot: Robot, dataset: Dataset, opts: CalibrationOptions, say: Callable[[str], None]
) -> CalibrationResult:
    say("checking the data")
    notes: list[str] = []
    data, dropped, tcp_flags = prepare(dataset, robot, opts, notes)
    spec = parse_split(opts.split)
    folds, fit_rows = split_poses(data, opts, spec)

    say("identifying")
    fit = fit_data(robot, data.select(fit_rows), opts)
    screening = screen(fit, opts.method)
    refuse_gross(fit.problem, screening, data, dataset.path, opts)
    suspects = suspects_of(fit.problem, screening, data.rows[fit_rows])
    if suspects and opts.drop_outliers:
        bad = {s.row for s in suspects}
        dropped += sorted(bad)
        data, fit_rows, folds = without_rows(data, bad, fit_rows, folds)
        say("identifying without the outliers")
        fit = fit_data(robot, data.select(fit_rows), opts)
    problem, report, estimate = fit.problem, fit.report, fit.estimate

    validation = validate(robot, data, folds, fit, opts, spec, say)
    curve = prior_curve(robot, data, opts, fit, say) if opts.curve else Curve((), np.nan, 0, ())
    say("assessing the result")
    trust = assess_trust(problem, estimate, data.select(fit_rows), opts)

    calibrated_robot, fitted_model = problem.split(estimate.full)
    calibrated_robot = with_blocks(calibrated_robot, problem, estimate.full)
    calibrated_robot = _renamed(calibrated_robot, robot, dataset.path, opts.method)
    correlations = correlations_of(estimate)
    prior = PriorSummary(opts.prior, fit.noise, curve.points, float(curve.baseline), curve.poses,
                         curve.unconverged)  # fmt: skip
    warnings = notes + data_warnings(dataset, correlations, report, suspects, opts)
    warnings += filter_warning(opts)
    warnings += trust_warnings(trust, prior, validation, data, robot, spec)
    result = CalibrationResult(
        nominal=robot,
        calibrated=calibrated_robot,
        model=fitted_model,
        report=report,
        estimate=estimate,
        parameters=parameter_rows(problem, estimate, trust.determination),
        correlations=correlations,
        outliers=suspects,
        tcp_flags=tcp_flags,
        dropped_rows=sorted(set(dropped)),
        calibration_rows=data.rows[fit_rows],
        fit_before=per_pose(problem, problem.residuals(np.zeros(problem.n_free))),
        fit_after=per_pose(problem, estimate.residuals),
        validation=validation,
        dataset=dataset,
        options=opts,
        prior=prior,
        trust=trust,
        split=validation.kind,
        verdict=verdict(validation, estimate),
        warnings=warnings,
    )
    return replace(result, handout=of_calibration(result, builtin_robots))


def _renamed(calibrated: Robot, nominal: Robot, path: str, method: str) -> Robot:
    return replace(
        calibrated,
        name=f"{nominal.name}_calibrated",
        source=f"robcal calibrate ({method}) of {nominal.name} from {path}",
    )
