"""The checks before any fit (units, values, impossible readings, close poses, the
controller's TCP) and the validation split of the poses kept."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from robcal.checks import (
    MIN_MOVE_MM,
    Suspect,
    check_dataset,
    close_poses,
    steps,
    tcp_contradictions,
)
from robcal.errors import DataError
from robcal.io.dataset import Dataset
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.pipeline.build import (
    is_number,
    pose_loads,
)
from robcal.pipeline.options import (
    CalibrationOptions,
    joint_blocks,
)
from robcal.robot import Robot
from robcal.sanity import check_joint_units, check_reading_scale, impossible_readings
from robcal.splits import SplitSpec, split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


def prepare(
    dataset: Dataset,
    robot: Robot,
    options: CalibrationOptions,
    notes: list[str],
    whole: bool = True,
) -> tuple[Dataset, list[int], list[Suspect]]:
    """The checks before any fit: units, values, impossible readings, close poses and the
    controller's TCP; the poses kept, the rows left out and the TCP contradictions.
    ``whole``: the file is all of the campaign (not one part of several)."""
    check_joint_units(dataset, robot)
    check_dataset(dataset, robot, relative="offset" in options.extras)
    dataset = with_row_data(dataset, robot, options, notes, whole)
    pose_loads(dataset, options)  # a bad payload cell is refused before any fit
    points = tool_points(robot, dataset.q)  # the nominal tool points, once for every check
    data, dropped = impossible(dataset, robot, options, notes, points)
    data, thinned = thin(data, robot, options, notes, points if data is dataset else None)
    dropped += thinned
    tcp_flags = tcp_contradictions(data, robot, options.tcp_tol_mm)
    if tcp_flags and options.drop_outliers:
        flagged = {s.row for s in tcp_flags}
        dropped += sorted(flagged)
        data = data.select(~np.isin(data.rows, list(flagged)))
    return data, dropped, tcp_flags


def with_row_data(
    dataset: Dataset,
    robot: Robot,
    options: CalibrationOptions,
    notes: list[str],
    whole: bool = True,
) -> Dataset:
    """``dataset`` with what its joint blocks derive from the whole file in row order (their
    ``row_data``: joint velocities for a latency, motion directions for backlash; and what they
    read from its other columns, their ``file_data``: a temperature per row) in ``derived``,
    before any pose is left out or split off; the blocks' words on what these rows cannot show
    (their ``words``) join ``notes``. ``whole``: the file is all of the campaign (a part's
    span of temperatures is judged with the others')."""
    blocks = joint_blocks(robot, options.extras)
    derived = dict(dataset.derived)
    deriving = [b for b in blocks if hasattr(b, "row_data")]
    time = time_column(dataset) if deriving else None
    for b in deriving:
        derived.update(b.row_data(dataset.q, time, dataset.path))
    reading = [b for b in blocks if hasattr(b, "file_data")]
    for b in reading:
        derived.update(b.file_data(dataset.others, dataset.rows, dataset.path,
                                   dataset.columns.decimal, whole))  # fmt: skip
    deriving += reading
    for b in blocks:
        if hasattr(b, "words"):
            notes.extend(b.words(robot, dataset.q, derived))
    return replace(dataset, derived=derived) if deriving else dataset


def time_column(dataset: Dataset) -> FloatArray | None:
    """The file's ``time_s`` column (s), or None without one."""
    from robcal.problems.latency import TIME_COLUMN

    text = dataset.others.get(TIME_COLUMN)
    if text is None:
        return None
    try:
        return np.array([float(v) for v in text], dtype=np.float64)
    except ValueError:
        bad = next(i for i, v in enumerate(text) if not is_number(v))
        raise DataError(f"{dataset.path} row {int(dataset.rows[bad])}, column {TIME_COLUMN!r}: "
                        f"expected a time in s, got {text[bad]!r}") from None  # fmt: skip


def impossible(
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


def thin(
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


def split_poses(
    data: Dataset, options: CalibrationOptions, spec: SplitSpec
) -> tuple[list[IntArray], IntArray]:
    """Validation folds and the poses the fit uses (indices into ``data``; see
    :func:`robcal.splits.split`)."""
    groups = data.groups(spec.column) if spec.kind == "column" and spec.column else None
    return split(data.n_poses, spec, options.holdout, options.kfold, options.seed, groups,
                 data.path)  # fmt: skip


def without_rows(
    data: Dataset, bad: set[int], fit_rows: IntArray, folds: list[IntArray]
) -> tuple[Dataset, IntArray, list[IntArray]]:
    """``data`` without the file rows ``bad``, and the fit poses and folds renumbered to match."""
    keep = ~np.isin(data.rows, list(bad))
    kept_index = np.flatnonzero(keep)
    remap = {old: new for new, old in enumerate(kept_index)}
    fit = np.array([remap[i] for i in fit_rows if i in remap], dtype=np.intp)
    new_folds = [np.array([remap[i] for i in f if i in remap], dtype=np.intp) for f in folds]
    return data.select(keep), fit, new_folds
