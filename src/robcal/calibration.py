"""Calibrate a robot from a measurement file: check, analyse, identify, validate.

:func:`calibrate` takes a nominal :class:`~robcal.robot.Robot` and a
:class:`~robcal.io.dataset.Dataset` of draw-wire readings (one or several stations) and returns a
:class:`CalibrationResult`. It prints nothing; the CLI and ``report/`` present the result.

Validation is on poses the fit never saw: a random hold-out fraction (default 20%) or k-fold
cross-validation. "Before" is the nominal robot with the anchors (and offsets) that best fit the
calibration poses, i.e. what a user has without calibrating the robot itself.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robcal.checks import (
    Suspect,
    check_dataset,
    check_pose_count,
    robust_outliers,
    tcp_contradictions,
)
from robcal.errors import DataError, InputError
from robcal.estimators import METHODS, Estimate, robust_lm
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io.dataset import Dataset
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
    fit_anchor,
    fit_anchor_and_offset,
)
from robcal.measurements.position import Position, fit_instrument
from robcal.metrics import ErrorStats, error_stats
from robcal.problems import Problem
from robcal.problems.chain import JOINT_BLOCKS, JointBlock, joint_block
from robcal.robot import Robot, mdh_names, parallel_betas
from robcal.simulation import sample_configurations

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations
#: Candidates a user may add beyond the MDH parameters and anchors (``--extras``): ``tool``
#: (tool.x/y/z), ``offset`` and ``scale`` (each station's zero and scale error), ``beta``
#: (Hayati's tilt of every joint nominally parallel to the one before).
EXTRAS = ("tool", "offset", "scale", "beta")
CORRELATION_LIMIT = 0.95


def known_extras() -> tuple[str, ...]:
    """:data:`EXTRAS` and every registered joint block (:mod:`robcal.problems.chain`)."""
    return EXTRAS + tuple(n for n in JOINT_BLOCKS if n not in EXTRAS)


def _joint_blocks(robot: Robot, extras: Sequence[str]) -> tuple[JointBlock, ...]:
    return tuple(joint_block(e, robot) for e in extras if e in JOINT_BLOCKS)


def _block_names(robot: Robot, blocks: Sequence[JointBlock]) -> list[str]:
    return [r.name for b in blocks for r in b.parameters(robot)]


def parse_extras(text: str) -> tuple[str, ...]:
    """The extra candidates named in ``text`` (comma-separated), each once, in the order given.

    Raises
    ------
    InputError
        Naming the first unknown value and listing :func:`known_extras`.
    """
    names = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    known = known_extras()
    for name in names:
        if name not in known:
            raise InputError(f"--extras: unknown {name!r}; expected {', '.join(known)}")
    return names


def station_candidates(robot: Robot, extras: Sequence[str]) -> list[str]:
    """Candidates for one draw-wire station named ``anchor``/``sensor`` (no data file).

    The MDH parameters, ``anchor.x/y/z``, then each extra in the order given: ``tool``
    (``tool.x/y/z``), ``offset`` (``sensor.offset``), ``scale`` (``sensor.scale``) and
    ``beta`` (:func:`robcal.robot.parallel_betas`). What ``robcal identifiability`` analyses.
    """
    names = [*mdh_names(robot.n_joints), "anchor.x", "anchor.y", "anchor.z"]
    for extra in extras:
        if extra == "tool":
            names += ["tool.x", "tool.y", "tool.z"]
        elif extra in ("offset", "scale"):
            names.append(f"sensor.{extra}")
        elif extra == "beta":
            names += parallel_betas(robot)
        elif extra in JOINT_BLOCKS:
            names += _block_names(robot, _joint_blocks(robot, [extra]))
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
    blocks = _joint_blocks(robot, extras)
    return Problem(robot, sensor, q, sensor.predict(tool_points(robot, q)), tuple(names),
                   blocks=blocks)  # fmt: skip


@dataclass(frozen=True)
class CalibrationOptions:
    """How :func:`calibrate` runs.

    Attributes
    ----------
    method : str
        An estimator of :data:`robcal.estimators.METHODS`.
    holdout : float
        Fraction of poses kept out of the fit for validation (ignored when ``kfold > 1``).
    kfold : int
        k-fold cross-validation when greater than 1.
    extras : tuple of str
        Candidates beyond the MDH parameters and anchors: ``tool`` (tool.x/y/z), ``offset``
        (each station's zero), ``scale`` (each station's scale error) and ``beta`` (Hayati's
        tilt for every joint whose nominal axis is parallel to the previous one).
    subset : tuple of str, optional
        Identify exactly these parameters (checked for full rank).
    drop_outliers : bool
        Leave out suspected outliers and TCP contradictions (listed either way).
    seed : int
        Seed of the hold-out split and of any estimator that draws.
    min_move_mm : float
        Minimum tool movement between consecutive poses (mm); 0 disables the check.
    tcp_tol_mm : float
        Tolerance of the controller-TCP consistency check (mm).
    """

    method: str = "lm"
    holdout: float = 0.2
    kfold: int = 0
    extras: tuple[str, ...] = ()
    subset: tuple[str, ...] | None = None
    drop_outliers: bool = False
    seed: int = 0
    min_move_mm: float = 10.0
    tcp_tol_mm: float = 1.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r}; known: {', '.join(METHODS)}")
        bad = [e for e in self.extras if e not in known_extras()]
        if bad:
            raise InputError(
                f"unknown extra candidate(s) {bad}; expected {', '.join(known_extras())}"
            )
        if self.kfold <= 1 and not 0.0 < self.holdout < 1.0:
            raise InputError(f"the hold-out fraction must lie in (0, 1), got {self.holdout}")


@dataclass(frozen=True)
class ParameterRow:
    """One identified parameter: nominal value, identified error and its standard deviation."""

    name: str
    unit: str
    nominal: float
    error: float
    std: float


@dataclass(frozen=True)
class Validation:
    """Distance errors (predicted - measured, mm) on poses the fit did not use."""

    kind: str
    rows: NDArray[np.intp]
    before: FloatArray
    after: FloatArray

    @property
    def stats_before(self) -> ErrorStats:
        """Max, mean, RMS of the nominal model's errors."""
        return error_stats(self.before)

    @property
    def stats_after(self) -> ErrorStats:
        """Max, mean, RMS of the calibrated model's errors."""
        return error_stats(self.after)

    @property
    def reduction(self) -> float:
        """Relative reduction of the RMS error (0.8 = 80% less)."""
        b = self.stats_before.rms
        return 1.0 - self.stats_after.rms / b if b > 0 else float("nan")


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
    warnings: list[str] = field(default_factory=list)


def start_model(robot: Robot, data: Dataset, with_offset: bool) -> Model | Position:
    """Anchors (and offsets) that best fit the readings with the nominal robot, per station; for
    a position file, the tracker pose that best maps the nominal tool points onto the readings."""
    points = tool_points(robot, data.q)
    if data.positions is not None:
        if len(data.station_labels) > 1:
            raise DataError(f"{data.path}: positions from several instruments in one file are not "
                            "supported; calibrate from one tracker set-up at a time")  # fmt: skip
        return fit_instrument(points, data.positions)
    sensors = []
    for k, label in enumerate(data.station_labels):
        rows = data.station == k
        need = 5 if with_offset else 4
        if int(rows.sum()) < need:
            where = f"station {label!r}" if label else "the data"
            raise DataError(f"{data.path}: {where} has {int(rows.sum())} poses; fitting its anchor "
                            f"needs at least {need}")  # fmt: skip
        if with_offset:
            anchor, offset = fit_anchor_and_offset(points[rows], data.distance[rows])
        else:
            anchor, offset = fit_anchor(points[rows], data.distance[rows]), 0.0
        sensors.append(PointDistance((anchor[0], anchor[1], anchor[2]), offset=offset))
    if len(sensors) == 1 and data.station_labels == ("",):
        return sensors[0]
    return DistanceStations(tuple(sensors), data.station_labels)


def candidates(robot: Robot, model: Model | Position, extras: Sequence[str]) -> list[str]:
    """MDH parameters, every anchor (or the tracker pose and the tool point), and the extras.

    Chosen by each record's block and kind, never by its name: ``offset`` adds each station's
    zero (block ``sensor``, a length), ``scale`` its scale error (block ``sensor``, a scale).
    """
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    tool = [r.name for r in robot.parameters() if r.block == "tool"]
    betas = parallel_betas(robot) if "beta" in extras else []
    if isinstance(model, Position):
        return names + tool + [r.name for r in model.parameters()] + betas
    wanted = {("anchor", "length")}
    if "offset" in extras:
        wanted.add(("sensor", "length"))
    if "scale" in extras:
        wanted.add(("sensor", "scale"))
    names += [r.name for r in model.parameters() if (r.block, r.kind) in wanted]
    return names + (tool if "tool" in extras else []) + betas


def _problem(robot: Robot, data: Dataset, options: CalibrationOptions) -> Problem:
    model = start_model(robot, data, "offset" in options.extras)
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    blocks = _joint_blocks(robot, options.extras)
    free = (*candidates(robot, model, options.extras), *_block_names(robot, blocks))
    return Problem(robot, model, data.q, readings, free, data.station, blocks=blocks)


def structural_rank(problem: Problem, seed: int = 0) -> int:
    """How many parameters this robot and these stations can identify with plenty of poses.

    The rank of the Jacobian at ``3 n + 30`` random configurations within the robot's limits,
    spread over the stations: independent of how many poses the data has, so that too few poses
    can be told apart from parameters that no data would identify.
    """
    rng = np.random.default_rng(seed)
    n = 3 * problem.n_free + 30
    q = rng.uniform(problem.robot.q_min, problem.robot.q_max, (n, problem.robot.n_joints))
    n_st = len(problem.model.labels) if isinstance(problem.model, DistanceStations) else 1
    station = np.arange(n) % n_st
    readings = np.zeros(n * problem.model.n_outputs)
    synthetic = Problem(problem.robot, problem.model, q, readings, problem.free, station,
                        blocks=problem.chain.blocks)  # fmt: skip
    return analyze(synthetic).rank


def _fit(
    robot: Robot, data: Dataset, options: CalibrationOptions
) -> tuple[Problem, IdentifiabilityReport, Estimate]:
    problem = _problem(robot, data, options)
    needed = len(options.subset) if options.subset else structural_rank(problem, options.seed)
    check_pose_count(problem.n_measurements, needed, data.path)
    report = analyze(problem, subset=options.subset)
    check_pose_count(problem.n_measurements, len(report.chosen), data.path)
    free = problem.with_free(report.chosen)
    estimate = METHODS[options.method](free, np.random.default_rng(options.seed))
    return free, report, estimate


def per_pose(problem: Problem, residuals: FloatArray) -> FloatArray:
    """One error per pose (mm): the residual itself for distances, its length for positions."""
    k = problem.model.n_outputs
    return residuals if k == 1 else np.linalg.norm(residuals.reshape(-1, k), axis=1)


def _predict_other(problem: Problem, estimate_full: FloatArray, data: Dataset) -> FloatArray:
    """Errors (mm) of a fitted problem's model on other poses of the same stations."""
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    return per_pose(problem, problem.predict(estimate_full, data.q, data.station) - readings)


def _correlations(estimate: Estimate) -> list[tuple[str, str, float]]:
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


def calibrate(
    robot: Robot,
    dataset: Dataset,
    options: CalibrationOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> CalibrationResult:
    """Check the data, identify the robot on part of it and validate on the rest.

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
    say = progress or (lambda stage: None)
    say("checking the data")
    check_dataset(dataset, robot, opts.min_move_mm)
    tcp_flags = tcp_contradictions(dataset, robot, opts.tcp_tol_mm)
    dropped: list[int] = []
    data = dataset
    if tcp_flags and opts.drop_outliers:
        flagged = {s.row for s in tcp_flags}
        dropped += sorted(flagged)
        data = data.select(~np.isin(data.rows, list(flagged)))
    folds, fit_rows = _split(data, opts)

    say("identifying")
    problem, report, estimate = _fit(robot, data.select(fit_rows), opts)
    suspects = _suspects(problem, estimate, opts.method, data.rows[fit_rows])
    if suspects and opts.drop_outliers:
        bad = {s.row for s in suspects}
        dropped += sorted(bad)
        data, fit_rows, folds = _without_rows(data, bad, fit_rows, folds)
        say("identifying without the outliers")
        problem, report, estimate = _fit(robot, data.select(fit_rows), opts)

    say("validating")
    validation = _validate(robot, data, folds, fit_rows, (problem, estimate), opts, say)

    calibrated_robot, fitted_model = problem.split(estimate.full)
    calibrated_robot = _renamed(calibrated_robot, robot, dataset.path, opts.method)
    parameters = [
        ParameterRow(n, problem.units[i], float(problem.x_ref[i]), float(d), float(s))
        for n, i, d, s in zip(
            problem.free, problem.free_index, estimate.delta, estimate.std, strict=True
        )
    ]
    correlations = _correlations(estimate)
    warnings = _warnings(dataset, correlations, report, suspects, opts)
    return CalibrationResult(
        nominal=robot,
        calibrated=calibrated_robot,
        model=fitted_model,
        report=report,
        estimate=estimate,
        parameters=parameters,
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
        warnings=warnings,
    )


def _split(data: Dataset, options: CalibrationOptions) -> tuple[list[IntArray], IntArray]:
    """Validation folds and the poses the fit uses (indices into ``data``).

    One random permutation from ``options.seed``: k folds that together cover every pose (the
    fit then uses them all), or one hold-out fold of ``options.holdout`` of the poses and the
    rest, sorted, to fit.
    """
    rng = np.random.default_rng(options.seed)
    order = rng.permutation(data.n_poses)
    if options.kfold > 1:
        if data.n_poses < 2 * options.kfold:
            raise DataError(
                f"{data.path}: {data.n_poses} poses are too few for {options.kfold} folds"
            )
        return np.array_split(order, options.kfold), np.arange(data.n_poses)
    n_val = max(1, round(options.holdout * data.n_poses))
    return [order[:n_val]], np.sort(order[n_val:])


def _suspects(
    problem: Problem, estimate: Estimate, method: str, rows: NDArray[np.intp]
) -> list[Suspect]:
    """Readings a robust fit puts far off, by file row (``rows``: those of the fit's poses).

    Outliers are judged on a robust fit's residuals (the estimate itself for ``lm_robust``): a
    plain fit spreads a gross error over its neighbours and would flag good readings with it.
    """
    screening = estimate if method == "lm_robust" else robust_lm(problem)
    return robust_outliers(per_pose(problem, screening.residuals), rows)


def _without_rows(
    data: Dataset, bad: set[int], fit_rows: IntArray, folds: list[IntArray]
) -> tuple[Dataset, IntArray, list[IntArray]]:
    """``data`` without the file rows ``bad``, and the fit poses and folds renumbered to match."""
    keep = ~np.isin(data.rows, list(bad))
    kept_index = np.flatnonzero(keep)
    remap = {old: new for new, old in enumerate(kept_index)}
    fit = np.array([remap[i] for i in fit_rows if i in remap], dtype=np.intp)
    new_folds = [np.array([remap[i] for i in f if i in remap], dtype=np.intp) for f in folds]
    return data.select(keep), fit, new_folds


def _validate(
    robot: Robot,
    data: Dataset,
    folds: list[IntArray],
    fit_rows: IntArray,
    fitted: tuple[Problem, Estimate],
    options: CalibrationOptions,
    say: Callable[[str], None],
) -> Validation:
    """Errors before and after calibration on poses the fit did not use.

    Hold-out: the ``fitted`` problem and estimate on the one fold. k-fold: each fold predicted
    by a fit on the other folds.
    """
    kfold = options.kfold > 1
    before_parts, after_parts, val_rows = [], [], []
    for k, fold in enumerate(folds):
        if kfold:
            say(f"validating fold {k + 1} of {len(folds)}")
            train = np.setdiff1d(np.arange(data.n_poses), fold)
            fold_problem, _, fold_est = _fit(robot, data.select(train), options)
        else:
            fold_problem, fold_est = fitted
        held = data.select(np.sort(fold))
        before_parts.append(_predict_other(fold_problem, fold_problem.full(), held))
        after_parts.append(_predict_other(fold_problem, fold_est.full, held))
        val_rows.append(held.rows)
    return Validation(
        f"{options.kfold}-fold cross-validation" if kfold else
        f"hold-out of {len(folds[0])} poses, {options.holdout:.0%}",
        np.concatenate(val_rows),
        np.concatenate(before_parts),
        np.concatenate(after_parts),
    )  # fmt: skip


def _warnings(
    dataset: Dataset,
    correlations: list[tuple[str, str, float]],
    report: IdentifiabilityReport,
    suspects: list[Suspect],
    options: CalibrationOptions,
) -> list[str]:
    """Sentences on what the user should know: unused columns, correlated pairs, weak
    directions and kept suspects."""
    warnings: list[str] = []
    if dataset.ignored:
        warnings.append(f"columns not used: {', '.join(dataset.ignored)}")
    if correlations:
        warnings.append(
            f"{len(correlations)} parameter pair(s) correlated beyond |rho| > "
            f"{CORRELATION_LIMIT}: their individual values are poorly determined"
        )
    if report.weak:
        warnings.append(
            f"{len(report.weak)} direction(s) barely identifiable (see singular values)"
        )
    if suspects and not options.drop_outliers:
        warnings.append(f"{len(suspects)} suspected outlier(s) kept; rerun with --drop-outliers "
                        "to leave them out")  # fmt: skip
    return warnings


def _renamed(calibrated: Robot, nominal: Robot, path: str, method: str) -> Robot:
    from dataclasses import replace

    return replace(
        calibrated,
        name=f"{nominal.name}_calibrated",
        source=f"robcal calibrate ({method}) of {nominal.name} from {path}",
    )
