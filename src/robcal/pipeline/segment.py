"""The runs stage (``--segments``): find where the first fit's residual steps, give each run
its own reading offset or tracker pose, refit; without the option, only find the steps (the
diagnosis names them).

Detection (:func:`robcal.segments.change_points`) runs on the residual of every pose, the
validation ones included, in the order the readings were taken: where a run starts is a fact
about how the data were taken (as a station column is), and a validation pose put in the wrong
run would be judged against the wrong zero. The runs' offsets are fitted on the calibration
poses only, as every other parameter. The residual it looks at is the one the geometric model
leaves with every run read at its station's first zero (the steps fitted so far added back):
a fit without runs absorbs part of each step, so detection and refit repeat until the rows
found stop changing (at most :data:`robcal.segments.MAX_ROUNDS` rounds).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from robcal.io.dataset import Dataset
from robcal.pipeline.build import pose_loads, station_index
from robcal.pipeline.fit import Fit, fit_data
from robcal.pipeline.options import CalibrationOptions
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.segments import (
    MAX_ROUNDS,
    MIN_SEGMENT_ROWS,
    Segmentation,
    change_points,
    check_starts,
    ordered,
    parse_segments,
    run_means,
    with_segments,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _readings(data: Dataset) -> FloatArray:
    return data.distance if data.positions is None else data.positions.reshape(-1)


def _residual(
    problem: Problem, full: FloatArray, data: Dataset, options: CalibrationOptions,
    run: IntArray | None = None,
) -> FloatArray:  # fmt: skip
    """``predicted - measured`` of every pose of ``data`` (n, readings per pose), each read in
    run ``run`` (default its own; zeros: its station's first run)."""
    at = data if run is None or data.segment is None else replace(data, segment=run)
    predicted = problem.predict(full, data.q, station_index(at), pose_loads(data, options))
    k = problem.model.n_outputs
    return np.asarray((predicted - _readings(data)).reshape(-1, k))


def detect(
    fit: Fit, data: Dataset, options: CalibrationOptions, own: bool = False
) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """The file rows where the residual steps (every pose, in the order taken) and the
    readings' change at each (mm: signed for one reading per pose, the length of the change
    for a tracker's point). The residual is the one each pose leaves read in its station's
    first run, or with ``own`` in its own run (what the runs fitted so far leave)."""
    return detect_in(fit.problem, fit.estimate.full, data, options, own)


def detect_in(
    problem: Problem, full: FloatArray, data: Dataset, options: CalibrationOptions,
    own: bool = False,
) -> tuple[tuple[int, ...], tuple[float, ...]]:  # fmt: skip
    """:func:`detect` under the full vector ``full`` of ``problem`` (a campaign part's data
    under its instrument's problem)."""
    zero = None if own or data.segment is None else np.zeros(data.n_poses, dtype=np.intp)
    order = ordered(data)
    signal = _residual(problem, full, data, options, zero)[order]
    cps = change_points(signal)
    jumps = -np.diff(run_means(signal, cps), axis=0)  # residual = predicted - measured
    steps = jumps[:, 0] if signal.shape[1] == 1 else np.linalg.norm(jumps, axis=1)
    return tuple(int(data.rows[order[c]]) for c in cps), tuple(float(s) for s in steps)


def refined(fit: Fit, data: Dataset, options: CalibrationOptions) -> tuple[int, ...]:
    """Each run's first row moved to where the fitted runs either side explain the poses
    around it best: within :data:`robcal.segments.MIN_SEGMENT_ROWS` poses of it (in the order
    taken, not past the next run's start), the split that makes the two runs' squared
    residuals least."""
    assert data.segment is not None
    order = ordered(data)
    run = data.segment[order]
    edges = np.flatnonzero(np.diff(run)) + 1
    out = []
    for j, i in enumerate(edges):
        lo = max(int(edges[j - 1]) + 1 if j else 1, int(i) - MIN_SEGMENT_ROWS)
        hi = min(int(edges[j + 1]) - 1 if j + 1 < edges.size else run.size - 1,
                 int(i) + MIN_SEGMENT_ROWS)  # fmt: skip
        window = order[lo - 1 : hi + 1]
        near = data.select(window)
        before = int(run[i - 1])
        cost = [np.sum(_residual(fit.problem, fit.estimate.full, near, options,
                                 np.full(window.size, k)) ** 2, axis=1)
                for k in (before, int(run[i]))]  # fmt: skip
        # split after the first t poses of the window: run ``before`` to t, the next after
        total = [cost[0][:t].sum() + cost[1][t:].sum() for t in range(1, window.size)]
        out.append(int(data.rows[window[1 + int(np.argmin(total))]]))
    return tuple(out)


def fitted_steps(fit: Fit, data: Dataset, options: CalibrationOptions) -> tuple[float, ...]:
    """The readings' change (mm) at the start of each later run, from the fitted model: the
    mean, over the run's poses, of their predicted reading minus what the run before would
    have read there (signed for one reading per pose; the mean change's length for a
    tracker)."""
    return fitted_steps_in(fit.problem, fit.estimate.full, data, options)


def fitted_steps_in(
    problem: Problem, full: FloatArray, data: Dataset, options: CalibrationOptions,
    runs: Sequence[tuple[int, int]] | None = None,
) -> tuple[float, ...]:  # fmt: skip
    """:func:`fitted_steps` under the full vector ``full`` of ``problem``, at each of ``runs``
    (pairs of indices into :attr:`Dataset.segment_labels`: a run and the one before it;
    default every later run and the one before it in index order)."""
    if data.segment is None:
        return ()
    run = data.segment
    pairs = [(k, k - 1) for k in range(1, len(data.segment_labels))] if runs is None else runs
    previous = np.arange(len(data.segment_labels))
    for k, b in pairs:
        previous[k] = b
    own = _residual(problem, full, data, options)
    before = _residual(problem, full, data, options, previous[run])
    out = []
    for k, _ in pairs:
        change = (own - before)[run == k].mean(axis=0)
        out.append(float(change[0]) if change.size == 1 else float(np.linalg.norm(change)))
    return tuple(out)


def _word(data: Dataset) -> str:
    return "tracker" if data.positions is not None else "sensor"


def _refit(
    robot: Robot, data: Dataset, fit_rows: IntArray, starts: Sequence[int],
    options: CalibrationOptions,
) -> tuple[Dataset, Fit]:  # fmt: skip
    runs = with_segments(data, starts)
    return runs, fit_data(robot, runs.select(fit_rows), options)


def segment(
    robot: Robot,
    data: Dataset,
    fit_rows: IntArray,
    fit: Fit,
    options: CalibrationOptions,
    say: Callable[[str], None],
) -> tuple[Dataset, Fit, Segmentation]:
    """The runs ``options.segments`` asks for (none, ``auto`` or given rows): the data with
    each pose's run, the fit with each run's offset or tracker pose, and what was found.

    Without ``--segments`` the steps are only found, for the diagnosis
    (:func:`robcal.segments.steps_sentence`); the data and the fit are returned as given.

    Raises
    ------
    InputError
        Given rows outside the data, or runs of too few poses
        (:func:`robcal.segments.check_starts`).
    """
    asked = parse_segments(options.segments)
    if asked == "":
        rows, steps = detect(fit, data, options)
        return data, fit, Segmentation(False, "auto" if rows else "none", rows, steps, 1,
                                       _word(data))  # fmt: skip
    if isinstance(asked, tuple):
        check_starts(data, asked)
        say("fitting each run on its own")
        data, fit = _refit(robot, data, fit_rows, asked, options)
        return data, fit, Segmentation(True, "rows", asked, fitted_steps(fit, data, options), 0,
                                       _word(data))  # fmt: skip
    starts, _ = detect(fit, data, options)
    rounds = 1
    while starts and rounds <= MAX_ROUNDS:
        say(f"fitting each run on its own (round {rounds})")
        data, fit = _refit(robot, data, fit_rows, starts, options)
        more, _ = detect(fit, data, options, own=True)
        moved = tuple(sorted({*refined(fit, data, options), *more}))
        if moved == starts or rounds == MAX_ROUNDS:
            break
        starts, rounds = moved, rounds + 1
    return data, fit, Segmentation(bool(starts), "auto", starts,
                                   fitted_steps(fit, data, options), rounds,
                                   _word(data))  # fmt: skip
