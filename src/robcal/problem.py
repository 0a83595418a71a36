"""A calibration problem: robot, measurement model, data and the parameters to identify.

The full parameter vector is the robot's geometric parameters (:meth:`Robot.parameter_names`)
followed by the measurement model's own (e.g. :meth:`PointDistance.parameter_names`). An
estimator sees only the *free* ones, as an error ``delta`` added to the problem's reference
values ``x_ref``: ``full = x_ref; full[free] += delta``. Residuals are ``predicted - measured``
(mm), one per scalar reading: a model with ``n_outputs`` readings per pose (3 for a position)
gives ``n_outputs`` consecutive rows per pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import ManyRobots, tool_point_jacobian, tool_points
from robcal.measurements.point_distance import DistanceStations, PointDistance
from robcal.measurements.position import Position
from robcal.robot import Robot

FloatArray = NDArray[np.float64]
Model = PointDistance | DistanceStations | Position


def free_index(names: Sequence[str], free: Sequence[str]) -> NDArray[np.intp]:
    """Positions of the ``free`` names among ``names``; unknown or repeated names raise."""
    index = {n: i for i, n in enumerate(names)}
    unknown = [n for n in free if n not in index]
    if unknown:
        raise InputError(f"unknown parameter name(s) {unknown}; known: {', '.join(names)}")
    if len(set(free)) != len(free):
        raise InputError("a parameter is named twice in the free set")
    return np.array([index[n] for n in free], dtype=np.intp)


class FreeParameters:
    """Free-parameter bookkeeping shared by every problem class: names, units, reference values,
    the free subset, and the mapping between free errors and full parameter vectors."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    free: tuple[str, ...]
    free_index: NDArray[np.intp]
    x_ref: FloatArray

    def _bind(self, names: Sequence[str], units: Sequence[str], x_ref: FloatArray) -> None:
        """Set names, units, reference values and the free subset on a frozen dataclass."""
        x = np.array(x_ref, dtype=np.float64)
        x.setflags(write=False)
        object.__setattr__(self, "free", tuple(self.free))
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "units", tuple(units))
        object.__setattr__(self, "free_index", free_index(names, self.free))
        object.__setattr__(self, "x_ref", x)

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    @property
    def free_units(self) -> tuple[str, ...]:
        """Unit of each free parameter."""
        return tuple(self.units[i] for i in self.free_index)

    def full(self, delta: ArrayLike | None = None) -> FloatArray:
        """Full parameter vector for the free-parameter error ``delta`` (zeros if None)."""
        x = self.x_ref.copy()
        if delta is not None:
            d = np.asarray(delta, dtype=np.float64)
            if d.shape != (self.n_free,):
                raise InputError(f"delta has shape {d.shape}, expected ({self.n_free},)")
            x[self.free_index] += d
        return x

    def _full_many(self, deltas: ArrayLike) -> FloatArray:
        D = np.atleast_2d(np.asarray(deltas, dtype=np.float64))
        if D.shape[1] != self.n_free:
            raise InputError(f"deltas have {D.shape[1]} columns, expected {self.n_free}")
        X = np.broadcast_to(self.x_ref, (D.shape[0], self.x_ref.size)).copy()
        X[:, self.free_index] += D
        return X


@dataclass(frozen=True, eq=False)
class Problem(FreeParameters):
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
    """

    robot: Robot
    model: Model
    q: FloatArray
    measured: FloatArray
    free: tuple[str, ...]
    station: NDArray[np.intp] | None = None
    names: tuple[str, ...] = field(init=False)
    units: tuple[str, ...] = field(init=False)
    free_index: NDArray[np.intp] = field(init=False)
    x_ref: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        q = self.robot.check_configurations(self.q)
        measured = np.asarray(self.measured, dtype=np.float64).reshape(-1)
        k = self.model.n_outputs
        if measured.shape[0] != k * q.shape[0]:
            raise InputError(
                f"{q.shape[0]} configurations but {measured.shape[0]} readings "
                f"(expected {k} per configuration)"
            )
        names = tuple(self.robot.parameter_names() + self.model.parameter_names())
        units = tuple(self.robot.parameter_units() + self.model.parameter_units())
        station = (
            np.zeros(q.shape[0], dtype=np.intp)
            if self.station is None
            else np.asarray(self.station, dtype=np.intp).reshape(-1)
        )
        if station.shape[0] != q.shape[0]:
            raise InputError(f"{q.shape[0]} configurations but {station.shape[0]} station indices")
        n_stations = len(self.model.labels) if isinstance(self.model, DistanceStations) else 1
        if station.size and (station.min() < 0 or station.max() >= n_stations):
            raise InputError(f"station indices must lie in 0..{n_stations - 1}")
        object.__setattr__(self, "station", station)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "measured", measured)
        self._bind(names, units, np.concatenate([self.robot.to_vector(), self.model.to_vector()]))

    # --- sizes --------------------------------------------------------------------------------
    @property
    def n_measurements(self) -> int:
        """Number of scalar measurements."""
        return int(self.measured.size)

    @property
    def n_poses(self) -> int:
        """Number of configurations."""
        return int(self.q.shape[0])

    @property
    def pose_of_row(self) -> NDArray[np.intp]:
        """The configuration each scalar reading belongs to, shape (n_measurements,)."""
        return np.repeat(np.arange(self.n_poses), self.model.n_outputs)

    @property
    def characteristic_length(self) -> float:
        """A typical distance of the problem (mm): the RMS measured value, at least 1 mm.

        It turns angle columns (mm per rad) into lengths when deciding whether an effect is
        negligible.
        """
        return float(max(1.0, np.sqrt(np.mean(self.measured**2))))

    def with_free(self, free: Sequence[str]) -> Problem:
        """The same problem with another free set."""
        return Problem(self.robot, self.model, self.q, self.measured, tuple(free), self.station)

    def subset(self, poses: ArrayLike) -> Problem:
        """The same problem restricted to the configurations ``poses`` (and all their readings)."""
        idx = np.asarray(poses)
        assert self.station is not None
        k = self.model.n_outputs
        readings = self.measured.reshape(self.n_poses, k)[idx].reshape(-1)
        return Problem(self.robot, self.model, self.q[idx], readings, self.free, self.station[idx])

    # --- parameter vectors ---------------------------------------------------------------------
    def split(self, full: ArrayLike) -> tuple[Robot, Model]:
        """The robot and measurement model a full parameter vector describes."""
        x = np.asarray(full, dtype=np.float64)
        k = self.robot.n_parameters
        return self.robot.with_vector(x[:k]), self.model.with_vector(x[k:])

    # --- model evaluation -------------------------------------------------------------------------
    def predict(
        self, full: ArrayLike, q: ArrayLike | None = None, station: ArrayLike | None = None
    ) -> FloatArray:
        """Predicted readings (mm) for a full parameter vector.

        At the problem's configurations by default; at other configurations ``q`` measured by
        ``station`` (default station 0) when given.
        """
        robot, model = self.split(full)
        if q is None:
            return model.predict(tool_points(robot, self.q), self.station)
        return model.predict(tool_points(robot, q), station)

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Predicted readings at the problem's poses and their Jacobian for every parameter.

        Returns
        -------
        readings : array of shape (n_measurements,)
        jacobian : array of shape (n_measurements, n_parameters_total)
            Columns in the order of :attr:`names`.
        """
        robot, model = self.split(full)
        points, dp = tool_point_jacobian(robot, self.q)
        readings, d_point, d_own = model.jacobians(points, self.station)
        if model.n_outputs > 1:
            dp = dp[self.pose_of_row]
        J = np.concatenate([np.einsum("nk,nkp->np", d_point, dp), d_own], axis=1)
        return readings, J

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """``predicted - measured`` (mm), shape (n_measurements,)."""
        return self.predict(self.full(delta)) - self.measured

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals` with respect to the free parameters, (n_meas, n_free)."""
        _, J = self.predict_with_jacobian(self.full(delta))
        return J[:, self.free_index]

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`residuals` and :meth:`jacobian` from one kinematics pass."""
        pred, J = self.predict_with_jacobian(self.full(delta))
        return pred - self.measured, J[:, self.free_index]

    def residuals_many(self, deltas: ArrayLike) -> ResidualsMany:
        """A function of measurement rows giving the residuals of many ``deltas`` at once.

        Parameters
        ----------
        deltas : array of shape (n_sets, n_free)
            Free-parameter errors, e.g. particles.

        Returns
        -------
        ResidualsMany
            Call it with an index array of measurements to get ``predicted - measured`` (mm),
            shape (n_sets, n_rows). The kinematics of every set is prepared once.
        """
        return ResidualsMany(self, self._full_many(deltas))


class ResidualsMany:
    """Residuals of many full parameter vectors of one :class:`Problem` (see
    :meth:`Problem.residuals_many`)."""

    def __init__(self, problem: Problem, full: FloatArray) -> None:
        k = problem.robot.n_parameters
        self._problem = problem
        self._robots = ManyRobots(full[:, :k], problem.robot.n_joints)
        self._own = np.ascontiguousarray(full[:, k:])

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._problem
        assert p.station is not None
        idx = np.arange(p.n_measurements) if rows is None else np.atleast_1d(np.asarray(rows))
        k = p.model.n_outputs
        poses = idx // k
        points = self._robots.tool_points(p.q[poses])
        predicted = p.model.predict_many(points, self._own, p.station[poses])
        if k > 1:  # every output of each pose was predicted: keep the asked-for one
            predicted = predicted.reshape(predicted.shape[0], idx.size, k)
            predicted = predicted[:, np.arange(idx.size), idx % k]
        return np.asarray(predicted - p.measured[idx])
