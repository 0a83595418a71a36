"""Is the data's scale possible for this robot? Units and absurd readings, before any fit.

A wrong unit or one wild reading used to end in a confident, wrong model: metres read as mm
gave "RMS reduced by 100%", one distance of 1e12 mm started the anchor at 2.6e15 mm. These
checks use bounds that hold for any robot close to its nominal model, whatever the anchor or
the tracker pose, and each failure is one line that says what looks wrong and which option
fixes it.

- **Distances.** A reading is a distance from a fixed point (plus a constant offset), so it
  changes between two poses by at most the distance the tool moves: ``|d_i - d_j| <= |p_i -
  p_j|``. Its spread therefore cannot exceed the tool's (``std(d) <= rms radius of the tool
  points``, exactly, for any 1-Lipschitz function), and a reading farther from the median than
  the tool cloud's diameter is impossible. A spread a hundred times smaller than the tool's is
  not impossible, but no real campaign shows it: it is metres read as mm.
- **Positions.** A tracker's frame is rigid: the measured cloud has the tool cloud's size.
- **Joints.** All values within +-pi while the file says deg are radians; values beyond 2 pi
  while it says rad are degrees.
- **Frames and order.** A tracker frame that only a reflection maps onto the nominal tool
  points is left-handed (:func:`check_handedness`); joint columns that fit far better read
  backwards are in reverse order (:func:`check_joint_order`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError, InputError
from robcal.io.contact_file import ContactDataset
from robcal.io.dataset import ANGLE_UNITS, Dataset
from robcal.io.pair_file import PairDataset
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import fit_anchor_and_offset
from robcal.metrics import robust_scale
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: Below this share of the tool's spread, distances are metres read as mm.
TOO_SMALL = 0.02
#: Above this share (the bound is 1, plus model error), distances or positions are too large.
TOO_LARGE = 1.5
#: Slack (mm) on the bounds, for the robot's errors and a sensor's noise.
SLACK_MM = 20.0
#: The checks need at least this many poses (per station).
MIN_POSES = 5


def check_joint_units(dataset: Dataset | ContactDataset, robot: Robot) -> None:
    """Raise when the joint values cannot be in the declared unit (of a measurement or a
    contact file).

    Declared ``deg`` but every value within +-2 pi (and not all zero) on a robot whose limits
    allow far more: radians (a campaign in degrees that never leaves +-6.3 deg on any joint
    would not calibrate anything). Declared ``rad`` but some value beyond 2 pi: degrees. Runs
    before the limit check, whose message would otherwise blame the limits.
    """
    if dataset.n_poses < MIN_POSES:
        return
    unit = dataset.columns.joint_unit
    values = dataset.q / ANGLE_UNITS[unit]  # as written in the file
    largest = float(np.max(np.abs(values)))
    joints = ", ".join(dataset.columns.joints or ())
    where = f"{dataset.path}, columns {joints}"
    reach = float(np.degrees(np.max(np.maximum(np.abs(robot.q_min), np.abs(robot.q_max)))))
    if unit == "deg" and 0.0 < largest <= 2.0 * np.pi + 1e-9 and reach > 60.0:
        raise DataError(
            f"{where}: every joint value lies within +-6.2832 (largest {largest:.4g}) although "
            "they are read as deg: they look like radians; add --joint-unit rad (if they really "
            "are degrees, this campaign barely moves the robot)"
        )
    if unit == "rad" and largest > 2.0 * np.pi + 1e-9:
        raise DataError(
            f"{where}: a joint value of {largest:.4g} rad is more than a full turn: they look like "
            "degrees; use --joint-unit deg"
        )


def _cloud_radius(points: FloatArray) -> tuple[float, float]:
    """RMS and largest distance of points from their centroid (mm)."""
    r = np.linalg.norm(points - points.mean(axis=0), axis=1)
    return float(np.sqrt(np.mean(r**2))), float(r.max())


def impossible_readings(
    dataset: Dataset, robot: Robot, points: FloatArray | None = None
) -> NDArray[np.intp]:
    """Poses (indices) whose reading no robot near the nominal one can produce: farther from the
    median reading of its station (or the median position) than the tool cloud's diameter.
    ``points``: the nominal tool points at ``dataset.q``, when the caller has them."""
    points = tool_points(robot, dataset.q) if points is None else points
    bad: list[NDArray[np.intp]] = []
    if dataset.positions is not None:
        _, radius = _cloud_radius(points)
        dev = np.linalg.norm(dataset.positions - np.median(dataset.positions, axis=0), axis=1)
        return np.flatnonzero(dev > 2.0 * radius + SLACK_MM)
    for k in range(len(dataset.station_labels)):
        rows = np.flatnonzero(dataset.station == k)
        if rows.size < MIN_POSES:
            continue
        _, radius = _cloud_radius(points[rows])
        d = dataset.distance[rows]
        bad.append(rows[np.abs(d - np.median(d)) > 2.0 * radius + SLACK_MM])
    return np.sort(np.concatenate(bad)) if bad else np.zeros(0, dtype=np.intp)


def check_reading_scale(
    dataset: Dataset, robot: Robot, skip: NDArray[np.intp], points: FloatArray | None = None
) -> None:
    """Raise when the readings' spread is impossible (too large) or implausible (far too small)
    for the tool's motion: a wrong ``--length-unit``. ``skip``: poses already known to be wrong
    (:func:`impossible_readings`), left out of the spreads; ``points``: the nominal tool points
    at ``dataset.q``, when the caller has them."""
    keep = np.ones(dataset.n_poses, dtype=bool)
    keep[skip] = False
    data = dataset if keep.all() else dataset.select(keep)
    points = tool_points(robot, data.q) if points is None else points[keep]
    unit = data.columns.length_unit
    smaller = ("try --length-unit mm, or 'units: {length: mm}' in a column map or campaign file"
               if unit == "m" else "check the column holds mm")  # fmt: skip
    larger = ("try --length-unit m, or 'units: {length: m}' in a column map or campaign file"
              if unit == "mm" else "check the column holds metres")  # fmt: skip
    if data.positions is not None:
        if data.n_poses < MIN_POSES:
            return
        tool, _ = _cloud_radius(points)
        seen, _ = _cloud_radius(data.positions)
        ratio = seen / tool if tool > 0 else 1.0
        if tool > 50.0 and not TOO_SMALL < ratio < 1.0 / TOO_SMALL:
            raise DataError(
                f"{data.path}: the measured positions spread over {seen:.4g} mm (RMS about their "
                f"centre) while the nominal tool points spread over {tool:.4g} mm; a tracker's "
                f"frame is rigid, so the length unit looks wrong (read as {unit}; "
                f"{smaller if ratio > 1 else larger})"
            )
        return
    for k, label in enumerate(data.station_labels):
        rows = data.station == k
        if int(rows.sum()) < MIN_POSES:
            continue
        tool, _ = _cloud_radius(points[rows])
        spread = robust_scale(data.distance[rows])
        at = f"station {label!r}" if label else "the distances"
        if spread > TOO_LARGE * tool + SLACK_MM:
            raise DataError(
                f"{data.path}: {at} vary by {spread:.4g} mm (robust std) but the tool moves only "
                f"{tool:.4g} mm (RMS about its centre), and a distance to a fixed point cannot "
                f"vary more than the point moves: the length unit looks wrong (read as {unit}; "
                f"{smaller})"
            )
        if tool > 50.0 and spread < TOO_SMALL * tool:
            raise DataError(
                f"{data.path}: {at} vary by only {spread:.4g} mm (robust std) while the tool moves "
                f"{tool:.4g} mm (RMS about its centre): the length unit looks wrong (read as "
                f"{unit}; {larger})"
            )


def check_pair_lengths(data: PairDataset, robot: Robot) -> None:
    """Raise when a pair file's lengths cannot be in its declared unit: a length reads the
    distance between two tool points, so the median length is near the median nominal distance
    of the pairs (a built robot is within millimetres of its drawing); below
    :data:`TOO_SMALL` of it the lengths are metres read as mm, above ``1 / TOO_SMALL`` mm read as
    metres."""
    if data.n_pairs == 0:
        return
    points = tool_points(robot, data.q)
    nominal = np.linalg.norm(points[data.pairs[:, 0]] - points[data.pairs[:, 1]], axis=1)
    expected, seen = float(np.median(nominal)), float(np.median(data.length))
    unit = data.columns.length_unit
    if expected > 5.0 and seen < TOO_SMALL * expected:
        raise DataError(
            f"{data.path}, column {data.columns.length!r}: the lengths (median {seen:.4g} mm) are "
            f"far shorter than the nominal distances between the pairs' tool points (median "
            f"{expected:.4g} mm): the length unit looks wrong (read as {unit}; try "
            "--length-unit m, 'units: {length: m}' in a campaign file)"
        )
    if seen > expected / TOO_SMALL + SLACK_MM:
        raise DataError(
            f"{data.path}, column {data.columns.length!r}: the lengths (median {seen:.4g} mm) are "
            f"far longer than the nominal distances between the pairs' tool points (median "
            f"{expected:.4g} mm): the length unit looks wrong (read as {unit}; try "
            "--length-unit mm, 'units: {length: mm}' in a campaign file)"
        )


# --- frames and column order ----------------------------------------------------------------

#: Most poses the frame and order checks use (evenly spread over the file).
CHECK_POSES = 2000
#: A mirrored frame or reversed joint columns must fit this many times better to be named.
MUCH_BETTER = 10.0
#: ... and the data as written must fit worse than this (mm, median absolute residual).
BAD_FIT_MM = 5.0


def _spread(n: int) -> NDArray[np.intp]:
    """At most :data:`CHECK_POSES` indices spread evenly over ``n`` poses."""
    return np.unique(np.linspace(0, n - 1, min(n, CHECK_POSES)).astype(np.intp))


def _rigid_misfit(points: FloatArray, measured: FloatArray, mirror: bool) -> float:
    """Median distance (mm) between ``measured`` and ``points`` moved by the best rotation (or,
    with ``mirror``, the best rotation composed with a reflection) and translation."""
    cp, cm = points.mean(axis=0), measured.mean(axis=0)
    U, _, Vt = np.linalg.svd((measured - cm).T @ (points - cp))
    proper = np.sign(np.linalg.det(U @ Vt))
    D = np.diag([1.0, 1.0, -proper if mirror else proper])
    R = U @ D @ Vt
    return float(np.median(np.linalg.norm(measured - cm - (points - cp) @ R.T, axis=1)))


def check_handedness(dataset: Dataset, robot: Robot) -> None:
    """Raise when a position file's frame is left-handed (mirrored: one axis flipped, ``y ->
    -y``): no rotation maps the nominal tool points onto the measured ones, a reflection does
    (:data:`MUCH_BETTER` times closer)."""
    if dataset.positions is None or dataset.n_poses < MIN_POSES:
        return
    idx = _spread(dataset.n_poses)
    points = tool_points(robot, dataset.q[idx])
    measured = dataset.positions[idx]
    rotated = _rigid_misfit(points, measured, mirror=False)
    mirrored = _rigid_misfit(points, measured, mirror=True)
    if rotated > BAD_FIT_MM and mirrored * MUCH_BETTER < rotated:
        cols = ", ".join(dataset.columns.position or ())
        raise DataError(
            f"{dataset.path}, columns {cols}: the measured positions are a mirror image of the "
            f"nominal tool points (through a reflection they fit to {mirrored:.3g} mm, median; "
            f"through any rotation to {rotated:.3g} mm): the tracker frame is left-handed; flip "
            "the sign of one axis (e.g. y) or export the positions in a right-handed frame"
        )


def _distance_misfit(points: FloatArray, distance: FloatArray, station: NDArray[np.intp]) -> float:
    """Median absolute residual (mm) of each station's best anchor and offset."""
    res = []
    for k in np.unique(station):
        rows = station == k
        if int(rows.sum()) < MIN_POSES:
            continue
        anchor, offset = fit_anchor_and_offset(points[rows], distance[rows])
        res.append(np.linalg.norm(points[rows] - anchor, axis=1) + offset - distance[rows])
    return float(np.median(np.abs(np.concatenate(res)))) if res else 0.0


def check_joint_order(dataset: Dataset, robot: Robot) -> None:
    """Raise when the joint columns look written in reverse order (``j6..j1``): the readings
    fit the nominal robot :data:`MUCH_BETTER` times better with the columns reversed (anchor
    and offset, or the tracker pose, fitted either way), and badly as written."""
    if dataset.n_poses < 2 * MIN_POSES or robot.n_joints < 2:
        return
    idx = _spread(dataset.n_poses)
    q = dataset.q[idx]
    flipped = q[:, ::-1]
    inside = np.all((flipped >= robot.q_min - 1e-12) & (flipped <= robot.q_max + 1e-12))
    if not inside:
        return
    try:
        if dataset.positions is not None:
            measured = dataset.positions[idx]
            written = _rigid_misfit(tool_points(robot, q), measured, mirror=False)
            reversed_ = _rigid_misfit(tool_points(robot, flipped), measured, mirror=False)
        else:
            d, st = dataset.distance[idx], dataset.station[idx]
            written = _distance_misfit(tool_points(robot, q), d, st)
            reversed_ = _distance_misfit(tool_points(robot, flipped), d, st)
    except (InputError, np.linalg.LinAlgError):  # degenerate poses: other checks name them
        return
    if written > BAD_FIT_MM and reversed_ * MUCH_BETTER < written:
        cols = dataset.columns.joints or ()
        back = ",".join(reversed(cols))
        raise DataError(
            f"{dataset.path}, columns {', '.join(cols)}: the joint columns look reversed: read "
            f"in reverse order they fit the readings to {reversed_:.3g} mm (median), as written "
            f"to {written:.3g} mm; if joint 1 is in column {cols[-1]!r}, name the columns in "
            f"joint order with --joints {back}"
        )
