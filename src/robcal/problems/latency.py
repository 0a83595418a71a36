"""A latency between the joint stream and the readings: a joint block (:mod:`~.chain`).

The reading logged in row ``i`` was taken ``tau`` before (``tau > 0``: the readings are late,
the joints' own values at the reading's instant are those of ``t_i - tau``), so the geometry
sees ``q(t_i - tau)``, expanded to second order about the row's own joints::

    dq = -tau qdot + tau**2 / 2 qddot,     d dq / d tau = -qdot + tau qddot

With central derivatives that expansion is the quadratic through the row and its neighbours:
a whole-sample latency is then exact up to the path's third derivative, where the first-order
term alone would leave half the row-to-row change of the velocity unexplained.

The derivatives come from the file's own rows in row order (:func:`row_data`), a smoothed
central difference (Savitzky-Golay, cubic over 5 rows), computed on the whole file before any
pose is left out or split off and carried per pose in the pose data: ``"joint_velocity"`` and
``"joint_acceleration"`` per sample of row order, and ``"joint_velocity_s"`` and
``"joint_acceleration_s"`` per second where the file has a ``time_s`` column. The record is
``latency``: kind ``time`` (s, shown in ms) over seconds, kind ``samples`` over row order.

Without the pose data (configurations other than the file's own, such as the predicted
accuracy over the limits) the block adds nothing: a latency is the streams', not the robot's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import DataError, InputError
from robcal.parameters import Parameter
from robcal.problems.chain import PoseData, register_joint_block
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: The file column of each row's time stamp (s); with it the latency is in seconds.
TIME_COLUMN = "time_s"
#: Pose-data keys: joint velocity and acceleration per sample of row order, and per second.
VELOCITY = "joint_velocity"
ACCELERATION = "joint_acceleration"
VELOCITY_S = "joint_velocity_s"
ACCELERATION_S = "joint_acceleration_s"
#: Rows of the smoothing window and the degree of the local polynomial (Savitzky-Golay).
WINDOW = 5
DEGREE = 3


def _weights(at: float) -> tuple[FloatArray, FloatArray]:
    """Weights of :data:`WINDOW` consecutive rows (offsets -2 .. 2) giving the first and second
    derivative at offset ``at`` of their least-squares polynomial of degree :data:`DEGREE`."""
    t = np.arange(WINDOW, dtype=np.float64) - WINDOW // 2
    fit = np.linalg.pinv(np.vander(t, DEGREE + 1, increasing=True))  # coefficients from rows
    powers = np.arange(DEGREE + 1, dtype=np.float64)
    d1 = powers * at ** np.maximum(powers - 1, 0)
    d2 = powers * (powers - 1) * at ** np.maximum(powers - 2, 0)
    return d1 @ fit, d2 @ fit


def _derivatives(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """First and second derivative of ``x`` (rows along axis 0) per row of row order: the
    Savitzky-Golay filter (a cubic over 5 rows, centred; the first and last two rows from
    the first and last window's cubic)."""
    n = x.shape[0]
    if n < WINDOW:
        if n < 2:
            return np.zeros_like(x), np.zeros_like(x)
        v = np.gradient(x, axis=0)
        return v, (np.gradient(v, axis=0) if n > 2 else np.zeros_like(x))
    h = WINDOW // 2
    v, a = np.empty_like(x), np.empty_like(x)
    w1, w2 = _weights(0.0)
    windows = np.stack([x[k : n - WINDOW + 1 + k] for k in range(WINDOW)])  # (5, n - 4, ...)
    v[h : n - h] = np.tensordot(w1, windows, axes=1)
    a[h : n - h] = np.tensordot(w2, windows, axes=1)
    for row, start, at in ((0, 0, -2.0), (1, 0, -1.0), (n - 2, n - WINDOW, 1.0),
                           (n - 1, n - WINDOW, 2.0)):  # fmt: skip
        e1, e2 = _weights(at)
        v[row] = np.tensordot(e1, x[start : start + WINDOW], axes=1)
        a[row] = np.tensordot(e2, x[start : start + WINDOW], axes=1)
    return v, a


def row_data(q: ArrayLike, time_s: ArrayLike | None = None, where: str = "") -> dict[str, Any]:
    """The joints' velocity and acceleration at each row of a whole file, in row order.

    Parameters
    ----------
    q : array of shape (n_rows, n_joints)
        Joint angles (rad), in the file's row order.
    time_s : array of shape (n_rows,), optional
        Each row's time (s), increasing; adds the per-second entries.
    where : str
        The file, for the error.

    Returns
    -------
    dict
        :data:`VELOCITY` (rad/sample) and :data:`ACCELERATION` (rad/sample**2), and with
        ``time_s`` :data:`VELOCITY_S` (rad/s) and :data:`ACCELERATION_S` (rad/s**2).
    """
    qa = np.asarray(q, dtype=np.float64)
    v, a = _derivatives(qa)
    out: dict[str, Any] = {VELOCITY: v, ACCELERATION: a}
    if time_s is None:
        return out
    t = np.asarray(time_s, dtype=np.float64).reshape(-1)
    dt, ddt = _derivatives(t)
    if t.shape[0] > 1 and not (np.all(np.diff(t) > 0) and np.all(dt > 0)):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1 if np.any(np.diff(t) <= 0) else 0
        raise DataError(f"{where}: column {TIME_COLUMN!r} must increase from row to row (data "
                        f"row {k + 1} does not); sort the file by time")  # fmt: skip
    dt = np.where(dt > 0, dt, 1.0)
    v_s = v / dt[:, None]
    out[VELOCITY_S] = v_s
    out[ACCELERATION_S] = (a - v_s * ddt[:, None]) / dt[:, None] ** 2
    return out


class Latency:
    """One time offset ``tau`` between the readings and the joints (late readings positive).

    Parameters
    ----------
    value : float
        ``tau``: seconds when ``per`` is ``"s"``, else samples of row order.
    per : {"sample", "s"}
        What ``tau`` counts: the pose data's per-sample or per-second derivatives.
    """

    name = "latency"
    #: What the block derives from a whole file in row order (:func:`row_data`).
    row_data = staticmethod(row_data)

    def __init__(self, value: float = 0.0, per: str = "sample") -> None:
        if per not in ("sample", "s"):
            raise InputError(f"latency counts samples or seconds ('sample' or 's'), got {per!r}")
        self.value = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(self.value):
            raise InputError("latency holds a value that is not finite")
        self.per = per

    @classmethod
    def zero(cls, robot: Robot) -> Latency:
        """No latency, in samples of row order (:meth:`for_pose_data` turns it to seconds)."""
        return cls()

    def for_pose_data(self, pose_data: PoseData) -> Latency:
        """The block in seconds when the pose data hold the per-second derivatives."""
        return Latency(self.value, "s" if VELOCITY_S in pose_data else "sample")

    # --- records and values -------------------------------------------------------------------
    def parameters(self, robot: Robot) -> list[Parameter]:
        """``latency``: kind ``time`` (s) or ``samples``, block ``latency``, no joint, no
        tolerance (a logging offset has no drawing)."""
        kind = "time" if self.per == "s" else "samples"
        return [Parameter("latency", kind, "latency", None, self.value)]

    def to_vector(self) -> FloatArray:
        """``[tau]``."""
        return np.array([self.value])

    def with_vector(self, v: ArrayLike) -> Latency:
        """The same block with ``tau = v[0]``."""
        return Latency(float(np.asarray(v, dtype=np.float64).reshape(-1)[0]), self.per)

    # --- the model ----------------------------------------------------------------------------
    def _rates(self, q: FloatArray, pose_data: PoseData) -> tuple[FloatArray, FloatArray]:
        keys = (VELOCITY_S, ACCELERATION_S) if self.per == "s" else (VELOCITY, ACCELERATION)
        if keys[0] not in pose_data:
            return np.zeros_like(q), np.zeros_like(q)
        rates = []
        for key in keys:
            arr = np.asarray(pose_data[key], dtype=np.float64)
            if arr.shape != q.shape:
                raise InputError(f"pose data {key!r} has shape {arr.shape}; expected {q.shape}")
            rates.append(arr)
        return rates[0], rates[1]

    def deflection(
        self, robot: Robot, q: FloatArray, pose_data: PoseData
    ) -> tuple[FloatArray, FloatArray]:
        """``dq = -tau v + tau**2 a / 2`` (n_poses, n_joints), rad, and ``d dq / d tau``
        (n_poses, n_joints, 1)."""
        qa = np.asarray(q, dtype=np.float64)
        v, a = self._rates(qa, pose_data)
        tau = self.value
        return -tau * v + 0.5 * tau**2 * a, (-v + tau * a)[:, :, None]

    def deflection_many(
        self, robot: Robot, q: FloatArray, values: FloatArray, pose_data: PoseData
    ) -> FloatArray:
        """``dq`` for many latencies ``values`` (n_sets, 1): (n_sets, n_poses, n_joints)."""
        qa = np.asarray(q, dtype=np.float64)
        v, a = self._rates(qa, pose_data)
        tau = np.asarray(values, dtype=np.float64).reshape(-1)[:, None, None]
        return np.asarray(-tau * v[None] + 0.5 * tau**2 * a[None])


register_joint_block(Latency.name, Latency.zero)
