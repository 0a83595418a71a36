"""Checks of measurement data against a robot, before and after a first fit.

Hard errors (:class:`~robcal.errors.DataError`, exit status 2 in the CLI) stop a calibration:
joints outside the robot's limits, duplicate rows, distances that are not positive, too few
poses. Poses close to the one before are counted (:func:`steps`) or thinned out
(:func:`close_poses`), never refused: most real campaigns are trajectories. Suspicions are
returned, never acted on silently:
readings that a robust residual test marks as outliers after a first fit, and rows whose
controller TCP columns contradict the nominal model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.io.dataset import ANGLE_UNITS, Dataset
from robcal.kinematics import tool_points
from robcal.metrics import robust_scale
from robcal.robot import Robot
from robcal.sanity import check_handedness, check_joint_order

FloatArray = NDArray[np.float64]

#: The paper (§3.2): distances used in identification should differ by more than 10 mm; robcal
#: warns about closer consecutive poses and leaves them out on an explicit ``--min-move``.
MIN_MOVE_MM = 10.0
#: Robust z-score above which a residual is a suspected outlier.
OUTLIER_Z = 3.5
#: Default tolerance between the controller's TCP columns and the nominal model (mm).
TCP_TOL_MM = 1.0


def _repeated(key: FloatArray) -> NDArray[np.bool_]:
    """Rows whose 64-bit hash (of their bits) an earlier row has: a superset of the repeated
    rows, found in one pass instead of a sort of the whole table (a million rows in a few
    hundredths of a second); the caller compares the candidates value by value."""
    bits = np.ascontiguousarray(key).view(np.uint64)
    h = np.zeros(bits.shape[0], dtype=np.uint64)
    for j in range(bits.shape[1]):  # multiply-rotate mixing; uint64 arithmetic wraps
        h = (h ^ bits[:, j]) * np.uint64(0x9E3779B97F4A7C15)
        h ^= h >> np.uint64(29)
    return np.asarray(pd.Series(h).duplicated(keep="first").to_numpy(), dtype=bool)


def check_dataset(dataset: Dataset, robot: Robot, relative: bool = False) -> None:
    """Raise :class:`DataError` for the first value that cannot be calibrated on.

    Parameters
    ----------
    dataset : Dataset
    robot : Robot
        The nominal model (limits).
    relative : bool
        The readings' zero is identified (``--extras offset``): a draw-wire zeroed at some pose
        reads negative lengths, and only the readings' finiteness is checked.

    Notes
    -----
    The checks, in order: joints within the limits, distances greater than 0 (unless
    ``relative``), no copied rows, not every pose the same, a tracker frame that is not mirrored
    (:func:`robcal.sanity.check_handedness`) and joint columns not in reverse order
    (:func:`robcal.sanity.check_joint_order`).
    """
    where = dataset.path
    cols = dataset.columns
    joints = cols.joints or ()
    unit = cols.joint_unit
    to_unit = 1.0 / ANGLE_UNITS[unit]
    low = dataset.q < robot.q_min - 1e-12
    high = dataset.q > robot.q_max + 1e-12
    bad = np.argwhere(low | high)
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise DataError(
            f"{where} row {dataset.rows[i]}, column '{joints[j]}': {dataset.q[i, j] * to_unit:g} "
            f"{unit} is outside joint {j + 1}'s limits [{robot.q_min[j] * to_unit:g}, "
            f"{robot.q_max[j] * to_unit:g}] {unit} of robot {robot.name}"
        )
    nonpositive = np.flatnonzero(dataset.distance <= 0)  # empty for a position file
    if nonpositive.size and not relative:
        i = int(nonpositive[0])
        raise DataError(
            f"{where} row {dataset.rows[i]}, column '{cols.distance}': distance "
            f"{dataset.distance[i]:g} mm; a distance must be greater than 0 (a draw-wire zeroed "
            "at some pose reads relative lengths: add --extras offset to identify its zero)"
        )
    readings = dataset.distance[:, None] if dataset.positions is None else dataset.positions
    key = np.column_stack([dataset.q, readings, dataset.station]) + 0.0  # -0.0 is 0.0
    for row in np.flatnonzero(_repeated(key)):
        same = np.flatnonzero(np.all(key == key[row], axis=1))
        if same[0] < row:
            raise DataError(
                f"{where} row {dataset.rows[row]}: duplicates row {dataset.rows[same[0]]} (same "
                "joints, station and reading, so a copied row, not a second reading); remove one"
            )
    if dataset.n_poses > 1 and not np.any(np.ptp(dataset.q, axis=0)):
        raise DataError(
            f"{where}: all {dataset.n_poses} poses are identical (the same joint values in every "
            "row): the robot never moved, so the readings cannot tell one parameter from another"
        )
    check_handedness(dataset, robot)
    check_joint_order(dataset, robot)


def steps(dataset: Dataset, robot: Robot, points: FloatArray | None = None) -> FloatArray:
    """How far (mm) the nominal tool point moves from each pose to the next, (n_poses - 1,);
    ``points``: the nominal tool points at ``dataset.q``, when the caller has them."""
    points = tool_points(robot, dataset.q) if points is None else points
    return np.asarray(np.linalg.norm(np.diff(points, axis=0), axis=1), dtype=np.float64)


def close_poses(dataset: Dataset, robot: Robot, min_move_mm: float) -> NDArray[np.intp]:
    """Poses (indices) whose nominal tool point is within ``min_move_mm`` of the last pose kept.

    Walks the file in row order: the first pose is kept, and each later one is kept when it
    is at least ``min_move_mm`` from the last kept pose. Leaving the returned poses out thins a
    trajectory to poses that far apart, rather than removing all of it.
    """
    if min_move_mm <= 0 or dataset.n_poses < 2:
        return np.zeros(0, dtype=np.intp)
    points = tool_points(robot, dataset.q)
    close, last = [], points[0]
    for i in range(1, dataset.n_poses):
        if np.linalg.norm(points[i] - last) < min_move_mm:
            close.append(i)
        else:
            last = points[i]
    return np.array(close, dtype=np.intp)


def check_pose_count(n_measurements: int, n_free: int, where: str) -> None:
    """Raise if there are not more measurements than free parameters (and say how many)."""
    if n_measurements <= n_free:
        raise DataError(
            f"{where}: {n_measurements} distances for {n_free} identifiable parameters; at least "
            f"{n_free + 1} are needed to fit and estimate the noise, about {3 * n_free} to "
            "calibrate well"
        )


@dataclass(frozen=True)
class Suspect:
    """A row that looks wrong and why; for a residual, how far off (robust sigma) and the
    residual itself (mm); 0 otherwise."""

    row: int
    reason: str
    score: float = 0.0
    residual: float = 0.0


def robust_outliers(
    residuals: FloatArray, rows: NDArray[np.intp], z: float = OUTLIER_Z
) -> list[Suspect]:
    """Rows whose residual is more than ``z`` robust standard deviations from the median.

    The scale is :func:`robcal.metrics.robust_scale` (``1.4826 * MAD``) of the residuals,
    which outliers do not inflate.
    """
    med = float(np.median(residuals))
    scale = robust_scale(residuals)
    if scale <= 0:
        return []
    score = np.abs(residuals - med) / scale
    return [
        Suspect(
            int(rows[i]),
            f"residual {residuals[i]:+.4f} mm is {score[i]:.1f} robust sigma "
            f"from the median (scale {scale:.4f} mm)",
            float(score[i]),
            float(residuals[i]),
        )
        for i in np.flatnonzero(score > z)
    ]


def tcp_contradictions(dataset: Dataset, robot: Robot, tol_mm: float = TCP_TOL_MM) -> list[Suspect]:
    """Rows whose controller TCP columns differ from the nominal model's tool point by > tol."""
    if dataset.tcp is None:
        return []
    gap = np.linalg.norm(tool_points(robot, dataset.q) - dataset.tcp, axis=1)
    return [
        Suspect(
            int(dataset.rows[i]),
            f"controller TCP is {gap[i]:.3f} mm from the nominal "
            f"model's tool point (tolerance {tol_mm:g} mm)",
        )
        for i in np.flatnonzero(gap > tol_mm)
    ]
