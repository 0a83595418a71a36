"""Plan a calibration campaign: poses, anchors, and the accuracy they buy, before measuring.

The planner samples a candidate pool inside the constraints (:mod:`robcal.planning.candidates`),
builds each candidate's rows from the same :class:`~robcal.problems.Problem` a calibration of
the measured data will use (the nominal robot, the instrument, the identifiable subset, the
instrument's sigma and the parameters' tolerances), and chooses N by
:func:`robcal.planning.design.select`. Because the rows are whitened by the sigma and scaled by
the tolerances, ``M^-1`` is the Laplace posterior covariance of the maximum a posteriori fit
``robcal calibrate`` runs by default; the predicted validation RMS is the RMS over fresh poses of
``sqrt(v^T C v)``, each reading's linearised error. The same figures are computed for N random
poses from the same pool, and against N, so that a user sees what planning buys.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal import fanout, instruments
from robcal.assessment import Determination, determination, joint_usage, summary_sentence
from robcal.errors import InputError, TaskError
from robcal.identifiability import analyze
from robcal.kinematics import tool_point_jacobian
from robcal.measurements import DistanceStations, PointDistance, Position
from robcal.measurements.pair_distance import PairDistance
from robcal.parameters import Parameter, ParameterSpace
from robcal.pipeline.build import candidates, start_model
from robcal.planning.candidates import Constraints, Pool, cable_mask, sample_pool
from robcal.planning.contact import (
    Fixture,
    check_design,
    check_poses,
    contact_candidates,
    contact_pool,
    default_fixture,
)
from robcal.planning.design import (
    WEAK_PRIOR,
    Design,
    check_criterion,
    criterion_value,
    information,
    select,
)
from robcal.planning.pairs import pair_pool
from robcal.problems import PairProblem, Problem
from robcal.problems.chain import JOINT_BLOCKS, JointBlock, joint_block
from robcal.robot import Robot
from robcal.simulation import default_anchor

FloatArray = NDArray[np.float64]

#: Instruments ``robcal plan`` plans for: every registered one whose record says how its
#: candidate rows are made (:mod:`robcal.instruments`; aliases such as ``tracker`` are read as
#: these names).
INSTRUMENTS: tuple[str, ...] = tuple(n for n in instruments.names()
                                     if instruments.get(n).plannable)  # fmt: skip
#: Default ballbar length (mm): a common bar with one extension.
BAR_LENGTH = 150.0
#: ``robcal calibrate``'s default hold-out share (a plan too small for it is warned about).
HOLDOUT = 0.2
#: Pose counts of the predicted-accuracy curve.
CURVE_POSES: tuple[int, ...] = (10, 15, 20, 25, 30, 40, 50, 75, 100, 150, 200)
#: Random designs per pose count whose median is the random baseline.
RANDOM_DRAWS = 5
#: Fresh poses over which the validation RMS and position error are predicted.
EVALUATION_POSES = 1000
#: Candidates (a random subset of the pool) on which anchors are compared during the search.
ANCHOR_SEARCH_POOL = 4000
#: Grid points per axis of the anchor search, before the pattern search refines the best.
ANCHOR_GRID = 3
#: Halvings of the pattern search's step (the first step is a sixth of the region).
ANCHOR_REFINE = 3


@dataclass(frozen=True)
class Setup:
    """The instrument a plan is for.

    Attributes
    ----------
    instrument : str
        A name of :data:`INSTRUMENTS` (the registry's, never an alias).
    sigma : float
        Stated standard deviation of one reading (mm).
    anchors : array (n_stations, 3) or None
        Draw-wire anchors in the robot base frame (mm); None for a tracker or a ballbar.
    labels : tuple of str
        Station labels (``A``, ``B``, ...).
    bar_length : float or None
        The ballbar's length (mm); each candidate is then a pair of poses that far apart.
    fixture : Fixture or None
        A contact plan's stated planes or sockets (:mod:`robcal.planning.contact`); its labels
        are ``labels``, each candidate a contact of one of them.
    """

    instrument: str
    sigma: float
    anchors: FloatArray | None
    labels: tuple[str, ...]
    bar_length: float | None = None
    fixture: Fixture | None = None

    @property
    def pairs(self) -> bool:
        """Each reading joins two poses (a ballbar)."""
        return instruments.get(self.instrument).problem == "PairProblem"

    def with_anchors(self, anchors: FloatArray) -> Setup:
        """The same set-up with other anchors."""
        return Setup(self.instrument, self.sigma, np.asarray(anchors, float), self.labels)

    def model(self) -> PointDistance | DistanceStations | Position | PairDistance:
        """The measurement model of the set-up (anchors as planned, zero offsets): the
        registry's ``plan_model``."""
        if self.fixture is not None:
            return self.fixture.model  # type: ignore[return-value]
        make = instruments.get(self.instrument).plan_model
        assert make is not None
        return make(self.sigma, self.anchors, self.labels)  # type: ignore[no-any-return]


def make_setup(
    robot: Robot,
    instrument: str,
    sigma: float | None = None,
    anchors: Sequence[Sequence[float]] | None = None,
    stations: int = 1,
    bar_length: float | None = None,
    count: int | None = None,
    radius: float | None = None,
) -> Setup:
    """A :class:`Setup`; draw-wire anchors default to robcal's simulated stations (the
    scaled :func:`~robcal.simulation.default_anchor`, turned by 120 deg about z per station);
    a ballbar is :data:`BAR_LENGTH` long unless ``bar_length`` (mm) says otherwise; a contact
    plan states ``count`` of robcal's default planes (probe radius ``radius``, mm) or sockets
    (:func:`robcal.planning.contact.default_fixture`)."""
    try:
        instrument = instruments.get(instrument, "--instrument").name
    except InputError as exc:
        hint = str(exc).partition("; ")[2].partition(" (known")[0]
        raise InputError(f"--instrument must be one of {', '.join(INSTRUMENTS)}, got "
                         f"{instrument!r}" + (f"; {hint}" if hint else "")) from None  # fmt: skip
    if instrument not in INSTRUMENTS:
        raise InputError(f"--instrument {instrument}: not planned yet; plan one of "
                         f"{', '.join(INSTRUMENTS)}")  # fmt: skip
    if stations < 1:
        raise InputError(f"--stations must be at least 1, got {stations}")
    sig = instruments.default_sigma(instrument) if sigma is None else float(sigma)
    if not sig > 0:
        raise InputError(f"--sigma must be positive (mm), got {sigma}")
    if bar_length is not None and instrument != "ballbar":
        raise InputError("--bar-length applies to --instrument ballbar only")
    if instrument == "tracker-position":
        return Setup(instrument, sig, None, ("",))
    if instruments.get(instrument).plan_targets is not None:
        fixture = default_fixture(robot, instrument, count, sig, radius)
        return Setup(instrument, sig, None, fixture.labels, None, fixture)
    if instrument == "ballbar":
        length = BAR_LENGTH if bar_length is None else float(bar_length)
        if not length > 0:
            raise InputError(f"--bar-length must be positive (mm), got {bar_length}")
        return Setup(instrument, sig, None, ("",), length)
    if anchors is None:
        base = np.array(default_anchor(robot))
        rows = []
        for k in range(stations):
            c, s = np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3)
            rows.append((c * base[0] - s * base[1], s * base[0] + c * base[1], base[2]))
        a = np.array(rows)
    else:
        a = np.asarray(anchors, dtype=np.float64).reshape(-1, 3)
    labels = tuple(chr(ord("A") + k) for k in range(a.shape[0]))
    return Setup(instrument, sig, a, labels)


@dataclass(frozen=True)
class Units:
    """Measurement units of a pool: pose ``pose`` read by station ``station``."""

    pose: NDArray[np.intp]
    station: NDArray[np.intp]


def measurable(pool: Pool, setup: Setup, constraints: Constraints) -> Units:
    """Every (pose, station) pair of the pool whose cable length is within range."""
    n = pool.q.shape[0]
    if setup.anchors is None:
        label = np.zeros(n, dtype=np.intp) if pool.label is None else pool.label
        return Units(np.arange(n, dtype=np.intp), np.asarray(label, dtype=np.intp))
    poses, stations = [], []
    for k, anchor in enumerate(setup.anchors):
        ok = (
            np.ones(n, dtype=bool)
            if constraints.cable is None
            else cable_mask(pool.points, anchor, constraints.cable)
        )
        idx = np.flatnonzero(ok)
        poses.append(idx)
        stations.append(np.full(idx.size, k, dtype=np.intp))
    return Units(np.concatenate(poses), np.concatenate(stations))


class Rows:
    """Whitened, tolerance-scaled rows of poses for one robot, set-up and free set.

    ``blocks(q, station)`` is what :func:`~robcal.planning.design.select` chooses from;
    ``readings(q, station)`` and ``positions(q)`` are the same rows in mm (not whitened), whose
    quadratic forms with ``M^-1`` are predicted variances.
    """

    def __init__(self, robot: Robot, setup: Setup, free: Sequence[str], tolerance: str = ""):
        self.robot = robot
        self.setup = setup
        self.free = tuple(free)
        width = 2 * robot.n_joints if setup.pairs else robot.n_joints
        probe = self._problem(np.zeros((1, width)), np.zeros(1, dtype=np.intp))
        self.space = ParameterSpace(probe.with_tolerances(tolerance).space.records, self.free)
        rec = self.space.free_records
        self.records = rec
        self.scale = np.array([r.scale for r in rec])
        self.prior = np.diag([1.0 if r.tolerance is not None else WEAK_PRIOR for r in rec])
        names = [r.name for r in robot.parameters()]
        self._robot_cols = [(j, names.index(n)) for j, n in enumerate(self.free) if n in names]

    def _problem(self, q: FloatArray, station: NDArray[np.intp]) -> Problem | PairProblem:
        return problem_at(self.robot, self.setup, q, station, self.free or ("alpha[0]",))

    def readings(self, q: FloatArray, station: NDArray[np.intp]) -> FloatArray:
        """Rows of each reading in mm per scaled unit, shape (n, k, p)."""
        if q.shape[0] == 0:
            k = self.setup.model().n_outputs
            return np.zeros((0, k, len(self.free)))
        problem = self._problem(q, station)
        _, J = problem.raw_residuals(problem.full(), True)
        assert J is not None
        Jf = J[:, problem.free_index] * self.scale
        return np.asarray(Jf.reshape(q.shape[0], -1, len(self.free)))

    def blocks(self, q: FloatArray, station: NDArray[np.intp]) -> FloatArray:
        """Rows whitened by the instrument's sigma: the candidates' information blocks."""
        return self.readings(q, station) / self.setup.sigma

    def positions(self, q: FloatArray) -> FloatArray:
        """Rows of the tool point (base frame) in mm per scaled unit, shape (n, 3, p); for pairs,
        of each pair's first pose."""
        _, J = tool_point_jacobian(self.robot, q[:, : self.robot.n_joints])
        out = np.zeros((q.shape[0], 3, len(self.free)))
        for j, i in self._robot_cols:
            out[:, :, j] = J[:, :, i] * self.scale[j]
        return out


@dataclass(frozen=True)
class Prediction:
    """What a design is predicted to give.

    Attributes
    ----------
    n_poses : int
    criteria : dict of str to float
        ``D`` (log det M), ``E`` (lambda_min M), ``O1`` and ``I`` (mean predicted tool-point
        variance, mm^2) of the design.
    validation_rms : float
        Predicted RMS error of a reading at fresh poses after calibration (mm).
    position_rms : float
        Predicted RMS of the tool-point position error at fresh poses (mm), in the frame the
        instrument defines.
    std : array (p,)
        Predicted posterior standard deviations (internal units).
    found : list of Determination
    """

    n_poses: int
    criteria: dict[str, float]
    validation_rms: float
    position_rms: float
    std: FloatArray
    found: list[Determination]


class Evaluation:
    """Fresh poses and their rows, against which designs are predicted: each pose read by
    every station, or, for contacts, each fresh contact (``label``) on its own plane or socket.
    The predicted validation RMS is of what ``robcal calibrate``'s validation reports: one
    reading's error, or for a socket the length of the ball centre's 3-vector from it."""

    def __init__(
        self, rows: Rows, q: FloatArray, n_stations: int, label: NDArray[np.intp] | None = None
    ) -> None:
        if label is None:
            st = np.repeat(np.arange(n_stations, dtype=np.intp), q.shape[0])
            qq = np.tile(q, (n_stations, 1))
        else:
            st, qq = np.asarray(label, dtype=np.intp), q
        self.readings = rows.readings(qq, st)
        self.positions = rows.positions(q)
        self.rows = rows
        self.per_pose = rows.setup.fixture is not None and self.readings.shape[1] > 1

    def predict(self, blocks: FloatArray, info: FloatArray | None = None) -> Prediction:
        """The prediction of a design with information blocks ``blocks``."""
        rows = self.rows
        M = information(blocks, rows.prior) if info is None else info
        C = np.linalg.solve(M, np.eye(M.shape[0]))
        C = 0.5 * (C + C.T)
        v = np.einsum("nkp,pq,nkq->nk", self.readings, C, self.readings)
        if self.per_pose:  # a socket's error is the length of its 3-vector
            v = np.sum(v, axis=1, keepdims=True)
        pos = np.einsum("nkp,pq,nkq->n", self.positions, C, self.positions)
        std = np.sqrt(np.maximum(np.diag(C), 0.0)) * rows.scale
        crit = {
            "D": criterion_value("D", M),
            "E": criterion_value("E", M),
            "O1": criterion_value("O1", M, blocks=blocks),
            "I": float(np.mean(pos)),
        }
        return Prediction(
            int(blocks.shape[0]), crit, float(np.sqrt(np.mean(v))), float(np.sqrt(np.mean(pos))),
            std, determination(rows.records, std),
        )  # fmt: skip


@dataclass(frozen=True)
class AnchorSearch:
    """How the anchors were chosen inside the region, and what they buy over its centre."""

    region: FloatArray  # (3, 2) mm
    centre: FloatArray  # (3,) mm
    centre_anchors: FloatArray  # (K, 3): the centre for one station, spread for several
    centre_value: float
    chosen_value: float
    centre_prediction: Prediction
    evaluated: int
    criterion: str = "D"

    @property
    def better(self) -> bool:
        """The chosen anchors are better than the centre by the criterion."""
        return _better(self.criterion, self.chosen_value, self.centre_value)


@dataclass(frozen=True)
class CurvePoint:
    """Predicted validation RMS (mm) at one pose count, planned and random (median)."""

    n_poses: int
    planned: float
    random: float


@dataclass
class Plan:
    """A planned campaign and its predicted accuracy (see :func:`plan_campaign`)."""

    robot: Robot
    setup: Setup
    criterion: str
    q: FloatArray
    station: NDArray[np.intp]
    points: FloatArray
    free: tuple[str, ...]
    eliminated: list[tuple[str, str]]
    design: Design
    planned: Prediction
    random: Prediction
    curve: list[CurvePoint]
    constraints: Constraints
    pool: Pool
    n_units: int
    sentence: str | None
    anchor_search: AnchorSearch | None = None
    warnings: list[str] = field(default_factory=list)
    audit: dict[str, Any] | None = None
    records: tuple[Parameter, ...] = ()


def _better(criterion: str, a: float, b: float) -> bool:
    """``a`` is better than ``b`` by ``criterion`` (I is minimised, the others maximised)."""
    return a < b if criterion == "I" else a > b


def problem_at(
    robot: Robot, setup: Setup, q: FloatArray, station: NDArray[np.intp], free: Sequence[str]
) -> Problem | PairProblem:
    """The calibration problem of ``setup`` at poses ``q`` with zero readings (its Jacobian does
    not depend on them): readings of each pose, or, for a ballbar, of each pair ``q[:, :n]``
    to ``q[:, n:]``."""
    make = instruments.get(setup.instrument).plan_problem
    assert make is not None
    return make(robot, setup.model(), q, station, free, joint_blocks_for(robot, free))  # type: ignore[return-value]


def joint_blocks_for(robot: Robot, names: Sequence[str]) -> list[JointBlock]:
    """The registered joint blocks (compliance, ...) that any of ``names`` belongs to, with zero
    values: planning evaluates them at the robot's own stated load (its payload)."""
    wanted = set(names)
    out = []
    for name in JOINT_BLOCKS:
        block = joint_block(name, robot)
        if any(r.name in wanted for r in block.parameters(robot)):
            out.append(block)
    return out


def configurations(robot: Robot, q: FloatArray) -> FloatArray:
    """Every robot configuration of planned units (both poses of each ballbar pair)."""
    n = robot.n_joints
    return q if q.shape[1] == n else np.concatenate([q[:, :n], q[:, n:]])


def identifiable_subset(
    robot: Robot, setup: Setup, q: FloatArray, station: NDArray[np.intp], extras: Sequence[str]
) -> tuple[tuple[str, ...], list[tuple[str, str]]]:
    """The subset ``robcal calibrate`` would identify from these poses, and the eliminated
    parameters with the reason in words."""
    held = None
    if setup.fixture is not None:
        probe = problem_at(robot, setup, q, station, ("alpha[0]",))
        names, held = contact_candidates(robot, probe, extras)  # type: ignore[arg-type]
    else:
        names = candidates(robot, setup.model(), extras)  # type: ignore[arg-type]
    for extra in extras:
        if extra in JOINT_BLOCKS:
            names += [r.name for r in joint_block(extra, robot).parameters(robot)]
    report = analyze(problem_at(robot, setup, q, station, names))
    return report.chosen, [(e.name, e.reason) for e in report.eliminated] + ([held] if held
                                                                             else [])  # fmt: skip


class _Planner:
    """The pool, the rows and the evaluation poses of one planning run."""

    def __init__(
        self,
        robot: Robot,
        setup: Setup,
        constraints: Constraints,
        pool: Pool,
        free: Sequence[str],
        criterion: str,
        tolerance: str,
        rng: np.random.Generator,
    ) -> None:
        self.robot = robot
        self.constraints = constraints
        self.pool = pool
        self.criterion = criterion
        self.tolerance = tolerance
        self.free = tuple(free)
        self.rng = rng
        self.eliminated: list[tuple[str, str]] = []
        n_eval = min(EVALUATION_POSES, pool.q.shape[0])
        pick = rng.choice(pool.q.shape[0], n_eval, replace=False)
        self.eval_q = pool.q[pick]
        self.eval_label = None if pool.label is None else pool.label[pick]
        self.set_anchors(setup)

    def set_anchors(self, setup: Setup) -> None:
        """Rows, units and evaluation for ``setup``'s anchors."""
        self.setup = setup
        self.rows = Rows(self.robot, setup, self.free, self.tolerance)
        self.units = measurable(self.pool, setup, self.constraints)
        self.blocks = self.rows.blocks(self.pool.q[self.units.pose], self.units.station)
        self.evaluation = Evaluation(self.rows, self.eval_q, len(setup.labels), self.eval_label)

    def targets(self) -> FloatArray | None:
        """Rows the I criterion averages (tool positions at the evaluation poses)."""
        return self.evaluation.positions if self.criterion == "I" else None

    def choose(self, n: int, exchange: bool = True, fixed: FloatArray | None = None) -> Design:
        """The best ``n`` units by the criterion."""
        if n > self.blocks.shape[0]:
            raise InputError(f"only {self.blocks.shape[0]} candidate poses are measurable "
                             f"within the constraints; cannot plan {n}: widen the constraints "
                             "or the cable range, or raise --candidates")  # fmt: skip
        return select(self.blocks, n, self.criterion, prior=self.rows.prior, fixed=fixed,
                      targets=self.targets(), exchange=exchange)  # fmt: skip

    def random_prediction(self, n: int, fixed: FloatArray | None = None) -> Prediction:
        """Median prediction (by validation RMS) of :data:`RANDOM_DRAWS` random designs."""
        preds = []
        for _ in range(RANDOM_DRAWS):
            idx = self.rng.choice(self.blocks.shape[0], n, replace=False)
            B = self.blocks[idx] if fixed is None else np.concatenate([fixed, self.blocks[idx]])
            preds.append(self.evaluation.predict(B))
        preds.sort(key=lambda p: p.validation_rms)
        return preds[len(preds) // 2]

    def predict(self, design: Design, fixed: FloatArray | None = None) -> Prediction:
        """The prediction of a chosen design (with any fixed blocks)."""
        B = self.blocks[design.chosen]
        return self.evaluation.predict(B if fixed is None else np.concatenate([fixed, B]))

    def planned_rms(self, n: int) -> float:
        """Predicted validation RMS of the best ``n`` units (draws nothing)."""
        return self.predict(self.choose(n)).validation_rms

    def curve(
        self, poses: Sequence[int], workers: int = 1, scheduler: str | None = None
    ) -> list[CurvePoint]:
        """Planned and random predicted validation RMS at each pose count.

        The planned designs (the exchange algorithm at each count, most of the time) run
        through :func:`robcal.fanout.run` when ``workers > 1`` or ``scheduler`` is given; they
        draw nothing, and the random designs are drawn here in the order of the counts, so the
        curve is the same either way.
        """
        counts = [int(n) for n in poses]
        if any(n > self.blocks.shape[0] for n in counts):
            counts = counts[: next(i for i, n in enumerate(counts) if n > self.blocks.shape[0])]
        if workers > 1 or scheduler is not None:
            outcomes = fanout.run(self.planned_rms, counts, workers=workers, scheduler=scheduler)
            failed = [o for o in outcomes if o.error is not None]
            if failed:
                raise TaskError(f"the planned design of {counts[failed[0].index]} poses "
                                f"failed: {failed[0].error}")  # fmt: skip
            planned = [float(o.value) for o in outcomes if o.value is not None]
        else:
            planned = [self.planned_rms(n) for n in counts]
        return [CurvePoint(n, p, self.random_prediction(n).validation_rms)
                for n, p in zip(counts, planned, strict=True)]  # fmt: skip


def _anchor_value(planner: _Planner, sub: NDArray[np.intp], anchors: FloatArray, n: int) -> float:
    """Criterion of a greedy design of ``n`` poses from the sub-pool with ``anchors``."""
    setup = planner.setup.with_anchors(anchors)
    pool = planner.pool
    small = Pool(pool.q[sub], pool.points[sub], pool.drawn, pool.rejected)
    units = measurable(small, setup, planner.constraints)
    if units.pose.size < n:
        return -np.inf if planner.criterion != "I" else np.inf
    rows = Rows(planner.robot, setup, planner.free, planner.tolerance)
    blocks = rows.blocks(small.q[units.pose], units.station)
    targets = None
    if planner.criterion == "I":
        targets = rows.positions(planner.eval_q[: min(300, planner.eval_q.shape[0])])
    d = select(blocks, n, planner.criterion, prior=rows.prior, targets=targets, exchange=False)
    return d.value


def _search_anchors(
    planner: _Planner, region: FloatArray, n: int, stations: int
) -> tuple[FloatArray, int]:
    """Anchors in ``region`` by a grid, then a pattern search, station by station."""
    c = planner.criterion
    sub = planner.rng.choice(
        planner.pool.q.shape[0], min(ANCHOR_SEARCH_POOL, planner.pool.q.shape[0]), replace=False
    )
    lo, hi = region[:, 0], region[:, 1]
    f = (np.arange(ANCHOR_GRID) + 0.5) / ANCHOR_GRID
    grid = np.stack(np.meshgrid(*[lo[i] + f * (hi[i] - lo[i]) for i in range(3)],
                                indexing="ij"), axis=-1).reshape(-1, 3)  # fmt: skip
    anchors = np.tile(0.5 * (lo + hi), (stations, 1))
    evaluated = 0
    for k in range(stations):  # each station's grid point, given the ones placed before it
        best, best_v = None, None
        for g in grid:
            trial = anchors.copy()
            trial[k] = g
            v = _anchor_value(planner, sub, trial, n)  # stations not placed yet: at the centre
            evaluated += 1
            if best_v is None or _better(c, v, best_v):
                best, best_v = g, v
        assert best is not None
        anchors[k] = best
    value = _anchor_value(planner, sub, anchors, n)
    step = (hi - lo) / (2 * ANCHOR_GRID)
    for _ in range(ANCHOR_REFINE):
        moved = True
        while moved:
            moved = False
            for k in range(stations):
                for axis in range(3):
                    for sign in (-1.0, 1.0):
                        trial = anchors.copy()
                        trial[k, axis] = np.clip(trial[k, axis] + sign * step[axis], lo[axis],
                                                 hi[axis])  # fmt: skip
                        if np.array_equal(trial, anchors):
                            continue
                        v = _anchor_value(planner, sub, trial, n)
                        evaluated += 1
                        if _better(c, v, value):
                            anchors, value, moved = trial, v, True
        step = step / 2
    return anchors, evaluated


def _centre_anchors(region: FloatArray, stations: int) -> FloatArray:
    """The region's centre for one station; for several, the centre and points halfway to
    the region's corners on the floor plan, so that the stations differ."""
    centre = region.mean(axis=1)
    out = [centre]
    for k in range(1, stations):
        ang = 2 * np.pi * (k - 1) / max(stations - 1, 1)
        half = 0.25 * (region[:, 1] - region[:, 0])
        out.append(centre + np.array([half[0] * np.cos(ang), half[1] * np.sin(ang), 0.0]))
    return np.array(out)


def check_region(region: FloatArray) -> FloatArray:
    """A (3, 2) box with min < max on every axis (mm)."""
    r = np.asarray(region, dtype=np.float64)
    if r.shape != (3, 2) or not np.all(r[:, 0] < r[:, 1]):
        raise InputError("--anchor-region must be xmin,xmax,ymin,ymax,zmin,zmax with each "
                         "min below its max (mm)")  # fmt: skip
    return r


def plan_campaign(
    robot: Robot,
    setup: Setup,
    n_poses: int,
    constraints: Constraints,
    rng: np.random.Generator,
    criterion: str = "D",
    n_candidates: int = 20000,
    anchor_region: FloatArray | None = None,
    extras: Sequence[str] = (),
    tolerance: str = "",
    curve: Sequence[int] | None = CURVE_POSES,
    pool: Pool | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Plan:
    """Choose ``n_poses`` poses (and the anchors, given a region) for ``robot`` and ``setup``.

    Parameters
    ----------
    robot : Robot
        The nominal robot (tolerances from its file).
    setup : Setup
        The instrument (:func:`make_setup`); its anchors are used as given unless
        ``anchor_region`` is set.
    n_poses : int
        Poses (measurement units: pose and station) to plan.
    constraints : Constraints
    rng : numpy.random.Generator
        The candidate pool, the evaluation poses and the random baseline draw from it.
    criterion : {"D", "E", "O1", "I"}
    n_candidates : int
        Size of the candidate pool.
    anchor_region : array (3, 2), optional
        Box in which to choose each station's anchor (mm, base frame).
    extras : sequence of str
        Extra candidates as in ``robcal calibrate --extras`` (tool, offset, scale, beta).
    tolerance : str
        ``--tolerance`` overrides (mm, deg).
    curve : sequence of int, optional
        Pose counts of the predicted-accuracy curve; None for none.
    pool : Pool, optional
        A candidate pool drawn before (then ``n_candidates`` is ignored).
    workers, scheduler
        Where the curve's planned designs run (:meth:`_Planner.curve`): by default here, one
        after the other; ``workers > 1`` on an embedded dask cluster, ``scheduler``
        (``"tcp://HOST:PORT"``) on a running one. The plan is the same either way.
    progress : callable, optional
        Called with (accepted, wanted) as the candidate pool fills (:func:`sample_pool`).
    """
    c = check_criterion(criterion)
    if n_poses < 1:
        raise InputError(f"--poses must be at least 1, got {n_poses}")
    if setup.fixture is not None:
        check_poses(setup.instrument, setup.fixture, n_poses)
        pool = pool or contact_pool(robot, setup.instrument, setup.fixture, constraints,
                                    n_candidates, rng, progress)  # fmt: skip
    if pool is None:
        pool = sample_pool(robot, constraints, n_candidates, rng, progress=progress)
        if setup.pairs:
            assert setup.bar_length is not None
            pool = pair_pool(robot, constraints, pool, setup.bar_length, rng)
    probe = min(pool.q.shape[0], 2000)
    idx = rng.choice(pool.q.shape[0], probe, replace=False)
    st = (np.arange(probe, dtype=np.intp) % len(setup.labels) if pool.label is None
          else pool.label[idx])  # fmt: skip
    free, eliminated = identifiable_subset(robot, setup, pool.q[idx], st, extras)
    planner = _Planner(robot, setup, constraints, pool, free, c, tolerance, rng)
    planner.eliminated = eliminated
    search = None if anchor_region is None else _anchor_search(planner, anchor_region, n_poses)
    design = planner.choose(n_poses)
    if setup.fixture is not None:
        chosen = planner.units.pose[design.chosen]
        check_design(robot, setup.fixture, pool.q[chosen], planner.units.station[design.chosen])
    if search is not None:
        search = AnchorSearch(search.region, search.centre, search.centre_anchors,
                              search.centre_value, design.value, search.centre_prediction,
                              search.evaluated, c)  # fmt: skip
    return _finish_plan(planner, design, search, curve, workers, scheduler)


def _anchor_search(planner: _Planner, anchor_region: FloatArray, n_poses: int) -> AnchorSearch:
    """Search each station's anchor in ``anchor_region``, leave the planner at the anchors
    chosen, and say what the region's centre would have given (its design value is filled in
    once the final design is chosen)."""
    setup = planner.setup
    if setup.anchors is None:
        raise InputError("--anchor-region applies to --instrument drawwire only")
    region = check_region(anchor_region)
    k = len(setup.labels)
    chosen, evaluated = _search_anchors(planner, region, n_poses, k)
    centre = _centre_anchors(region, k)
    planner.set_anchors(setup.with_anchors(centre))
    d_centre = planner.choose(n_poses)
    p_centre = planner.predict(d_centre)
    planner.set_anchors(setup.with_anchors(chosen))
    return AnchorSearch(region, region.mean(axis=1), centre, d_centre.value, 0.0, p_centre,
                        evaluated, planner.criterion)  # fmt: skip


def _finish_plan(
    planner: _Planner,
    design: Design,
    search: AnchorSearch | None,
    curve: Sequence[int] | None,
    workers: int = 1,
    scheduler: str | None = None,
) -> Plan:
    units = planner.units
    pose = units.pose[design.chosen]
    q = planner.pool.q[pose]
    planned = planner.predict(design)
    random = planner.random_prediction(len(design.chosen))
    usage = joint_usage(configurations(planner.robot, q), planner.robot)
    sentence = summary_sentence(usage, planned.found, what="plan")
    warnings = _plan_warnings(planner, design, planned)
    return Plan(
        planner.robot, planner.setup, planner.criterion, q, units.station[design.chosen],
        planner.pool.points[pose], planner.free, planner.eliminated, design, planned, random,
        planner.curve(curve, workers, scheduler) if curve else [], planner.constraints,
        planner.pool, int(units.pose.size), sentence, search, warnings, None,
        tuple(planner.rows.records),
    )  # fmt: skip


def _plan_warnings(planner: _Planner, design: Design, planned: Prediction) -> list[str]:
    out = []
    k = planner.blocks.shape[1]
    n_free_no_prior = int(np.sum(np.diag(planner.rows.prior) < 1.0))
    if len(design.chosen) * k < len(planner.free):
        out.append(f"{len(design.chosen)} poses give {len(design.chosen) * k} readings for "
                   f"{len(planner.free)} parameters: the tolerances, not the data, set some "
                   "of them, so the prediction is of errors as large as the tolerances "
                   "(smaller true errors do better), and robcal calibrate needs more readings "
                   "than parameters it identifies: plan more poses")  # fmt: skip
    n = len(design.chosen)
    fit = n - int(np.ceil(HOLDOUT * n))
    if fit * k <= len(planner.free) < n * k:
        out.append(f"robcal calibrate's default {HOLDOUT:.0%} hold-out leaves {fit} poses to fit "
                   f"{len(planner.free)} parameters: plan more poses, or calibrate with "
                   "--kfold 5")  # fmt: skip
    if n_free_no_prior and not np.all(np.isfinite(planned.std)):
        out.append("some parameters without a tolerance are not determined by this plan")
    if planner.setup.fixture is not None:  # the link held to fix the size, in its words
        out += [why for _, why in planner.eliminated if " is held at its drawing" in why]
    return out


def audit_campaign(
    robot: Robot,
    setup: Setup,
    q: FloatArray,
    station: NDArray[np.intp],
    constraints: Constraints,
    rng: np.random.Generator,
    n_extra: int = 10,
    criterion: str = "D",
    n_candidates: int = 20000,
    extras: Sequence[str] = (),
    tolerance: str = "",
    progress: Callable[[int, int], None] | None = None,
) -> Plan:
    """Evaluate poses already measured (``q``, ``station``, with ``setup``'s anchors fitted to
    the readings), and plan the ``n_extra`` poses that would help most beside them.

    The returned :class:`Plan` holds the extra poses; its ``audit`` entry holds the measured
    campaign's own prediction (``measured``: a :class:`Prediction`) and sentence.
    """
    c = check_criterion(criterion)
    pool = sample_pool(robot, constraints, n_candidates, rng, progress=progress)
    # what the completed campaign will identify: the measured poses and a sample of the pool
    probe = rng.choice(pool.q.shape[0], min(pool.q.shape[0], 2000), replace=False)
    st = np.arange(probe.size, dtype=np.intp) % len(setup.labels)
    free, eliminated = identifiable_subset(robot, setup, np.concatenate([q, pool.q[probe]]),
                                           np.concatenate([station, st]), extras)  # fmt: skip
    planner = _Planner(robot, setup, constraints, pool, free, c, tolerance, rng)
    fixed = planner.rows.blocks(q, station)
    measured = planner.evaluation.predict(fixed)
    measured_sentence = summary_sentence(joint_usage(q, robot), measured.found, what="campaign")
    design = planner.choose(n_extra, fixed=fixed)
    after = planner.predict(design, fixed=fixed)
    random_after = planner.random_prediction(n_extra, fixed=fixed)
    units = planner.units
    pose = units.pose[design.chosen]
    all_q = np.concatenate([q, pool.q[pose]])
    sentence = summary_sentence(joint_usage(all_q, robot), after.found, what="campaign")
    plan = Plan(
        robot, setup, c, pool.q[pose], units.station[design.chosen], pool.points[pose],
        planner.free, eliminated, design, after, random_after, [], constraints, pool,
        int(units.pose.size), sentence, records=tuple(planner.rows.records),
    )  # fmt: skip
    plan.audit = {
        "n_measured": int(q.shape[0]),
        "measured": measured,
        "measured_sentence": measured_sentence,
        "measured_value": criterion_value(
            c, information(fixed, planner.rows.prior), planner.targets(), fixed
        ),
    }
    return plan


def setup_from_data(robot: Robot, data: Any, sigma: float | None, extras: Sequence[str]) -> Setup:
    """The set-up of a measured campaign (a :class:`~robcal.io.dataset.Dataset`): the anchors
    (and offsets) trilaterated from its readings with the nominal robot, as ``robcal calibrate``
    starts, or a tracker."""
    name = "tracker-position" if data.kind == "position" else "drawwire"
    sig = instruments.default_sigma(name) if sigma is None else float(sigma)
    if sigma is None and data.columns.sigma is not None:
        sig = float(data.columns.sigma)
    model = start_model(robot, data, "offset" in extras, sig)
    if name == "tracker-position":
        return Setup(name, sig, None, ("",))
    anchors, _ = model.stands_at()
    return Setup(name, sig, anchors, tuple(data.station_labels))


#: A fit's residual beyond this many stated sigmas: the model does not explain the data (as
#: :data:`robcal.calibration.ADEQUACY_LIMIT`).
ADEQUACY_FACTOR = 3.0


@dataclass(frozen=True)
class MeasuredFit:
    """What a least-squares fit of an audited campaign's own readings leaves.

    ``rms`` (mm) is the residual RMS corrected for the parameters fitted
    (``sqrt(sum r^2 / (m - p))``), ``ratio`` that over the stated sigma; the planner's
    predictions assume it is about 1.
    """

    rms: float
    ratio: float
    n_readings: int

    @property
    def explained(self) -> bool:
        """The residual is within :data:`ADEQUACY_FACTOR` stated sigmas."""
        return self.ratio <= ADEQUACY_FACTOR

    def sentence(self) -> str | None:
        """Words for a residual the model does not explain, or None."""
        if self.explained:
            return None
        return (f"a fit of the measured readings leaves {self.rms:.3g} mm RMS, "
                f"{self.ratio:.0f}x the stated sigma: the model does not explain these data, "
                "and every predicted figure here (which assumes it does) is optimistic by at "
                "least that factor")  # fmt: skip


def fit_measured(robot: Robot, data: Any, free: Sequence[str], sigma: float) -> MeasuredFit:
    """Fit the audited campaign's readings (LM, the subset ``free``, no prior) from the start
    ``robcal calibrate`` uses, and measure the residual against ``sigma``."""
    from robcal.estimators.lm import levenberg_marquardt

    model = start_model(robot, data, any(n.endswith(".offset") for n in free), sigma)
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    names = set(r.name for r in robot.parameters()) | set(r.name for r in model.parameters())
    problem = Problem(robot, model, data.q, readings, tuple(n for n in free if n in names),
                      data.station)  # fmt: skip
    est = levenberg_marquardt(problem, with_covariance=False)
    m, p = est.residuals.size, problem.n_free
    rms = float(np.sqrt(np.sum(est.residuals**2) / max(m - p, 1)))
    return MeasuredFit(rms, rms / sigma, int(m))
