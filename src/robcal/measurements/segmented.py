"""An instrument whose campaign falls into runs (``--segments``): each run its own reading
offset (a re-zeroed draw-wire sensor) or its own pose (a moved tracker).

**Draw-wire** (:class:`SegmentedDistance`): a re-zeroed sensor keeps its anchor and its cable
and reads from another zero, so each later run of a station gets one parameter, its step
``segment[L@R].offset`` (mm; ``segment[R].offset`` for a file without stations): the readings
of the run that starts at file row ``R`` are the station's own plus the step. The first run of
each station has none (the station's ``sensor.offset``, free with ``--extras offset``, is its
zero). An anchor that moved would need three more parameters per run; a re-zeroed sensor is the
common case and the smaller model (one parameter a run is what a station-and-offset split
by hand gave too, less the anchor).

**Tracker positions** (:class:`SegmentedPosition`): a tracker moved between runs measures each
run in another frame, so each later run gets its own six ``inst[R].x/y/z/rx/ry/rz``.

Each pose's index into :attr:`labels` is ``station * n_runs + run``
(:func:`combined_index`), which is what a problem carries as the station of each pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
    fit_anchor,
    fit_anchor_and_offset,
)
from robcal.measurements.position import Position, fit_instrument
from robcal.parameters import Parameter, block_records
from robcal.rotations import rpy_matrices

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Inner = PointDistance | DistanceStations


def combined_index(station: ArrayLike, run: ArrayLike, n_runs: int) -> IntArray:
    """Each pose's index into a segmented model's :attr:`labels`: ``station * n_runs + run``."""
    return np.asarray(np.asarray(station, dtype=np.intp) * n_runs + np.asarray(run), np.intp)


def _station_labels(inner: Inner) -> tuple[str, ...]:
    return inner.labels if isinstance(inner, DistanceStations) else ("",)


@dataclass(frozen=True)
class SegmentedDistance:
    """Draw-wire stations whose later runs each read from their own zero.

    Parameters
    ----------
    inner : PointDistance or DistanceStations
        The stations (anchors, sensor terms).
    runs : tuple of str
        ``""`` for the first run, then the file row each later run starts at.
    steps : tuple of float
        Each station's later runs' steps (mm), station by station: ``len(stations) *
        (len(runs) - 1)`` values.
    """

    inner: Inner
    runs: tuple[str, ...]
    steps: tuple[float, ...]
    n_outputs = 1

    def __post_init__(self) -> None:
        need = len(_station_labels(self.inner)) * (len(self.runs) - 1)
        if len(self.runs) < 2 or len(self.steps) != need:
            raise InputError(f"a segmented station needs at least two runs and {need} steps, got "
                             f"{len(self.runs)} runs and {len(self.steps)} steps")  # fmt: skip
        object.__setattr__(self, "steps", tuple(float(s) for s in self.steps))

    @property
    def instrument(self) -> str:
        return self.inner.instrument

    @property
    def frame_note(self) -> str:
        return self.inner.frame_note

    @property
    def sigma(self) -> float:
        return float(self.inner.sigma)

    @property
    def labels(self) -> tuple[str, ...]:
        """One label per (station, run), in the order of :func:`combined_index`."""
        return tuple(f"{s}@{r}" if r else s for s in _station_labels(self.inner)
                     for r in self.runs)  # fmt: skip

    def _step_names(self) -> list[str]:
        return [f"segment[{s + '@' if s else ''}{r}].offset"
                for s in _station_labels(self.inner) for r in self.runs[1:]]  # fmt: skip

    def parameters(self) -> list[Parameter]:
        """The stations' records, then the steps (block ``segment``, mm)."""
        names = self._step_names()
        steps = block_records(names, ("length",) * len(names), "segment", np.array(self.steps))
        return [*self.inner.parameters(), *steps]

    def parameter_names(self) -> list[str]:
        return [*self.inner.parameter_names(), *self._step_names()]

    def parameter_units(self) -> list[str]:
        return [*self.inner.parameter_units(), *(["mm"] * len(self.steps))]

    def term_names(self, term: str) -> list[str]:
        """The stations' records of one sensor term (see :class:`DistanceStations`)."""
        return list(self.inner.term_names(term))

    def to_vector(self) -> FloatArray:
        return np.concatenate([self.inner.to_vector(), np.array(self.steps)])

    def with_vector(self, v: ArrayLike) -> SegmentedDistance:
        a = np.asarray(v, dtype=np.float64)
        k = self.inner.to_vector().size
        if a.shape != (k + len(self.steps),):
            raise InputError(f"segmented stations have {k + len(self.steps)} parameters, got "
                             f"shape {a.shape}")  # fmt: skip
        return SegmentedDistance(self.inner.with_vector(a[:k]), self.runs, tuple(a[k:]))

    def _split(self, index: ArrayLike | None, n: int) -> tuple[IntArray, IntArray]:
        i = np.zeros(n, dtype=np.intp) if index is None else np.asarray(index, dtype=np.intp)
        if i.shape != (n,) or (n and (i.min() < 0 or i.max() >= len(self.labels))):
            raise InputError(f"segment indices must be 0..{len(self.labels) - 1}, one per pose")
        return i // len(self.runs), i % len(self.runs)

    def _padded(self, steps: FloatArray) -> FloatArray:
        """Steps (..., n_steps) with a zero for each station's first run: (..., n_labels)."""
        s = len(self.runs)
        per = steps.reshape(*steps.shape[:-1], -1, s - 1)
        zero = np.zeros((*per.shape[:-1], 1))
        return np.concatenate([zero, per], axis=-1).reshape(*steps.shape[:-1], -1)

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        p = np.asarray(points, dtype=np.float64)
        st, run = self._split(station, p.shape[0])
        index = st * len(self.runs) + run
        return np.asarray(self.inner.predict(p, st) + self._padded(np.array(self.steps))[index])

    def predict_many(self, points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, n) -> (s, p)."""
        k = self.inner.to_vector().size
        st, run = self._split(station, points.shape[1])
        index = st * len(self.runs) + run
        inner = self.inner.predict_many(points, own[:, :k], st)
        return np.asarray(inner + self._padded(own[:, k:])[:, index])

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (n,), d / d point (n, 3) and d / d own (n, inner + steps)."""
        p = np.asarray(points, dtype=np.float64)
        st, run = self._split(station, p.shape[0])
        readings, d_point, d_inner = self.inner.jacobians(p, st)
        d_steps = np.zeros((p.shape[0], len(self.steps)))
        later = np.flatnonzero(run > 0)
        d_steps[later, st[later] * (len(self.runs) - 1) + run[later] - 1] = 1.0
        index = st * len(self.runs) + run
        readings = readings + self._padded(np.array(self.steps))[index]
        return readings, d_point, np.concatenate([d_inner, d_steps], axis=1)

    def frame_jacobians(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The stations' frame (the point relative to the first anchor); steps do not move it."""
        d_point, d_inner = self.inner.frame_jacobians(points)
        pad = np.zeros((*d_inner.shape[:2], len(self.steps)))
        return d_point, np.concatenate([d_inner, pad], axis=2)

    def stands_at(self) -> tuple[FloatArray, str]:
        return self.inner.stands_at()


@dataclass(frozen=True)
class SegmentedPosition:
    """A tracker (positions) that stood somewhere else for each run.

    Parameters
    ----------
    poses : tuple of Position
        The tracker's pose in each run, the first run's first.
    runs : tuple of str
        ``""`` for the first run, then the file row each later run starts at.
    """

    poses: tuple[Position, ...]
    runs: tuple[str, ...]
    n_outputs = 3

    def __post_init__(self) -> None:
        if len(self.poses) != len(self.runs) or len(self.runs) < 2:
            raise InputError(f"a segmented tracker needs one pose per run and at least two runs, "
                             f"got {len(self.poses)} poses and {len(self.runs)} runs")  # fmt: skip

    @property
    def instrument(self) -> str:
        return self.poses[0].instrument

    @property
    def frame_note(self) -> str:
        return self.poses[0].frame_note

    @property
    def sigma(self) -> float:
        return float(self.poses[0].sigma)

    @property
    def labels(self) -> tuple[str, ...]:
        return self.runs

    def parameters(self) -> list[Parameter]:
        """The first run's ``inst.*``, then each later run's ``inst[R].*`` (block
        ``instrument``)."""
        out = list(self.poses[0].parameters())
        for pose, r in zip(self.poses[1:], self.runs[1:], strict=True):
            out += [replace_name(rec, f"inst[{r}].{rec.name.split('.')[1]}")
                    for rec in pose.parameters()]  # fmt: skip
        return out

    def parameter_names(self) -> list[str]:
        return [r.name for r in self.parameters()]

    def parameter_units(self) -> list[str]:
        return Position.parameter_units() * len(self.runs)

    def to_vector(self) -> FloatArray:
        return np.concatenate([p.to_vector() for p in self.poses])

    def with_vector(self, v: ArrayLike) -> SegmentedPosition:
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (6 * len(self.runs),):
            raise InputError(f"a tracker of {len(self.runs)} runs has {6 * len(self.runs)} "
                             f"parameters, got shape {a.shape}")  # fmt: skip
        rows = a.reshape(len(self.runs), 6)
        return SegmentedPosition(tuple(p.with_vector(r) for p, r in zip(self.poses, rows,
                                                                        strict=True)),
                                 self.runs)  # fmt: skip

    def _runs(self, index: ArrayLike | None, n: int) -> IntArray:
        i = np.zeros(n, dtype=np.intp) if index is None else np.asarray(index, dtype=np.intp)
        if i.shape != (n,) or (n and (i.min() < 0 or i.max() >= len(self.runs))):
            raise InputError(f"run indices must be 0..{len(self.runs) - 1}, one per pose")
        return i

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        p = np.asarray(points, dtype=np.float64)
        run = self._runs(station, p.shape[0])
        out = np.empty((p.shape[0], 3))
        for k, pose in enumerate(self.poses):
            at = np.flatnonzero(run == k)
            if at.size:
                out[at] = pose.predict(p[at]).reshape(-1, 3)
        return out.reshape(-1)

    def predict_many(self, points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 6 runs) ->
        (s, 3 p)."""
        run = np.asarray(station, dtype=np.intp)
        per = own.reshape(own.shape[0], len(self.runs), 6)
        R = rpy_matrices(per[:, :, 3:6].reshape(-1, 3)).reshape(own.shape[0], -1, 3, 3)
        out = np.einsum("spij,spj->spi", R[:, run], points) + per[:, run, 0:3]
        return np.asarray(out.reshape(points.shape[0], -1))

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (3 n,), d / d point (3 n, 3) and d / d own (3 n, 6 runs)."""
        p = np.asarray(points, dtype=np.float64)
        run = self._runs(station, p.shape[0])
        readings = np.empty(3 * p.shape[0])
        d_point = np.empty((3 * p.shape[0], 3))
        d_own = np.zeros((3 * p.shape[0], 6 * len(self.runs)))
        for k, pose in enumerate(self.poses):
            at = np.flatnonzero(run == k)
            if at.size == 0:
                continue
            rows = (3 * at[:, None] + np.arange(3)).reshape(-1)
            r, dp, do = pose.jacobians(p[at])
            readings[rows], d_point[rows] = r, dp
            d_own[rows, 6 * k : 6 * k + 6] = do
        return readings, d_point, d_own

    def frame_jacobians(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The first run's tracker frame (the later runs' poses do not move it)."""
        d_point, d_first = self.poses[0].frame_jacobians(points)
        pad = np.zeros((d_first.shape[0], 3, 6 * (len(self.runs) - 1)))
        return d_point, np.concatenate([d_first, pad], axis=2)

    def stands_at(self) -> tuple[FloatArray, str]:
        """Where the tracker stood in each run (shape (runs, 3), mm)."""
        return np.vstack([p.stands_at()[0] for p in self.poses]), "laser tracker (each run)"


def replace_name(record: Parameter, name: str) -> Parameter:
    """``record`` under another name."""
    from dataclasses import replace

    return replace(record, name=name)


# --- start values ------------------------------------------------------------------------------
def start_distance(
    inner: Inner,
    points: FloatArray,
    readings: FloatArray,
    station: IntArray,
    run: IntArray,
    runs: tuple[str, ...],
    with_offset: bool,
) -> SegmentedDistance:
    """Anchors (offsets) and steps that best fit the readings with the nominal tool points:
    each station's anchor fitted to its readings less its runs' steps, the steps the median
    of what the anchor leaves per run, three times over."""
    sensors = list(inner.sensors) if isinstance(inner, DistanceStations) else [inner]
    n_runs = len(runs)
    steps = np.zeros((len(sensors), n_runs - 1))
    for k, sensor in enumerate(sensors):
        on = station == k
        if int(on.sum()) < (5 if with_offset else 4):
            continue
        shift = np.zeros(n_runs)
        for _ in range(3):
            L = readings[on] - shift[run[on]]
            if with_offset:
                anchor, offset = fit_anchor_and_offset(points[on], L)
            else:
                anchor, offset = fit_anchor(points[on], L), 0.0
            left = readings[on] - np.linalg.norm(points[on] - anchor, axis=1) - offset
            shift = np.array([float(np.median(left[run[on] == r])) if np.any(run[on] == r)
                              else 0.0 for r in range(n_runs)])  # fmt: skip
            shift -= shift[0]
        sensors[k] = PointDistance((anchor[0], anchor[1], anchor[2]), offset=offset,
                                   sigma=sensor.sigma)  # fmt: skip
        steps[k] = shift[1:]
    base: Inner = (DistanceStations(tuple(sensors), inner.labels)
                   if isinstance(inner, DistanceStations) else sensors[0])  # fmt: skip
    return SegmentedDistance(base, runs, tuple(steps.reshape(-1)))


def start_position(
    inner: Position, points: FloatArray, positions: FloatArray, run: IntArray, runs: tuple[str, ...]
) -> SegmentedPosition:
    """Each run's tracker pose fitted to its own readings (the whole file's where a run has
    fewer than three poses here)."""
    poses = []
    for k in range(len(runs)):
        at = run == k
        fitted = fit_instrument(points[at], positions[at]) if int(at.sum()) >= 3 else inner
        poses.append(Position(fitted.inst, inner.sigma))
    return SegmentedPosition(tuple(poses), runs)
