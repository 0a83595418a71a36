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
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from robcal import adequacy as adq
from robcal import streamed_calibration as streamed
from robcal.assessment import (
    Determination,
    Implausible,
    JointUse,
    determination,
    implausible,
    joint_usage,
    summary_sentence,
)
from robcal.checks import (
    MIN_MOVE_MM,
    Suspect,
    check_dataset,
    check_pose_count,
    close_poses,
    robust_outliers,
    steps,
    tcp_contradictions,
)
from robcal.errors import DataError, InputError
from robcal.estimators import METHODS, Estimate, robust_lm
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import maximum_a_posteriori, residual_noise
from robcal.estimators.streamed import Prior, start_at
from robcal.estimators.streamed import fit as fit_streamed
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
from robcal.metrics import ErrorStats, error_stats, robust_scale
from robcal.parameters import ParameterSpace, parse_tolerances, with_tolerances
from robcal.problems import Problem
from robcal.problems.base import ProblemBase
from robcal.problems.chain import JOINT_BLOCKS, JointBlock, joint_block
from robcal.problems.prior import PriorProblem
from robcal.problems.streamed import Stream, one_thread
from robcal.robot import Robot, mdh_names, parallel_betas
from robcal.sanity import check_joint_units, check_reading_scale, impossible_readings
from robcal.simulation import sample_configurations
from robcal.splits import SplitSpec, blocked_folds, describe, parse_split, split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations
#: Candidates a user may add beyond the MDH parameters and anchors (``--extras``): ``tool``
#: (tool.x/y/z), ``offset`` and ``scale`` (each station's zero and linear scale error),
#: ``sensor-poly`` (each station's quadratic term ``sensor.quad``, also spelt
#: ``sensor-poly:2``), ``pulley`` (each station's guide-pulley radius ``sensor.radius``),
#: ``beta`` (Hayati's tilt of every joint nominally parallel to the one before).
EXTRAS = ("tool", "offset", "scale", "sensor-poly", "pulley", "beta")
#: The sensor term of a station (:data:`robcal.measurements.point_distance.TERMS`) each
#: sensor extra frees.
SENSOR_EXTRAS = {"offset": "offset", "scale": "scale", "sensor-poly": "quad", "pulley": "radius"}
CORRELATION_LIMIT = 0.95
#: Stated accuracy of one reading (mm, 1 sigma) when neither ``--sigma`` nor the column map gives
#: one: a draw-wire sensor as in the paper (R = 1e-4 mm^2), a laser tracker's point at a few
#: metres (about +-(15 um + 6 um/m) maximum permissible error).
INSTRUMENT_SIGMA = {"distance": 0.01, "position": 0.02}
#: ``--prior`` values.
PRIORS = ("tolerance", "none")
#: The column ``calibrate`` reads the payload of each pose from (kg), with ``--extras compliance``.
PAYLOAD_COLUMN = "payload_kg"
#: Tolerance scalings of the prior-strength curve (then no prior), and its blocked folds.
CURVE_FACTORS = (0.5, 1.0, 2.0, 4.0)
CURVE_FOLDS = 5
#: Poses a streamed fit's prior-strength curve uses at most (every k-th in row order).
CURVE_POSES = 20_000
#: The unconstrained fit "much better" than the default: below this share of its RMS.
CURVE_MUCH_BETTER = 0.8
#: The residual RMS above this many stated sigmas: the model does not explain the data.
ADEQUACY_LIMIT = 3.0
#: Configurations sampled for the predicted accuracy inside the campaign and over the limits.
OUTSIDE_SAMPLES = 2000
#: ``solver`` values: the streamed fits apply to the default ``lm`` method.
SOLVERS = ("streamed", "dense")


def known_extras() -> tuple[str, ...]:
    """:data:`EXTRAS` and every registered joint block (:mod:`robcal.problems.chain`)."""
    return EXTRAS + tuple(n for n in JOINT_BLOCKS if n not in EXTRAS)


def _joint_blocks(robot: Robot, extras: Sequence[str]) -> tuple[JointBlock, ...]:
    return tuple(joint_block(e, robot) for e in extras if e in JOINT_BLOCKS)


def _block_names(robot: Robot, blocks: Sequence[JointBlock]) -> list[str]:
    return [r.name for b in blocks for r in b.parameters(robot)]


def parse_extras(text: str) -> tuple[str, ...]:
    """The extra candidates named in ``text`` (comma-separated), each once, in the order given.

    ``sensor-poly:2`` is read as ``sensor-poly`` (the quadratic term); another degree is refused.

    Raises
    ------
    InputError
        Naming the first unknown value and listing :func:`known_extras`.
    """
    given = [t.strip() for t in text.split(",") if t.strip()]
    for k, name in enumerate(given):
        head, sep, degree = name.partition(":")
        if head == "sensor-poly" and sep:
            if degree.strip() != "2":
                raise InputError(
                    f"--extras: {name!r}: the sensor polynomial has degree 2 only (sensor.quad, "
                    "the L**2 term); the linear term is --extras scale, the zero --extras offset"
                )
            given[k] = head
    names = tuple(dict.fromkeys(given))
    known = known_extras()
    for name in names:
        if name not in known:
            raise InputError(f"--extras: unknown {name!r}; expected {', '.join(known)}")
    return names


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
    min_move_mm : float, optional
        ``None`` (default): consecutive poses closer than :data:`robcal.checks.MIN_MOVE_MM`
        are counted in a warning and kept. A number: poses closer than that to the last kept
        one are left out and listed; 0 keeps all without a word.
    tcp_tol_mm : float
        Tolerance of the controller-TCP consistency check (mm).
    prior : {"tolerance", "none"}
        A maximum a posteriori fit with the tolerances as prior, or the unregularized fit.
    tolerance : str
        ``--tolerance`` text overriding the robot's tolerances (``"a=1,alpha=0.1"``, mm and deg).
    split : str
        ``random``, ``blocked`` or ``column:NAME`` (:func:`robcal.splits.parse_split`).
    sigma : float, optional
        Stated accuracy of one reading (mm); default the column map's, else
        :data:`INSTRUMENT_SIGMA`.
    curve : bool
        Compute the prior-strength curve (blocked 5-fold validation at several tolerances).
    payload_column : str
        The column of the payload's mass at each pose (kg), read when ``extras`` holds
        ``compliance`` and the file has it; without it the robot's payload holds for every pose.
    solver : {"streamed", "dense"}
        With the default ``lm`` method, ``streamed`` reduces the readings a chunk of poses at a
        time (:mod:`robcal.streamed_calibration`: memory independent of the Jacobian, no work
        done twice); ``dense`` builds the whole Jacobian, as every other method does.
    """

    method: str = "lm"
    holdout: float = 0.2
    kfold: int = 0
    extras: tuple[str, ...] = ()
    subset: tuple[str, ...] | None = None
    drop_outliers: bool = False
    seed: int = 0
    min_move_mm: float | None = None
    tcp_tol_mm: float = 1.0
    prior: str = "tolerance"
    tolerance: str = ""
    split: str = "random"
    sigma: float | None = None
    curve: bool = True
    payload_column: str = PAYLOAD_COLUMN
    solver: str = "streamed"

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise InputError(f"--solver: unknown {self.solver!r}; expected "
                             f"{' or '.join(SOLVERS)}")  # fmt: skip
        if self.prior not in PRIORS:
            raise InputError(f"--prior: unknown {self.prior!r}; expected {' or '.join(PRIORS)}")
        parse_split(self.split)
        if self.sigma is not None and not (np.isfinite(self.sigma) and self.sigma > 0):
            raise InputError(f"--sigma must be a positive number of mm, got {self.sigma}")
        if self.min_move_mm is not None and not self.min_move_mm >= 0:
            raise InputError(f"--min-move must be 0 or more mm, got {self.min_move_mm}")
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r}; known: {', '.join(METHODS)}")
        bad = [e for e in self.extras if e not in known_extras()]
        if bad:
            raise InputError(
                f"unknown extra candidate(s) {bad}; expected {', '.join(known_extras())}"
            )
        if self.kfold == 1 or self.kfold < 0:
            raise InputError(f"--kfold must be 0 (a hold-out) or at least 2 folds, got "
                             f"{self.kfold}")  # fmt: skip
        if self.kfold <= 1 and not 0.0 < self.holdout < 1.0:
            raise InputError(f"the hold-out fraction must lie in (0, 1), got {self.holdout}")


@dataclass(frozen=True)
class ParameterRow:
    """One identified parameter: nominal value, identified error, its standard deviation, its
    tolerance (None when free) and how well the data determine it."""

    name: str
    unit: str
    nominal: float
    error: float
    std: float
    tolerance: float | None = None
    status: str = ""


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


#: The calibrated model must beat the better baseline on more validation poses than chance
#: would give: a one-sided sign test at this level.
HELPS_P = 0.05
#: A suspect this many robust sigma off (and beyond 20 stated sigmas) is a gross error: no fit
#: but a robust one survives it, so it stops the run unless left out or fitted robustly.
GROSS_Z = 1000.0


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


@dataclass(frozen=True)
class Trust:
    """What the result can be trusted for (see :mod:`robcal.assessment`)."""

    determination: list[Determination]
    implausible: list[Implausible]
    joints: list[JointUse]
    sentence: str | None
    adequacy: adq.Adequacy
    structure: list[adq.Structure]
    outside: adq.OutsideAccuracy
    serial: float = 0.0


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


def reading_sigma(data: Dataset, options: CalibrationOptions) -> float:
    """The stated accuracy of one reading (mm): ``--sigma``, the column map's, or the
    instrument's default (:data:`INSTRUMENT_SIGMA`)."""
    if options.sigma is not None:
        return options.sigma
    if data.columns.sigma is not None:
        return data.columns.sigma
    return INSTRUMENT_SIGMA[data.kind]


def start_model(
    robot: Robot, data: Dataset, with_offset: bool, sigma: float | None = None
) -> Model | Position:
    """Anchors (and offsets) that best fit the readings with the nominal robot, per station; for
    a position file, the tracker pose that best maps the nominal tool points onto the readings.
    Each model states ``sigma`` (default :data:`INSTRUMENT_SIGMA`)."""
    sig = INSTRUMENT_SIGMA[data.kind] if sigma is None else sigma
    points = tool_points(robot, data.q)
    if data.positions is not None:
        if len(data.station_labels) > 1:
            raise DataError(f"{data.path}: positions from several instruments in one file are not "
                            "supported; calibrate from one tracker set-up at a time")  # fmt: skip
        return replace(fit_instrument(points, data.positions), sigma=sig)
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
        sensors.append(PointDistance((anchor[0], anchor[1], anchor[2]), offset=offset, sigma=sig))
    if len(sensors) == 1 and data.station_labels == ("",):
        return sensors[0]
    return DistanceStations(tuple(sensors), data.station_labels)


def candidates(robot: Robot, model: Model | Position, extras: Sequence[str]) -> list[str]:
    """MDH parameters, every anchor (or the tracker pose and the tool point), and the extras.

    The anchors are chosen by block (``anchor``); the sensor terms by the model's own layout
    (:meth:`~robcal.measurements.PointDistance.term_names`), never by guessing from a name:
    ``offset`` adds each station's zero (mm), ``scale`` its linear scale error, ``sensor-poly``
    its quadratic term ``sensor.quad`` (1/mm) and ``pulley`` its guide-pulley radius
    ``sensor.radius`` (mm), station by station, in the model's order.
    """
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    tool = [r.name for r in robot.parameters() if r.block == "tool"]
    betas = parallel_betas(robot) if "beta" in extras else []
    if isinstance(model, Position):
        return names + tool + [r.name for r in model.parameters()] + betas
    wanted = {n for e in extras if e in SENSOR_EXTRAS for n in model.term_names(SENSOR_EXTRAS[e])}
    names += [r.name for r in model.parameters() if r.block == "anchor" or r.name in wanted]
    return names + (tool if "tool" in extras else []) + betas


def pose_loads(data: Dataset, options: CalibrationOptions) -> dict[str, FloatArray]:
    """The per-pose data of the joint blocks: the payload's mass at each pose (kg) from
    ``options.payload_column``, when compliance is identified and the file has that column."""
    col = options.payload_column
    if "compliance" not in options.extras or col not in data.others:
        return {}
    from robcal.problems.compliance import PAYLOAD_KG

    text = data.others[col]
    try:
        kg = np.array([float(v) for v in text], dtype=np.float64)
    except ValueError:
        bad = next(i for i, v in enumerate(text) if not _is_number(v))
        raise DataError(f"{data.path} row {int(data.rows[bad])}, column {col!r}: expected a "
                        f"payload in kg, got {text[bad]!r}") from None  # fmt: skip
    if not np.all(np.isfinite(kg)) or np.any(kg < 0):
        bad = int(np.flatnonzero(~np.isfinite(kg) | (kg < 0))[0])
        raise DataError(f"{data.path} row {int(data.rows[bad])}, column {col!r}: a payload must "
                        f"be a mass of 0 kg or more, got {text[bad]!r}")  # fmt: skip
    return {PAYLOAD_KG: kg}


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _problem(robot: Robot, data: Dataset, options: CalibrationOptions) -> Problem:
    model = start_model(robot, data, "offset" in options.extras, reading_sigma(data, options))
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    blocks = _joint_blocks(robot, options.extras)
    free = (*candidates(robot, model, options.extras), *_block_names(robot, blocks))
    problem = Problem(robot, model, data.q, readings, free, data.station, blocks=blocks,
                      pose_data=pose_loads(data, options))  # fmt: skip
    if options.tolerance:
        records = problem.space.records
        stated = parse_tolerances(options.tolerance, records)
        problem.space = ParameterSpace(with_tolerances(records, stated), problem.free)
    return problem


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


class _Curve(NamedTuple):
    points: tuple[tuple[float | None, float], ...]
    baseline: float
    poses: int
    unconverged: tuple[float | None, ...]


@dataclass(frozen=True)
class _Fit:
    problem: Problem  # the free set chosen, no prior: predictions and residuals in mm
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None  # the prior's whitening level (mm), None without prior
    streamed: streamed.StreamedFit | None = None

    @cached_property
    def baseline(self) -> Estimate:
        """The tool-fitted baseline on the same poses (computed once)."""
        if self.streamed is None:
            return _tool_baseline(self.problem)
        return streamed.baseline(self.streamed, _baseline_names(self.problem))


def _streams(options: CalibrationOptions) -> bool:
    return options.solver == "streamed" and options.method == "lm"


def _fit(
    robot: Robot, data: Dataset, options: CalibrationOptions, factor: float | None = 1.0
) -> _Fit:
    """Identify on ``data``: with the tolerance prior scaled by ``factor`` when the options
    ask for a prior and ``factor`` is not None, else unregularized."""
    problem = _problem(robot, data, options)
    if problem.n_measurements <= problem.n_free:  # else enough whatever the rank (<= n_free)
        needed = len(options.subset) if options.subset else structural_rank(problem, options.seed)
        check_pose_count(problem.n_measurements, needed, data.path)
    no_prior = options.prior == "none" or factor is None
    if _streams(options):
        fit = streamed.identify(problem, options.subset, None if no_prior else factor)
        check_pose_count(problem.n_measurements, len(fit.report.chosen), data.path)
        return _Fit(fit.stream.problem, fit.report, fit.estimate, fit.noise, fit)  # type: ignore[arg-type]
    report = analyze(problem, subset=options.subset)
    check_pose_count(problem.n_measurements, len(report.chosen), data.path)
    free = problem.with_free(report.chosen)
    estimate, noise = identify(free, options, None if no_prior else factor)
    return _Fit(free, report, estimate, noise)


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


def _baseline_names(problem: ProblemBase) -> list[str]:
    """The tool-fitted baseline's candidates: the instrument parameters of ``problem``'s free
    set plus ``tool.x/y/z``."""
    k = problem.chain.n_parameters
    instrument = [n for n, i in zip(problem.free, problem.free_index, strict=True) if i >= k]
    return instrument + [r.name for r in problem.space.records if r.block == "tool"]


def _tool_baseline(problem: ProblemBase) -> Estimate:
    """The nominal robot with the instruments and the tool point fitted (LM, no prior): the
    instrument parameters of ``problem``'s free set plus ``tool.x/y/z``, less whatever the data
    cannot identify."""
    candidate = problem.with_free(_baseline_names(problem))
    return levenberg_marquardt(candidate.with_free(analyze(candidate).chosen))


def per_pose(problem: Problem, residuals: FloatArray) -> FloatArray:
    """One error per pose (mm): the residual itself for distances, its length for positions."""
    k = problem.model.n_outputs
    return residuals if k == 1 else np.linalg.norm(residuals.reshape(-1, k), axis=1)


def _predict_other(
    problem: Problem, estimate_full: FloatArray, data: Dataset, options: CalibrationOptions
) -> FloatArray:
    """Errors (mm) of a fitted problem's model on other poses of the same stations, with those
    poses' own loads (:func:`pose_loads`)."""
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    loads = pose_loads(data, options)
    predicted = problem.predict(estimate_full, data.q, data.station, loads)
    return per_pose(problem, predicted - readings)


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
    with one_thread() if _streams(opts) else nullcontext():
        return _calibrate(robot, dataset, opts, progress or (lambda stage: None))


def _calibrate(
    robot: Robot, dataset: Dataset, opts: CalibrationOptions, say: Callable[[str], None]
) -> CalibrationResult:
    say("checking the data")
    notes: list[str] = []
    data, dropped, tcp_flags = _prepare(dataset, robot, opts, notes)
    spec = parse_split(opts.split)
    folds, fit_rows = _split(data, opts, spec)

    say("identifying")
    fit = _fit(robot, data.select(fit_rows), opts)
    screening = _screening(fit, opts.method)
    _refuse_gross(fit.problem, screening, data, dataset.path, opts)
    suspects = _suspects(fit.problem, screening, data.rows[fit_rows])
    if suspects and opts.drop_outliers:
        bad = {s.row for s in suspects}
        dropped += sorted(bad)
        data, fit_rows, folds = _without_rows(data, bad, fit_rows, folds)
        say("identifying without the outliers")
        fit = _fit(robot, data.select(fit_rows), opts)
    problem, report, estimate = fit.problem, fit.report, fit.estimate

    validation = _validate(robot, data, folds, fit, opts, spec, say)
    curve = _prior_curve(robot, data, opts, fit, say) if opts.curve else _Curve((), np.nan, 0, ())
    say("assessing the result")
    trust = _trust(problem, estimate, data.select(fit_rows), opts)

    calibrated_robot, fitted_model = problem.split(estimate.full)
    calibrated_robot = _with_blocks(calibrated_robot, problem, estimate.full)
    calibrated_robot = _renamed(calibrated_robot, robot, dataset.path, opts.method)
    correlations = _correlations(estimate)
    prior = PriorSummary(opts.prior, fit.noise, curve.points, float(curve.baseline), curve.poses,
                         curve.unconverged)  # fmt: skip
    warnings = notes + _warnings(dataset, correlations, report, suspects, opts)
    warnings += _filter_warning(opts)
    warnings += _trust_warnings(trust, prior, validation, data, robot, spec)
    return CalibrationResult(
        nominal=robot,
        calibrated=calibrated_robot,
        model=fitted_model,
        report=report,
        estimate=estimate,
        parameters=_parameter_rows(problem, estimate, trust),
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


def _prepare(
    dataset: Dataset, robot: Robot, options: CalibrationOptions, notes: list[str]
) -> tuple[Dataset, list[int], list[Suspect]]:
    """The checks before any fit: units, values, impossible readings, close poses and the
    controller's TCP; the poses kept, the rows left out and the TCP contradictions."""
    check_joint_units(dataset, robot)
    check_dataset(dataset, robot, relative="offset" in options.extras)
    pose_loads(dataset, options)  # a bad payload cell is refused before any fit
    points = tool_points(robot, dataset.q)  # the nominal tool points, once for every check
    data, dropped = _impossible(dataset, robot, options, notes, points)
    data, thinned = _thin(data, robot, options, notes, points if data is dataset else None)
    dropped += thinned
    tcp_flags = tcp_contradictions(data, robot, options.tcp_tol_mm)
    if tcp_flags and options.drop_outliers:
        flagged = {s.row for s in tcp_flags}
        dropped += sorted(flagged)
        data = data.select(~np.isin(data.rows, list(flagged)))
    return data, dropped, tcp_flags


def _parameter_rows(problem: Problem, estimate: Estimate, trust: Trust) -> list[ParameterRow]:
    """One row per identified parameter: nominal, error, std, tolerance, what the data say."""
    return parameter_rows(problem, estimate, trust.determination)


def parameter_rows(
    problem: ProblemBase, estimate: Estimate, found: Sequence[Determination]
) -> list[ParameterRow]:
    """One row per free parameter of ``problem`` (any problem): nominal, error, std,
    tolerance and its ``found`` status (:func:`robcal.assessment.determination`)."""
    status = {d.name: d.status for d in found}
    return [
        ParameterRow(r.name, r.unit, float(x0), float(d), float(sd), r.tolerance, status[r.name])
        for r, x0, d, sd in zip(
            problem.space.free_records, problem.x_ref[problem.free_index], estimate.delta,
            estimate.std, strict=True,
        )
    ]  # fmt: skip


def _impossible(
    dataset: Dataset,
    robot: Robot,
    options: CalibrationOptions,
    notes: list[str],
    points: FloatArray | None = None,
) -> tuple[Dataset, list[int]]:
    """Check the readings' scale (:mod:`robcal.sanity`); readings no robot near the nominal can
    produce stop the run, or are left out and listed with ``drop_outliers``. ``points``: the
    nominal tool points at ``dataset.q``, when the caller has them."""
    bad = impossible_readings(dataset, robot, points)
    check_reading_scale(dataset, robot, bad if bad.size <= dataset.n_poses // 2 else bad[:0],
                        points)  # fmt: skip
    if bad.size == 0:
        return dataset, []
    rows = [int(r) for r in dataset.rows[bad]]
    shown = ", ".join(str(r) for r in rows[:10]) + (", ..." if len(rows) > 10 else "")
    what = "reading" if dataset.positions is None else "position"
    if not options.drop_outliers:
        first = int(bad[0])
        if dataset.positions is None:
            value = f"{dataset.distance[first]:.6g} mm"
        else:
            value = "(" + ", ".join(f"{v:.6g}" for v in dataset.positions[first]) + ") mm"
        raise DataError(
            f"{dataset.path} row {rows[0]}: {what} {value} is farther from the others than the "
            f"tool can move, so no robot near {robot.name} produces it ({len(rows)} such row(s): "
            f"{shown}); correct them, or --drop-outliers leaves them out"
        )
    notes.append(f"{len(rows)} impossible {what}(s) left out (--drop-outliers): rows {shown}")
    return dataset.select(np.setdiff1d(np.arange(dataset.n_poses), bad)), rows


def _thin(
    dataset: Dataset,
    robot: Robot,
    options: CalibrationOptions,
    notes: list[str],
    points: FloatArray | None = None,
) -> tuple[Dataset, list[int]]:
    """Close consecutive poses: counted in a note by default, left out on an explicit
    ``min_move_mm`` (their rows listed in the note and returned)."""
    if dataset.n_poses < 2:
        return dataset, []
    if options.min_move_mm is None:
        step = steps(dataset, robot, points)
        n_close = int(np.sum(step < MIN_MOVE_MM))
        if n_close:
            notes.append(
                f"{n_close} pose(s) lie closer than {MIN_MOVE_MM:g} mm to the pose before (median "
                f"step {np.median(step):.2f} mm); the paper asks for more than {MIN_MOVE_MM:g} mm "
                "between calibration poses. They are kept: --min-move MM leaves them out, "
                "--min-move 0 silences this"
            )  # fmt: skip
        return dataset, []
    close = close_poses(dataset, robot, options.min_move_mm)
    if close.size == 0:
        return dataset, []
    rows = [int(r) for r in dataset.rows[close]]
    keep = np.setdiff1d(np.arange(dataset.n_poses), close)
    if keep.size < 2:
        raise DataError(f"{dataset.path}: --min-move {options.min_move_mm:g} leaves "
                        f"{keep.size} pose(s); lower it or use --min-move 0")  # fmt: skip
    shown = ", ".join(str(r) for r in rows[:30]) + (", ..." if len(rows) > 30 else "")
    notes.append(f"{len(rows)} pose(s) closer than {options.min_move_mm:g} mm to the last kept "
                 f"pose left out (--min-move): rows {shown}")  # fmt: skip
    return dataset.select(keep), rows


def _split(
    data: Dataset, options: CalibrationOptions, spec: SplitSpec
) -> tuple[list[IntArray], IntArray]:
    """Validation folds and the poses the fit uses (indices into ``data``; see
    :func:`robcal.splits.split`)."""
    groups = data.groups(spec.column) if spec.kind == "column" and spec.column else None
    return split(data.n_poses, spec, options.holdout, options.kfold, options.seed, groups,
                 data.path)  # fmt: skip


def _screening(fit: _Fit, method: str) -> Estimate:
    """A robust fit to judge readings by (the estimate itself for ``lm_robust``): a plain fit
    spreads a gross error over its neighbours and would flag good readings with it. A streamed
    fit's runs on a subsample (:func:`robcal.streamed_calibration.screening_fit`)."""
    if method == "lm_robust":
        return fit.estimate
    return robust_lm(fit.problem) if fit.streamed is None else streamed.screening_fit(fit.problem)


def _suspects(problem: Problem, screening: Estimate, rows: NDArray[np.intp]) -> list[Suspect]:
    """Readings the robust ``screening`` fit puts far off, by file row (``rows``: those of the
    fit's poses)."""
    return robust_outliers(per_pose(problem, screening.residuals), rows)


def _refuse_gross(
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
    every = _predict_other(problem, screening.full, data, options)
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
    fitted: _Fit,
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
            fit = _fit(robot, data.select(train), options)
        else:
            say("validating")
            fit = fitted
        held = data.select(np.sort(fold))
        baseline = fit.baseline
        before.append(_predict_other(fit.problem, fit.problem.full(), held, options))
        tool.append(_predict_other(fit.problem, baseline.full, held, options))
        after.append(_predict_other(fit.problem, fit.estimate.full, held, options))
        val_rows.append(held.rows)
    return Validation(
        describe(spec, options.holdout, options.kfold, folds),
        np.concatenate(val_rows),
        np.concatenate(before),
        np.concatenate(after),
        np.concatenate(tool),
    )


def _rms(errors: list[FloatArray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))


def _prior_curve(
    robot: Robot,
    data: Dataset,
    options: CalibrationOptions,
    fitted: _Fit,
    say: Callable[[str], None],
) -> _Curve:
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
    trains = [_problem(robot, data.select(np.setdiff1d(np.arange(data.n_poses), fold)), options)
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
            errors.append(_predict_other(train, fit.full, data.select(fold), options))
            if not fit.converged and factor not in unconverged:
                unconverged.append(factor)
        out.append((factor, _rms(errors)))
    baseline = [_predict_other(train, _tool_baseline(train).full, data.select(fold), options)
                for fold, train in zip(folds, trains, strict=True)]  # fmt: skip
    return _Curve(tuple(out), _rms(baseline), data.n_poses, tuple(unconverged))


def _same_reference(problem: Problem, data: Dataset, options: CalibrationOptions) -> Problem:
    """``data``'s poses as a problem with ``problem``'s reference model and parameter records,
    so that its errors mean what ``problem``'s mean."""
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    out = Problem(problem.robot, problem.model, data.q, readings, problem.free, data.station,
                  blocks=problem.chain.blocks, pose_data=pose_loads(data, options))  # fmt: skip
    out.space = problem.space
    return out


def _streamed_curve(
    robot: Robot,
    data: Dataset,
    options: CalibrationOptions,
    fitted: _Fit,
    noise: float,
    say: Callable[[str], None],
) -> _Curve:
    """:func:`_prior_curve` for a streamed fit.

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
    whole = _same_reference(fitted.problem, thin, options)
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
        errors = [_predict_other(main, main.full(p.delta), h, options) for p, h in
                  zip(points, held, strict=True)]  # fmt: skip
        out.append((factor, _rms(errors)))
    base = fitted.baseline
    tool = whole.with_free(base.names)
    errors = []
    for train, h in zip(trains, held, strict=True):
        stream = Stream.of(tool.subset(train))
        point = fit_streamed(stream, start_at(stream, base.delta))[0]
        errors.append(_predict_other(tool, tool.full(point.delta), h, options))
    return _Curve(tuple(out), _rms(errors), thin.n_poses, tuple(unconverged))


def _trust(
    problem: Problem, estimate: Estimate, data: Dataset, options: CalibrationOptions
) -> Trust:
    """Determination, plausibility, joint usage, adequacy, residual structure and predicted
    accuracy of the main fit (``data``: the poses it used)."""
    records = problem.space.free_records
    found = determination(records, estimate.std)
    usage = joint_usage(data.q, problem.robot)
    sentence = summary_sentence(usage, found, prior=options.prior != "none")
    residuals = per_pose(problem, estimate.residuals)
    reading = data.distance if data.positions is None else np.linalg.norm(data.positions, axis=1)
    variables = {
        f"joint {j + 1}": (np.degrees(data.q[:, j]), "deg") for j in range(data.q.shape[1])
    }
    variables["reading"] = (reading, "mm")
    variables["row order"] = (data.rows.astype(np.float64), "row")
    outside = adq.outside_accuracy(
        problem, estimate.delta, estimate.covariance, data.q, problem.robot.q_min,
        problem.robot.q_max, n=OUTSIDE_SAMPLES, seed=options.seed,
    )  # fmt: skip
    return Trust(
        determination=found,
        implausible=implausible(records, estimate.delta, estimate.std),
        joints=usage,
        sentence=sentence,
        adequacy=adq.adequacy(estimate.residuals, float(problem.model.sigma), ADEQUACY_LIMIT),
        structure=adq.residual_structure(residuals, variables),
        outside=outside,
        serial=adq.serial_correlation(residuals[np.argsort(data.rows, kind="stable")]),
    )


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
    unused = [c for c in dataset.ignored
              if not (c == options.payload_column and "compliance" in options.extras)]  # fmt: skip
    if unused:
        warnings.append(f"columns not used: {', '.join(unused)}")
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


#: Extras whose parameters the paper's filter settings (P0 of 0.01 mm and 0.01 deg) do not fit.
_FILTER_SHY_EXTRAS = ("compliance", "pulley", "sensor-poly", "sensor-poly:2")


def _filter_warning(options: CalibrationOptions) -> list[str]:
    """A sentence when a filter (EKF, RPF) identifies terms its paper settings do not fit."""
    shy = [e for e in options.extras if e in _FILTER_SHY_EXTRAS]
    if not shy or options.method in ("lm", "lm_robust", "ls"):
        return []
    return [f"--method {options.method} with --extras {','.join(shy)}: the filters start from "
            "the paper's P0 (0.01 mm, 0.01 deg), which holds a pulley radius of 10 mm or a "
            "compliance far from where it lies; use --method lm (the default)"]  # fmt: skip


def _trust_warnings(
    trust: Trust,
    prior: PriorSummary,
    validation: Validation,
    data: Dataset,
    robot: Robot,
    spec: SplitSpec,
) -> list[str]:
    """Sentences on what the result cannot be trusted for: implausible changes, what the
    campaign cannot determine, a model that does not explain the data, a fit worse than the
    tool-fitted baseline, a split that lets neighbours validate each other, a prior the data
    fight."""
    out = [f"implausible: {x.sentence}" for x in trust.implausible]
    if trust.sentence:
        out.append(trust.sentence)
    a = trust.adequacy
    if not a.explained:
        follows = adq.dominant(trust.structure)
        where = (
            "; the residual follows "
            + ", ".join(f"{s.name} ({100 * s.trend_share:.0f}% of its variance)" for s in follows)
            if follows
            else "; the residual shows no trend with the joints, the reading or the row order"
        )
        if trust.serial > adq.SERIAL_LIMIT:
            where += (
                f"; it varies smoothly from row to row (lag-1 correlation {trust.serial:.2f}): "
                "a systematic error, not noise"
            )
        structured = bool(follows) or trust.serial > adq.SERIAL_LIMIT
        cause = (
            "Something the model lacks dominates (sensor nonlinearity, cable sag, compliance, "
            "temperature drift, backlash): see the residual-structure plots"
            if structured
            else "It looks like noise, so either the instrument is less accurate than stated "
            "or an error source varies from pose to pose without order: see the "
            "residual-structure plots"
        )
        out.append(
            f"the geometric model does not explain these data: the residual RMS "
            f"{a.residual_rms:.4g} mm is {a.ratio:.0f}x the stated accuracy of one reading "
            f"({a.sigma:g} mm; --sigma){where}. {cause}"
        )
    if validation.stats_after.rms >= validation.stats_tool.rms:
        out.append(
            f"calibration did not beat fitting the tool point alone on the validation poses "
            f"({validation.stats_after.rms:.4g} mm against {validation.stats_tool.rms:.4g} mm)"
        )
    if spec.kind == "random" and data.n_poses > 2:
        step = float(np.median(steps(data, robot)))
        if step < MIN_MOVE_MM:
            out.append(
                f"consecutive poses are close (median step {step:.2f} mm): a random split "
                "validates each pose against its neighbours on the same path; use --split "
                "blocked (or column:NAME) for a validation that means something"
            )
    curve = dict(prior.curve)
    if prior.kind == "tolerance" and None in curve and 1.0 in curve:
        free_rms, default_rms = curve[None], curve[1.0]
        if free_rms < CURVE_MUCH_BETTER * default_rms:
            out.append(
                f"without the prior the blocked validation RMS is {free_rms:.4g} mm, against "
                f"{default_rms:.4g} mm with it: the data want changes beyond any built robot's "
                "tolerance, so either the model misses an error source or the tolerances are "
                "too tight (--tolerance)"
            )
    return out


def _with_blocks(calibrated: Robot, problem: Problem, full: FloatArray) -> Robot:
    """The calibrated robot with what its joint blocks identified that a robot file carries:
    the compliance (with the reference robot's masses and payload it was identified under)."""
    from robcal.problems.compliance import Compliance

    _, blocks = problem.chain.split(full[: problem.chain.n_parameters])
    for block in blocks:
        if isinstance(block, Compliance):
            ref = block.reference
            return replace(calibrated, compliance=block.to_vector(), masses=ref.masses,
                           payload=ref.payload, gravity=ref.gravity,
                           mass_source=ref.mass_source)  # fmt: skip
    return calibrated


def _renamed(calibrated: Robot, nominal: Robot, path: str, method: str) -> Robot:
    return replace(
        calibrated,
        name=f"{nominal.name}_calibrated",
        source=f"robcal calibrate ({method}) of {nominal.name} from {path}",
    )
