"""Readings of one instrument at a set of configurations: draw-wire distances, tracker points.

The full parameter vector is the robot's geometric parameters (:meth:`Robot.parameters`)
followed by the measurement model's own (e.g. :meth:`PointDistance.parameters`). Residuals are
``predicted - measured`` (mm), one per scalar reading: a model with ``n_outputs`` readings per
pose (3 for a position) gives ``n_outputs`` consecutive rows per pose.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.measurements.point_distance import DistanceStations, PointDistance
from robcal.measurements.position import Position
from robcal.measurements.segmented import SegmentedDistance, SegmentedPosition
from robcal.problems.base import MeasuredProblem, check_rows
from robcal.problems.chain import JointBlock, PoseData
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]
Model = PointDistance | DistanceStations | Position | SegmentedDistance | SegmentedPosition


def _stations(station: ArrayLike | None, n_poses: int, model: Model) -> NDArray[np.intp]:
    out = (
        np.zeros(n_poses, dtype=np.intp)
        if station is None
        else np.asarray(station, dtype=np.intp).reshape(-1)
    )
    if out.shape[0] != n_poses:
        raise InputError(f"{n_poses} configurations but {out.shape[0]} station indices")
    n_stations = len(model.labels) if not isinstance(model, PointDistance | Position) else 1
    if out.size and (out.min() < 0 or out.max() >= n_stations):
        raise InputError(f"station indices must lie in 0..{n_stations - 1}")
    return out


class ReadingsProblem(MeasuredProblem):
    """Readings of one instrument at a set of configurations.

    Parameters
    ----------
    robot : Robot
        The reference (usually nominal) robot; estimates are errors from it.
    model : PointDistance, DistanceStations or Position
        The reference measurement model (anchor guesses, sensor offsets and scales, or the
        instrument-from-world transform).
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    measured : array of shape (n_poses,) or (n_poses, n_outputs)
        The readings (mm); stored flat, pose by pose.
    free : sequence of str
        Names of the parameters to identify.
    station : array of shape (n_poses,), optional
        Index of the station that took each measurement (default all 0).
    blocks : sequence of JointBlock, optional
        Parameter blocks that bend the joints (see :mod:`robcal.problems.chain`).
    pose_data : mapping of str to array, optional
        Per-pose quantities those blocks need (one row per configuration).
    """

    model: Model

    def __init__(
        self,
        robot: Robot,
        model: Model,
        q: ArrayLike,
        measured: ArrayLike,
        free: Sequence[str],
        station: ArrayLike | None = None,
        *,
        blocks: Sequence[JointBlock] = (),
        pose_data: PoseData | None = None,
    ) -> None:
        qa = robot.check_configurations(q)
        readings = np.asarray(measured, dtype=np.float64).reshape(-1)
        k = model.n_outputs
        if readings.shape[0] != k * qa.shape[0]:
            raise InputError(
                f"{qa.shape[0]} configurations but {readings.shape[0]} readings "
                f"(expected {k} per configuration)"
            )
        self.q = qa
        self.measured = readings
        self.station = _stations(station, qa.shape[0], model)
        self._bind(robot, model, free, blocks, pose_data)

    # --- sizes --------------------------------------------------------------------------------
    @property
    def n_poses(self) -> int:
        """Number of configurations."""
        return int(self.q.shape[0])

    @property
    def pose_of_row(self) -> NDArray[np.intp]:
        """The configuration each scalar reading belongs to, shape (n_measurements,)."""
        return np.repeat(np.arange(self.n_poses), self.model.n_outputs)

    def subset(self, poses: ArrayLike) -> ReadingsProblem:
        """The same problem restricted to the configurations ``poses`` (and all their readings)."""
        idx = np.asarray(poses)
        k = self.model.n_outputs
        readings = self.measured.reshape(self.n_poses, k)[idx].reshape(-1)
        data = self.chain.with_poses(idx).pose_data
        return ReadingsProblem(self.robot, self.model, self.q[idx], readings, self.free,
                               self.station[idx], blocks=self.chain.blocks,
                               pose_data=data)  # fmt: skip

    # --- parameter vectors ---------------------------------------------------------------------
    def split(self, full: ArrayLike) -> tuple[Robot, Model]:
        """The robot and measurement model a full parameter vector describes."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.chain.split(x[:k])[0], self.model.with_vector(x[k:])

    # --- model evaluation -------------------------------------------------------------------------
    def predict(
        self,
        full: ArrayLike,
        q: ArrayLike | None = None,
        station: ArrayLike | None = None,
        pose_data: PoseData | None = None,
    ) -> FloatArray:
        """Predicted readings (mm) for a full parameter vector.

        At the problem's configurations by default; at other configurations ``q`` measured by
        ``station`` (default station 0), with their ``pose_data``, when given.
        """
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        model = self.model.with_vector(x[k:])
        if q is None:
            return model.predict(self.chain.points(x[:k], self.q), self.station)
        qa = self.robot.check_configurations(q)
        return model.predict(self.chain.points(x[:k], qa, pose_data or {}), station)

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Predicted readings at the problem's poses and their Jacobian for every parameter.

        Returns
        -------
        readings : array of shape (n_measurements,)
        jacobian : array of shape (n_measurements, n_parameters_total)
            Columns in the order of :attr:`names`.
        """
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        model = self.model.with_vector(x[k:])
        points, dp = self.chain.points_and_jacobian(x[:k], self.q)
        readings, d_point, d_own = model.jacobians(points, self.station)
        k = model.n_outputs
        if k > 1:  # each pose's k readings from its one point: (n, k, 3) @ (n, 3, p)
            chain = np.matmul(d_point.reshape(-1, k, 3), dp).reshape(readings.size, -1)
        else:
            chain = np.einsum("nk,nkp->np", d_point, dp)
        J = np.concatenate([chain, d_own], axis=1)
        return readings, J

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Residuals of many full vectors (n_sets, n_total) as a function of rows."""
        return ResidualsMany(self, full)


class ResidualsMany:
    """Residuals of many full parameter vectors of one :class:`ReadingsProblem` (see
    :meth:`ReadingsProblem.residuals_many`)."""

    def __init__(self, problem: ReadingsProblem, full: FloatArray) -> None:
        k = problem.chain.n_parameters
        self._problem = problem
        self._chains = problem.chain.many(full[:, :k])
        self._own = np.ascontiguousarray(full[:, k:])

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._problem
        idx = check_rows(rows, p.n_measurements)
        k = p.model.n_outputs
        poses = idx // k
        points = self._chains.tool_points(p.q, poses)
        predicted = p.model.predict_many(points, self._own, p.station[poses])
        if k > 1:  # every output of each pose was predicted: keep the asked-for one
            predicted = predicted.reshape(predicted.shape[0], idx.size, k)
            predicted = predicted[:, np.arange(idx.size), idx % k]
        return np.asarray(predicted - p.measured[idx])


#: The name this class had before issue 21 (it is the problem of n readings per pose).
Problem = ReadingsProblem
