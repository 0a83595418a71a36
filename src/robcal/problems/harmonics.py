"""Joint transmission errors: a joint block (:mod:`robcal.problems.chain`) periodic in each
joint's angle.

An eccentric gear or encoder turns joint ``j`` by an error that repeats every turn; its first
``K`` harmonics are::

    dq_j = sum_k  s_jk sin(k q_j) + c_jk cos(k q_j),     k = 1 .. K

with records ``harm[j].sin{k}`` and ``harm[j].cos{k}`` (kind ``angle``: rad, shown in deg;
block ``harmonics``; tolerance :data:`TOLERANCE`, 0.05 deg), ``K = 2`` by default
(``--extras harmonics:K`` for another). The block is linear in its values and independent of
the geometry.

What the geometry shares with it: ``cos(k q_j)`` over a range much smaller than its period is
close to a constant, the joint offset ``theta[j]``, and ``sin(k q_j)`` close to a slope; over a
range of a quarter period or less the two are hard to tell from the offset (and each other),
and the identifiability analysis keeps ``theta[j]`` (it comes first in
:data:`robcal.parameters.PREFERENCE`) and leaves out what it cannot separate. Over a wider
range ``cos(q_j)`` is not degenerate with ``theta[j]`` but strongly correlated with it (|rho|
about 0.99 on random poses of the ER20-C10): both are kept, and the tolerance's prior holds
the harmonic where the data leave the split between them open.
:meth:`Harmonics.words` names the joints whose range in the rows is that small. A joint that
does not move the measured point (the flange joint of a tool on its axis) gives no columns.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter
from robcal.problems.chain import PoseData, register_joint_block
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: Harmonics per joint when ``--extras harmonics`` names none.
DEFAULT_ORDER = 2
#: The most harmonics per joint ``harmonics:K`` accepts.
MAX_ORDER = 8
#: How large a harmonic can plausibly be (rad): 0.05 deg, 3 arc minutes, a few times a
#: precision reducer's specified transmission error (about 1 arc minute peak to peak). The
#: prior of a calibration, and the scale the determination is judged against.
TOLERANCE = float(np.radians(0.05))


def parse_order(text: str | int) -> int:
    """``K`` of ``harmonics:K``: an integer from 1 to :data:`MAX_ORDER`."""
    try:
        k = int(str(text).strip())
    except ValueError:
        k = 0
    if not 1 <= k <= MAX_ORDER:
        raise InputError(f"--extras harmonics:{text}: the number of harmonics must be an "
                         f"integer from 1 to {MAX_ORDER}, e.g. harmonics:2")  # fmt: skip
    return k


class Harmonics:
    """``K`` harmonics of each joint's transmission error (rad).

    Parameters
    ----------
    values : array of shape (n_joints * 2 * order,)
        Per joint, per harmonic ``k = 1 .. K``: the sine's then the cosine's amplitude (rad).
    order : int
        ``K``.
    """

    name = "harmonics"

    def __init__(self, values: ArrayLike, order: int = DEFAULT_ORDER) -> None:
        self.order = parse_order(order)
        self.values = np.array(values, dtype=np.float64).reshape(-1)
        if self.values.size % (2 * self.order):
            raise InputError(f"harmonics of order {self.order} need 2 x {self.order} values "
                             f"per joint, got {self.values.size}")  # fmt: skip
        if not np.all(np.isfinite(self.values)):
            raise InputError("harmonics hold a value that is not finite")

    @classmethod
    def zero(cls, robot: Robot, order: str | int = DEFAULT_ORDER) -> Harmonics:
        """No transmission error, ``order`` harmonics per joint of ``robot``."""
        k = parse_order(order)
        return cls(np.zeros(robot.n_joints * 2 * k), k)

    # --- records and values -------------------------------------------------------------------
    def parameters(self, robot: Robot) -> list[Parameter]:
        """``harm[j].sin{k}``, ``harm[j].cos{k}`` per joint and harmonic: kind ``angle``, block
        ``harmonics``, joint ``j``, tolerance :data:`TOLERANCE`."""
        if self.values.size != robot.n_joints * 2 * self.order:
            raise InputError(f"harmonics have {self.values.size} values; robot {robot.name!r} "
                             f"needs {robot.n_joints * 2 * self.order}")  # fmt: skip
        names = [f"harm[{j + 1}].{f}{k}" for j in range(robot.n_joints)
                 for k in range(1, self.order + 1) for f in ("sin", "cos")]  # fmt: skip
        return [Parameter(n, "angle", "harmonics", int(i) // (2 * self.order) + 1, float(v),
                          TOLERANCE)
                for i, (n, v) in enumerate(zip(names, self.values, strict=True))]  # fmt: skip

    def to_vector(self) -> FloatArray:
        """The amplitudes (rad), in the order of :meth:`parameters`."""
        return self.values.copy()

    def with_vector(self, v: ArrayLike) -> Harmonics:
        """The same block with amplitudes ``v``."""
        return Harmonics(v, self.order)

    # --- the model ----------------------------------------------------------------------------
    def basis(self, q: ArrayLike) -> FloatArray:
        """``sin(k q_j)``, ``cos(k q_j)`` (n_poses, n_joints, 2 K), in the values' order."""
        qa = np.asarray(q, dtype=np.float64)
        kq = qa[:, :, None] * np.arange(1, self.order + 1)
        return np.stack([np.sin(kq), np.cos(kq)], axis=3).reshape(*qa.shape, 2 * self.order)

    def deflection(
        self, robot: Robot, q: FloatArray, pose_data: PoseData
    ) -> tuple[FloatArray, FloatArray]:
        """``dq`` (n_poses, n_joints), rad, and ``d dq / d values`` (n_poses, n, n * 2K):
        joint ``j``'s row holds its own basis only."""
        B = self.basis(q)
        n_poses, n, m = B.shape
        dq = np.einsum("njm,jm->nj", B, self.values.reshape(n, m))
        d = np.zeros((n_poses, n, n, m))
        d[:, np.arange(n), np.arange(n), :] = B
        return dq, d.reshape(n_poses, n, n * m)

    def deflection_many(
        self, robot: Robot, q: FloatArray, values: FloatArray, pose_data: PoseData
    ) -> FloatArray:
        """``dq`` for many amplitude sets ``values`` (n_sets, n * 2K): (n_sets, n_poses, n)."""
        B = self.basis(q)
        n, m = B.shape[1:]
        V = np.asarray(values, dtype=np.float64).reshape(-1, n, m)
        return np.asarray(np.einsum("njm,sjm->snj", B, V))

    def words(self, robot: Robot, q: FloatArray, pose_data: PoseData) -> list[str]:
        """The joints whose range in the rows is at most a quarter of the first harmonic's
        period (90 deg): there the harmonics look like an offset and a slope."""
        span = np.degrees(np.ptp(np.asarray(q, dtype=np.float64), axis=0))
        small = [f"{j + 1} ({s:.3g} deg)" for j, s in enumerate(span) if s <= 90.0]
        if not small:
            return []
        return [
            f"--extras harmonics: joint(s) {', '.join(small)} sweep a quarter turn or less, "
            "too small a range for a period: their harmonics look like a joint offset and "
            "a slope there, so what is identified of them holds within that range only"
        ]


register_joint_block(Harmonics.name, Harmonics.zero)
