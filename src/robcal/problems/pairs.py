"""Distances between the tool points of pairs of configurations: a ballbar, or ISO 9283 distance
accuracy from any instrument (the paper's eq. 6).

Each reading involves two configurations, so the problem keeps the pairs as index arrays into its
configurations. Pair distances do not change when the whole robot moves or turns.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.measurements.pair_distance import PairDistance
from robcal.problems.base import MeasuredProblem, check_rows
from robcal.problems.chain import JointBlock, PoseData
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def _checked_pairs(pairs: ArrayLike, n_poses: int, n_readings: int) -> NDArray[np.intp]:
    ij = np.asarray(pairs, dtype=np.intp).reshape(-1, 2)
    if n_readings != ij.shape[0]:
        raise InputError(f"{ij.shape[0]} pairs but {n_readings} measured distances")
    if ij.size and (ij.min() < 0 or ij.max() >= n_poses):
        raise InputError(f"pair indices must lie in 0..{n_poses - 1}")
    same = np.flatnonzero(ij[:, 0] == ij[:, 1])
    if same.size:
        raise InputError(f"pair {int(same[0])} joins a pose with itself")
    return ij


class PairProblem(MeasuredProblem):
    """Distances between the tool points of pairs of configurations.

    Parameters
    ----------
    robot : Robot
    model : PairDistance
    q : array (n_poses, n_joints), rad
    pairs : array (n_measurements, 2) of pose indices
        Use :func:`robcal.measurements.pair_distance.consecutive_pairs` for a path.
    measured : array (n_measurements,), mm
    free : sequence of str
    blocks, pose_data : optional
        Joint blocks and their per-pose data, as in :class:`~robcal.problems.Problem`.
    """

    model: PairDistance

    def __init__(
        self,
        robot: Robot,
        model: PairDistance,
        q: ArrayLike,
        pairs: ArrayLike,
        measured: ArrayLike,
        free: Sequence[str],
        *,
        blocks: Sequence[JointBlock] = (),
        pose_data: PoseData | None = None,
    ) -> None:
        self.q = robot.check_configurations(q)
        self.measured = np.asarray(measured, dtype=np.float64).reshape(-1)
        self.pairs = _checked_pairs(pairs, self.q.shape[0], self.measured.size)
        self._bind(robot, model, free, blocks, pose_data)

    def split(self, full: ArrayLike) -> tuple[Robot, PairDistance]:
        """The robot and the pair model of a full parameter vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.chain.split(x[:k])[0], self.model.with_vector(x[k:])

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Readings (m,) and their Jacobian (m, n_parameters_total)."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        model = self.model.with_vector(x[k:])
        points, dp = self.chain.points_and_jacobian(x[:k], self.q)
        readings, d_first, d_own = model.jacobians(points, self.pairs)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        J_robot = np.einsum("mc,mcp->mp", d_first, dp[i] - dp[j])
        return readings, np.concatenate([J_robot, d_own], axis=1)

    def predict(self, full: ArrayLike) -> FloatArray:
        """Predicted pair distances (mm) for a full parameter vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.model.with_vector(x[k:]).predict(self.chain.points(x[:k], self.q), self.pairs)

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Residuals of many full vectors (n_sets, n_total) as a function of rows."""
        return _PairsMany(self, full)


class _PairsMany:
    def __init__(self, problem: PairProblem, full: FloatArray) -> None:
        k = problem.chain.n_parameters
        self._p = problem
        self._chains = problem.chain.many(full[:, :k])
        self._offset = full[:, k, None]
        self._gain = 1.0 + full[:, k + 1, None]

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._p
        idx = check_rows(rows, p.n_measurements)
        ij = p.pairs[idx]
        a = self._chains.tool_points(p.q, ij[:, 0])
        b = self._chains.tool_points(p.q, ij[:, 1])
        dist = np.linalg.norm(a - b, axis=2)
        return np.asarray(self._gain * dist + self._offset - p.measured[idx])
