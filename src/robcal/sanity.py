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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.io.dataset import ANGLE_UNITS, Dataset
from robcal.io.pair_file import PairDataset
from robcal.kinematics import tool_points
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


def check_joint_units(dataset: Dataset, robot: Robot) -> None:
    """Raise when the joint values cannot be in the declared unit.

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
