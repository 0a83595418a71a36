"""Backlash: a joint block (:mod:`robcal.problems.chain`) whose offset follows the direction the
joint last moved.

Each joint ``j`` has a play ``b_j`` (rad, shown in deg): after a motion in the positive
direction the output lags its encoder by half the play, after a negative one it leads by as
much, so the geometry sees::

    dq_ij = -b_j s_ij / 2,     s_ij = sign(q_ij - q_(i-1)j)

``s_ij`` is the direction of the joint's last motion in the file's row order, carried forward
while the joint is still (a change below :data:`STILL_RAD`); the rows before the joint's first
motion take that motion's direction, and a joint that never moves has ``s = 0`` (no effect).
Tolerance :data:`TOLERANCE` (0.1 deg). ``b_j > 0`` is the usual play (the output behind the
motion); the mean of the two sides is the joint offset ``theta[j]``. The directions are
computed on the whole file before any pose is left out (:func:`row_data`) and ride in the pose
data as ``"joint_direction"`` (n_poses, n_joints); without them (configurations other than the
file's own) the block adds nothing: the model then predicts the middle of the play.

A joint that never reverses in the rows has one direction throughout: its backlash is a
constant offset there, the same as ``theta[j]``, and the data cannot see it
(:meth:`Backlash.words` says so; the identifiability analysis leaves it out).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter
from robcal.problems.chain import PoseData, register_joint_block
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: How large a joint's play can plausibly be (rad): 0.1 deg, 6 arc minutes, a worn reducer
#: (a new precision reducer specifies about 1 arc minute). The prior of a calibration.
TOLERANCE = float(np.radians(0.1))
#: Pose-data key: the direction of each joint's last motion at each pose (-1, 0 or +1).
DIRECTION = "joint_direction"
#: A joint whose angle changes by less than this from one row to the next is still (rad):
#: 1e-6 rad is 0.2 arc seconds, below any industrial encoder's noise of interest.
STILL_RAD = 1e-6


def directions(q: ArrayLike) -> FloatArray:
    """The direction of each joint's last motion at each row (n_rows, n_joints) of ``q``
    (rad, in row order): -1, +1, or 0 for a joint that never moves (see the module notes)."""
    qa = np.asarray(q, dtype=np.float64)
    n, m = qa.shape
    out = np.zeros((n, m))
    if n < 2:
        return out
    step = np.diff(qa, axis=0)
    moving = np.abs(step) > STILL_RAD
    for j in range(m):
        moves = np.flatnonzero(moving[:, j])
        if moves.size == 0:
            continue
        # the row of the last motion at or before each row (row k+1 ends step k)
        last = np.maximum.accumulate(np.where(moving[:, j], np.arange(n - 1), -1))
        last = np.where(last < 0, moves[0], last)
        out[1:, j] = np.sign(step[last, j])
        out[0, j] = np.sign(step[moves[0], j])
    return out


def row_data(q: ArrayLike, time_s: ArrayLike | None = None, where: str = "") -> dict[str, Any]:
    """``{"joint_direction": directions(q)}`` for a whole file in row order."""
    return {DIRECTION: directions(q)}


def reversals(direction: ArrayLike) -> NDArray[np.intp]:
    """How often each joint changes direction over the rows (n_joints,)."""
    s = np.asarray(direction, dtype=np.float64)
    if s.shape[0] < 2:
        return np.zeros(s.shape[1], dtype=np.intp)
    return np.asarray(np.sum((s[1:] != s[:-1]) & (s[1:] != 0) & (s[:-1] != 0), axis=0),
                      dtype=np.intp)  # fmt: skip


class Backlash:
    """One play per joint (rad): ``dq_j = -b_j s_j / 2``.

    Parameters
    ----------
    values : array of shape (n_joints,)
        ``b_1 .. b_n``, rad.
    """

    name = "backlash"
    #: What the block derives from a whole file in row order (:func:`row_data`).
    row_data = staticmethod(row_data)

    def __init__(self, values: ArrayLike) -> None:
        self.values = np.array(values, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(self.values)):
            raise InputError("backlash holds a value that is not finite")

    @classmethod
    def zero(cls, robot: Robot) -> Backlash:
        """No play on any joint."""
        return cls(np.zeros(robot.n_joints))

    # --- records and values -------------------------------------------------------------------
    def parameters(self, robot: Robot) -> list[Parameter]:
        """``backlash[1] .. backlash[n]``: kind ``angle``, block ``backlash``, joint ``j``,
        tolerance :data:`TOLERANCE`."""
        if self.values.size != robot.n_joints:
            raise InputError(f"backlash has {self.values.size} values; robot {robot.name!r} "
                             f"has {robot.n_joints} joints")  # fmt: skip
        return [Parameter(f"backlash[{j + 1}]", "angle", "backlash", j + 1, float(v), TOLERANCE)
                for j, v in enumerate(self.values)]  # fmt: skip

    def to_vector(self) -> FloatArray:
        """The plays (rad)."""
        return self.values.copy()

    def with_vector(self, v: ArrayLike) -> Backlash:
        """The same block with plays ``v``."""
        return Backlash(v)

    # --- the model ----------------------------------------------------------------------------
    @staticmethod
    def _direction(q: FloatArray, pose_data: PoseData) -> FloatArray:
        if DIRECTION not in pose_data:
            return np.zeros_like(q)
        s = np.asarray(pose_data[DIRECTION], dtype=np.float64)
        if s.shape != q.shape:
            raise InputError(f"pose data {DIRECTION!r} has shape {s.shape}; expected {q.shape}")
        return s

    def deflection(
        self, robot: Robot, q: FloatArray, pose_data: PoseData
    ) -> tuple[FloatArray, FloatArray]:
        """``dq = -b s / 2`` (n_poses, n_joints), rad, and ``d dq / d b`` (n_poses, n, n):
        diagonal, ``-s / 2``."""
        qa = np.asarray(q, dtype=np.float64)
        half = -0.5 * self._direction(qa, pose_data)
        n_poses, n = half.shape
        d = np.zeros((n_poses, n, n))
        d[:, np.arange(n), np.arange(n)] = half
        return self.values * half, d

    def deflection_many(
        self, robot: Robot, q: FloatArray, values: FloatArray, pose_data: PoseData
    ) -> FloatArray:
        """``dq`` for many play sets ``values`` (n_sets, n): (n_sets, n_poses, n)."""
        half = -0.5 * self._direction(np.asarray(q, dtype=np.float64), pose_data)
        return np.asarray(values)[:, None, :] * half[None]

    def words(self, robot: Robot, q: FloatArray, pose_data: PoseData) -> list[str]:
        """What the rows cannot show: joints that never move, or never reverse."""
        if DIRECTION not in pose_data:
            return []
        s = np.asarray(pose_data[DIRECTION])
        turns = reversals(s)
        still = [j + 1 for j in range(s.shape[1]) if not np.any(s[:, j])]
        one_way = [j + 1 for j in range(s.shape[1]) if np.any(s[:, j]) and turns[j] == 0]
        out = []
        if still:
            out.append(f"--extras backlash: joint(s) {', '.join(map(str, still))} never move "
                       "in the rows, so their backlash has no effect here")  # fmt: skip
        if one_way:
            names = ", ".join(f"backlash[{j}]" for j in one_way)
            acts, them = ("acts", "it") if len(one_way) == 1 else ("act", "them")
            out.append(f"--extras backlash: joint(s) {', '.join(map(str, one_way))} never "
                       f"reverse in row order, so {names} {acts} as a constant joint offset "
                       f"(theta) and the data cannot see {them}; approach the poses from both "
                       "sides to measure the play")  # fmt: skip
        return out


register_joint_block(Backlash.name, Backlash.zero)
