"""A calibration problem: robot, measurement model, data and the parameters to identify.

The full parameter vector is the robot's geometric parameters (:meth:`Robot.parameter_names`)
followed by the measurement model's own (:meth:`PointDistance.parameter_names`). An estimator sees
only the *free* ones, as an error ``delta`` added to the problem's reference values ``x_ref``:
``full = x_ref; full[free] += delta``. Residuals are ``predicted - measured`` (mm).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import ManyRobots, tool_point_jacobian, tool_points
from robcal.measurements.point_distance import PointDistance
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Problem:
    """Distances from the tool point to an anchor at a set of configurations.

    Parameters
    ----------
    robot : Robot
        The reference (usually nominal) robot; estimates are errors from it.
    model : PointDistance
        The reference measurement model (anchor guess, sensor offset and scale).
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    measured : array of shape (n_poses,)
        Measured distances (mm).
    free : sequence of str
        Names of the parameters to identify.
    """

    robot: Robot
    model: PointDistance
    q: FloatArray
    measured: FloatArray
    free: tuple[str, ...]
    names: tuple[str, ...] = field(init=False)
    units: tuple[str, ...] = field(init=False)
    free_index: NDArray[np.intp] = field(init=False)
    x_ref: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        q = self.robot.check_configurations(self.q)
        measured = np.asarray(self.measured, dtype=np.float64).reshape(-1)
        if measured.shape[0] != q.shape[0]:
            raise InputError(f"{q.shape[0]} configurations but {measured.shape[0]} measurements")
        names = tuple(self.robot.parameter_names() + self.model.parameter_names())
        units = tuple(self.robot.parameter_units() + self.model.parameter_units())
        index = {n: i for i, n in enumerate(names)}
        unknown = [n for n in self.free if n not in index]
        if unknown:
            raise InputError(f"unknown parameter name(s) {unknown}; known: {', '.join(names)}")
        if len(set(self.free)) != len(self.free):
            raise InputError("a parameter is named twice in the free set")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "measured", measured)
        object.__setattr__(self, "free", tuple(self.free))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "units", units)
        object.__setattr__(
            self, "free_index", np.array([index[n] for n in self.free], dtype=np.intp)
        )
        x_ref = np.concatenate([self.robot.to_vector(), self.model.to_vector()])
        x_ref.setflags(write=False)
        object.__setattr__(self, "x_ref", x_ref)

    # --- sizes --------------------------------------------------------------------------------
    @property
    def n_measurements(self) -> int:
        """Number of scalar measurements."""
        return int(self.measured.size)

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    @property
    def free_units(self) -> tuple[str, ...]:
        """Unit of each free parameter."""
        return tuple(self.units[i] for i in self.free_index)

    @property
    def characteristic_length(self) -> float:
        """A typical distance of the problem (mm): the RMS measured value, at least 1 mm.

        It turns angle columns (mm per rad) into lengths when deciding whether an effect is
        negligible.
        """
        return float(max(1.0, np.sqrt(np.mean(self.measured**2))))

    def with_free(self, free: Sequence[str]) -> Problem:
        """The same problem with another free set."""
        return Problem(self.robot, self.model, self.q, self.measured, tuple(free))

    def subset(self, rows: ArrayLike) -> Problem:
        """The same problem restricted to the measurements ``rows``."""
        idx = np.asarray(rows)
        return Problem(self.robot, self.model, self.q[idx], self.measured[idx], self.free)

    # --- parameter vectors ---------------------------------------------------------------------
    def full(self, delta: ArrayLike | None = None) -> FloatArray:
        """Full parameter vector for the free-parameter error ``delta`` (zeros if None)."""
        x = self.x_ref.copy()
        if delta is not None:
            d = np.asarray(delta, dtype=np.float64)
            if d.shape != (self.n_free,):
                raise InputError(f"delta has shape {d.shape}, expected ({self.n_free},)")
            x[self.free_index] += d
        return x

    def split(self, full: ArrayLike) -> tuple[Robot, PointDistance]:
        """The robot and measurement model a full parameter vector describes."""
        x = np.asarray(full, dtype=np.float64)
        k = self.robot.n_parameters
        return self.robot.with_vector(x[:k]), PointDistance.from_vector(x[k:])

    # --- model evaluation -------------------------------------------------------------------------
    def predict(self, full: ArrayLike, q: ArrayLike | None = None) -> FloatArray:
        """Predicted readings (mm) at ``q`` (default: the problem's) for a full parameter vector."""
        robot, model = self.split(full)
        return model.predict(tool_points(robot, self.q if q is None else q))

    def predict_with_jacobian(
        self, full: ArrayLike, q: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Predicted readings and their Jacobian with respect to every parameter.

        Returns
        -------
        readings : array of shape (n_poses,)
        jacobian : array of shape (n_poses, n_parameters_total)
            Columns in the order of :attr:`names`.
        """
        robot, model = self.split(full)
        points, dp = tool_point_jacobian(robot, self.q if q is None else q)
        readings, d_point, d_own = model.jacobians(points)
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
        D = np.atleast_2d(np.asarray(deltas, dtype=np.float64))
        if D.shape[1] != self.n_free:
            raise InputError(f"deltas have {D.shape[1]} columns, expected {self.n_free}")
        X = np.broadcast_to(self.x_ref, (D.shape[0], self.x_ref.size)).copy()
        X[:, self.free_index] += D
        return ResidualsMany(self, X)


class ResidualsMany:
    """Residuals of many full parameter vectors of one :class:`Problem` (see
    :meth:`Problem.residuals_many`)."""

    def __init__(self, problem: Problem, full: FloatArray) -> None:
        k = problem.robot.n_parameters
        self._problem = problem
        self._robots = ManyRobots(full[:, :k], problem.robot.n_joints)
        self._anchor = np.ascontiguousarray(full[:, None, k : k + 3])
        self._offset = full[:, k + 3, None]
        self._gain = 1.0 + full[:, k + 4, None]

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._problem
        idx = np.arange(p.n_measurements) if rows is None else np.atleast_1d(np.asarray(rows))
        diff = self._robots.tool_points(p.q[idx]) - self._anchor
        dist = np.sqrt(np.einsum("spc,spc->sp", diff, diff))
        return np.asarray(self._gain * dist + self._offset - p.measured[idx])
