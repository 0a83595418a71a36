"""Full poses from a 6D probe on a laser tracker: position and orientation, each weighted.

The instrument reads ``p = R_inst p_tool + t_inst`` and ``R = R_inst R_flange R_probe``, where
``R_probe`` (``probe.rx/ry/rz``, rad) is the probe's orientation on the flange. Residuals per
pose: the position error (3 rows, mm), then the rotation ``log(R_measured^T R_predicted)``
(3 rows, rad); each is divided by its stated sigma, so the rows are dimensionless.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import ParameterSpace, block_records
from robcal.problems.base import ProblemBase, check_rows
from robcal.problems.chain import Chain, JointBlock, PoseData
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot
from robcal.rotations import (
    left_jacobian_inverse,
    rotation_log,
    rpy_axes,
    rpy_derivatives,
    rpy_matrix,
)

FloatArray = NDArray[np.float64]

POSE_NAMES = ("inst.x", "inst.y", "inst.z", "inst.rx", "inst.ry", "inst.rz",
              "probe.rx", "probe.ry", "probe.rz")  # fmt: skip
POSE_KINDS = ("length",) * 3 + ("angle",) * 6
POSE_UNITS = ("mm", "mm", "mm", "rad", "rad", "rad", "rad", "rad", "rad")


class PoseProblem(ProblemBase):
    """Full poses from a 6D probe on a laser tracker.

    Parameters
    ----------
    robot : Robot
    inst : array (9,)
        Start values of ``inst.x/y/z`` (mm), ``inst.rx/ry/rz`` and ``probe.rx/ry/rz`` (rad).
    q : array (n_poses, n_joints), rad
    positions : array (n_poses, 3), mm, instrument frame
    rotations : array (n_poses, 3, 3), instrument frame
    sigma_mm, sigma_rad : float
        Stated standard deviations of the position and orientation readings.
    free : sequence of str
    blocks, pose_data : optional
        Joint blocks and their per-pose data, as in :class:`~robcal.problems.Problem`.
    """

    weighted = True
    instrument = "6D probe on a laser tracker"
    frame_note = (
        "a tracker measures in its own frame, whose pose (inst.*) absorbs where the robot's "
        "base stands"
    )

    def __init__(
        self,
        robot: Robot,
        inst: ArrayLike,
        q: ArrayLike,
        positions: ArrayLike,
        rotations: ArrayLike,
        sigma_mm: float,
        sigma_rad: float,
        free: Sequence[str],
        *,
        blocks: Sequence[JointBlock] = (),
        pose_data: PoseData | None = None,
    ) -> None:
        if sigma_mm <= 0 or sigma_rad <= 0:
            raise InputError("sigma_mm and sigma_rad must be positive")
        self.robot = robot
        self.q = robot.check_configurations(q)
        n = self.q.shape[0]
        self.positions = np.asarray(positions, dtype=np.float64).reshape(n, 3)
        self.rotations = np.asarray(rotations, dtype=np.float64).reshape(n, 3, 3)
        self.inst = np.asarray(inst, dtype=np.float64).reshape(9)
        self.sigma_mm = float(sigma_mm)
        self.sigma_rad = float(sigma_rad)
        own = block_records(POSE_NAMES[:6], POSE_KINDS[:6], "instrument", self.inst[:6])
        own += block_records(POSE_NAMES[6:], POSE_KINDS[6:], "probe", self.inst[6:])
        self.chain = Chain(robot, blocks, pose_data)
        self.space = ParameterSpace(self.chain.parameters() + own, tuple(free))

    @property
    def n_measurements(self) -> int:
        """Six rows per pose."""
        return 6 * int(self.q.shape[0])

    @property
    def reading_sigma(self) -> FloatArray:
        """``sigma_mm`` for the three position rows, ``sigma_rad`` for the three rotation rows."""
        per_pose = [self.sigma_mm] * 3 + [self.sigma_rad] * 3
        return np.tile(np.array(per_pose), self.q.shape[0])

    @property
    def characteristic_length(self) -> float:
        """A thousand: the rows are dimensionless, of order one per sigma."""
        return 1000.0

    def split(self, full: ArrayLike) -> tuple[Robot, FloatArray]:
        """The robot and the nine instrument/probe parameters of a full vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.chain.split(x[:k])[0], x[k:]

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """Position (mm) and rotation (rad) errors, six per pose, and their Jacobian."""
        k = self.chain.n_parameters
        own = np.asarray(full[k:], dtype=np.float64)
        p, Rwf, Jp, Ja = self.chain.pose_and_jacobian(full[:k], self.q)
        R_inst = rpy_matrix(*own[3:6])
        R_probe = rpy_matrix(*own[6:9])
        pos = p @ R_inst.T + own[:3]
        e = rotation_log(np.swapaxes(self.rotations, 1, 2) @ (R_inst @ Rwf @ R_probe))
        res = np.concatenate([pos - self.positions, e], axis=1).reshape(-1)
        if not jac:
            return res, None
        return res, self._jacobian(own, p, Rwf, Jp, Ja, e)

    def _jacobian(
        self,
        own: FloatArray,
        p: FloatArray,
        Rwf: FloatArray,
        Jp: FloatArray,
        Ja: FloatArray,
        e: FloatArray,
    ) -> FloatArray:
        """Jacobian of the six rows of each pose for every parameter, (6 n, n_total)."""
        n, k = p.shape[0], self.chain.n_parameters
        R_inst = rpy_matrix(*own[3:6])
        J = np.zeros((n, 6, k + 9))
        J[:, 0:3, :k] = np.einsum("ij,njp->nip", R_inst, Jp)
        J[:, 0:3, k : k + 3] = np.eye(3)
        dR = rpy_derivatives(*own[3:6])
        for c in range(3):
            J[:, 0:3, k + 3 + c] = p @ dR[c].T
        # Rotation rows: each parameter turns R_pred on the left by v; the residual moves by
        # J_l(e)^-1 R_meas^T v.
        M = left_jacobian_inverse(e) @ np.swapaxes(self.rotations, 1, 2)  # (n, 3, 3)
        J[:, 3:6, :k] = np.einsum("nij,njp->nip", M, np.einsum("ij,njp->nip", R_inst, Ja))
        for c, v in enumerate(rpy_axes(own[4], own[5])):  # inst.rx, ry, rz
            J[:, 3:6, k + 3 + c] = M @ v
        RW = R_inst @ Rwf  # (n, 3, 3)
        for c, v in enumerate(rpy_axes(own[7], own[8])):  # probe.rx, ry, rz
            J[:, 3:6, k + 6 + c] = np.einsum("nij,nj->ni", M, RW @ v)
        return J.reshape(6 * n, k + 9)

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Residuals of many full vectors, set by set (rotations are not batched over sets, so
        the nonlinear RPF is slow here; the linearized one is not)."""

        def residuals(rows: ArrayLike | None = None) -> FloatArray:
            idx = check_rows(rows, self.n_measurements)
            return np.stack([self.raw_residuals(x, False)[0][idx] for x in full])

        return residuals
