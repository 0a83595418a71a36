"""A joint block written for the tests, the way a new block is written: a transmission (gear
ratio) error per joint, ``q_eff = (1 + k_j) q_j``. One module and one registration line; the
conformance suite then checks it in every problem it is put into."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.parameters import Parameter
from robcal.problems.chain import register_joint_block
from robcal.robot import Robot


class JointScale:
    """Relative transmission error of each joint (dimensionless).

    With a per-pose ``"gain"`` in the pose data (n_poses,), the error is scaled by it: a stand-in
    for blocks whose effect depends on per-pose inputs, such as compliance on the payload.
    """

    name = "joint-scale"

    def __init__(self, values: ArrayLike) -> None:
        self.values = np.asarray(values, dtype=np.float64).reshape(-1)

    @classmethod
    def zero(cls, robot: Robot) -> JointScale:
        return cls(np.zeros(robot.n_joints))

    def parameters(self, robot: Robot) -> list[Parameter]:
        return [Parameter(f"qscale[{j + 1}]", "scale", "joint_scale", j + 1, float(v))
                for j, v in enumerate(self.values)]  # fmt: skip

    def to_vector(self) -> NDArray[np.float64]:
        return self.values.copy()

    def with_vector(self, v: ArrayLike) -> JointScale:
        return JointScale(v)

    def deflection(
        self, robot: Robot, q: NDArray[np.float64], pose_data: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        n, J = q.shape
        qg = q * _gain(pose_data, n)[:, None]
        d = np.zeros((n, J, J))
        d[:, np.arange(J), np.arange(J)] = qg
        return self.values * qg, d

    def deflection_many(
        self, robot: Robot, q: NDArray[np.float64], values: NDArray[np.float64], pose_data: Any
    ) -> NDArray[np.float64]:
        return values[:, None, :] * (q * _gain(pose_data, q.shape[0])[:, None])[None]


def _gain(pose_data: Any, n: int) -> NDArray[np.float64]:
    return np.asarray(pose_data.get("gain", np.ones(n)), dtype=np.float64)


register_joint_block(JointScale.name, JointScale.zero)
