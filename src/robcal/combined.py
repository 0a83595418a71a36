"""Pair distances, and several measurement sets in one calibration problem.

:class:`PairProblem` is the ballbar / ISO 9283 counterpart of :class:`~robcal.problem.Problem`:
each reading involves two configurations. :class:`CombinedProblem` stacks any number of such
problems (distances to anchors, tracker positions, pair distances) that share one robot, each
weighted by its standard deviation: its residuals are ``(predicted - measured) / sigma`` and hence
dimensionless. Both offer the interface the estimators and the identifiability analysis use
(``free``, ``free_units``, ``full``, ``residuals``, ``jacobian``, ``residuals_and_jacobian``,
``residuals_many``, ``with_free``), so every estimator runs on them unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import ManyRobots, tool_point_jacobian, tool_points
from robcal.measurements.pair_distance import PairDistance
from robcal.problem import FreeParameters, Problem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PairProblem(FreeParameters):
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
    """

    robot: Robot
    model: PairDistance
    q: FloatArray
    pairs: NDArray[np.intp]
    measured: FloatArray
    free: tuple[str, ...]
    names: tuple[str, ...] = field(init=False)
    units: tuple[str, ...] = field(init=False)
    free_index: NDArray[np.intp] = field(init=False)
    x_ref: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        q = self.robot.check_configurations(self.q)
        pairs = np.asarray(self.pairs, dtype=np.intp).reshape(-1, 2)
        measured = np.asarray(self.measured, dtype=np.float64).reshape(-1)
        if measured.size != pairs.shape[0]:
            raise InputError(f"{pairs.shape[0]} pairs but {measured.size} measured distances")
        if pairs.size and (pairs.min() < 0 or pairs.max() >= q.shape[0]):
            raise InputError(f"pair indices must lie in 0..{q.shape[0] - 1}")
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise InputError(f"pair {int(np.flatnonzero(pairs[:, 0] == pairs[:, 1])[0])} "
                             "joins a pose with itself")  # fmt: skip
        names = tuple(self.robot.parameter_names() + self.model.parameter_names())
        units = tuple(self.robot.parameter_units() + self.model.parameter_units())
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "measured", measured)
        self._bind(names, units, np.concatenate([self.robot.to_vector(), self.model.to_vector()]))

    @property
    def n_measurements(self) -> int:
        """Number of pair distances."""
        return int(self.measured.size)

    @property
    def characteristic_length(self) -> float:
        """The RMS measured distance (mm), at least 1 mm."""
        return float(max(1.0, np.sqrt(np.mean(self.measured**2))))

    def with_free(self, free: Sequence[str]) -> PairProblem:
        """The same problem with another free set."""
        return PairProblem(self.robot, self.model, self.q, self.pairs, self.measured, tuple(free))

    def split(self, full: ArrayLike) -> tuple[Robot, PairDistance]:
        """The robot and the pair model of a full parameter vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.robot.n_parameters
        return self.robot.with_vector(x[:k]), self.model.with_vector(x[k:])

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Readings (m,) and their Jacobian (m, n_parameters_total)."""
        robot, model = self.split(full)
        points, dp = tool_point_jacobian(robot, self.q)
        readings, d_first, d_own = model.jacobians(points, self.pairs)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        J_robot = np.einsum("mc,mcp->mp", d_first, dp[i] - dp[j])
        return readings, np.concatenate([J_robot, d_own], axis=1)

    def predict(self, full: ArrayLike) -> FloatArray:
        """Predicted pair distances (mm) for a full parameter vector."""
        robot, model = self.split(full)
        return model.predict(tool_points(robot, self.q), self.pairs)

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """``predicted - measured`` (mm)."""
        return self.predict(self.full(delta)) - self.measured

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals` for the free parameters."""
        return self.predict_with_jacobian(self.full(delta))[1][:, self.free_index]

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`residuals` and :meth:`jacobian` from one kinematics pass."""
        pred, J = self.predict_with_jacobian(self.full(delta))
        return pred - self.measured, J[:, self.free_index]

    def residuals_many(self, deltas: ArrayLike) -> _PairsMany:
        """Residuals of many ``deltas`` (n_sets, n_free), as a function of measurement rows."""
        return _PairsMany(self, self._full_many(deltas))

    def residuals_many_full(self, full: FloatArray) -> _PairsMany:
        """As :meth:`residuals_many`, from full parameter vectors (n_sets, n_total)."""
        return _PairsMany(self, full)


class _PairsMany:
    def __init__(self, problem: PairProblem, full: FloatArray) -> None:
        k = problem.robot.n_parameters
        self._p = problem
        self._robots = ManyRobots(full[:, :k], problem.robot.n_joints)
        self._offset = full[:, k, None]
        self._gain = 1.0 + full[:, k + 1, None]

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._p
        idx = np.arange(p.n_measurements) if rows is None else np.atleast_1d(np.asarray(rows))
        ij = p.pairs[idx]
        a = self._robots.tool_points(p.q[ij[:, 0]])
        b = self._robots.tool_points(p.q[ij[:, 1]])
        dist = np.linalg.norm(a - b, axis=2)
        return np.asarray(self._gain * dist + self._offset - p.measured[idx])


Part = Problem | PairProblem


@dataclass(frozen=True, eq=False)
class CombinedProblem(FreeParameters):
    """Several measurement sets of one robot, each weighted by its standard deviation.

    Parameters
    ----------
    parts : sequence of Problem or PairProblem
        They must share the robot (the first one's is used) and have distinct instrument
        parameter names (e.g. use :class:`~robcal.measurements.DistanceStations` for several
        anchors rather than several single-anchor parts).
    sigmas : sequence of float
        Standard deviation of each part's readings (mm); residuals are divided by it.
    free : sequence of str
        Free parameters, from the robot's and every part's instrument names.
    """

    parts: tuple[Part, ...]
    sigmas: tuple[float, ...]
    free: tuple[str, ...]
    names: tuple[str, ...] = field(init=False)
    units: tuple[str, ...] = field(init=False)
    free_index: NDArray[np.intp] = field(init=False)
    x_ref: FloatArray = field(init=False)
    _maps: tuple[NDArray[np.intp], ...] = field(init=False)
    _rows: NDArray[np.intp] = field(init=False)

    def __post_init__(self) -> None:
        if not self.parts or len(self.parts) != len(self.sigmas):
            raise InputError("give one sigma per part, and at least one part")
        if any(s <= 0 for s in self.sigmas):
            raise InputError(f"every sigma must be positive (mm), got {list(self.sigmas)}")
        robot = self.parts[0].robot
        k = robot.n_parameters
        names = list(robot.parameter_names())
        units = list(robot.parameter_units())
        x_ref = [robot.to_vector()]
        maps = []
        for part in self.parts:
            if not np.array_equal(part.robot.to_vector(), robot.to_vector()):
                raise InputError("every part must start from the same robot")
            own = list(part.names[k:])
            clash = [n for n in own if n in names]
            if clash:
                raise InputError(
                    f"two parts both have parameters {clash}; give each instrument its own "
                    "names (e.g. one DistanceStations for several anchors)"
                )
            maps.append(np.concatenate([np.arange(k), len(names) + np.arange(len(own))]))
            names += own
            units += list(part.units[k:])
            x_ref.append(part.x_ref[k:])
        full = np.concatenate(x_ref)
        object.__setattr__(self, "parts", tuple(self.parts))
        object.__setattr__(self, "sigmas", tuple(float(s) for s in self.sigmas))
        self._bind(names, units, full)
        object.__setattr__(self, "_maps", tuple(maps))
        starts = np.cumsum([0] + [p.n_measurements for p in self.parts])
        object.__setattr__(self, "_rows", starts.astype(np.intp))

    @property
    def robot(self) -> Robot:
        """The shared reference robot."""
        return self.parts[0].robot

    @property
    def noise_variance(self) -> float:
        """Variance of one weighted residual: 1, the readings being divided by their sigma."""
        return 1.0

    @property
    def n_measurements(self) -> int:
        """Readings of every part."""
        return int(self._rows[-1])

    @property
    def characteristic_length(self) -> float:
        """The largest of the parts' characteristic lengths (mm)."""
        return max(p.characteristic_length for p in self.parts)

    def with_free(self, free: Sequence[str]) -> CombinedProblem:
        """The same problem with another free set."""
        return CombinedProblem(self.parts, self.sigmas, tuple(free))

    def split_part(self, full: ArrayLike, k: int) -> FloatArray:
        """Part ``k``'s own full parameter vector taken from a combined one."""
        return np.asarray(np.asarray(full, dtype=np.float64)[self._maps[k]])

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Weighted residuals (dimensionless) and their Jacobian for the free parameters."""
        x = self.full(delta)
        res, jac = [], []
        for k, (part, sigma) in enumerate(zip(self.parts, self.sigmas, strict=True)):
            pred, Jp = part.predict_with_jacobian(x[self._maps[k]])
            J = np.zeros((part.n_measurements, x.size))
            J[:, self._maps[k]] = Jp
            res.append((pred - part.measured) / sigma)
            jac.append(J[:, self.free_index] / sigma)
        return np.concatenate(res), np.vstack(jac)

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """Weighted residuals ``(predicted - measured) / sigma``."""
        x = self.full(delta)
        return np.concatenate([
            (part.predict(x[m]) - part.measured) / sigma
            for part, m, sigma in zip(self.parts, self._maps, self.sigmas, strict=True)
        ])  # fmt: skip

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals` for the free parameters."""
        return self.residuals_and_jacobian(delta)[1]

    def residuals_many(self, deltas: ArrayLike) -> _CombinedMany:
        """Weighted residuals of many ``deltas``, as a function of measurement rows."""
        return _CombinedMany(self, self._full_many(deltas))


class _CombinedMany:
    def __init__(self, problem: CombinedProblem, full: FloatArray) -> None:
        self._p = problem
        self._parts = [
            (part.residuals_many_full(full[:, m]) if isinstance(part, PairProblem)
             else _problem_many(part, full[:, m]))
            for part, m in zip(problem.parts, problem._maps, strict=True)
        ]  # fmt: skip

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        p = self._p
        idx = np.arange(p.n_measurements) if rows is None else np.atleast_1d(np.asarray(rows))
        part_of = np.searchsorted(p._rows, idx, side="right") - 1
        out = np.empty((self._parts[0](np.array([0])).shape[0], idx.size))
        for k in np.unique(part_of):
            sel = np.flatnonzero(part_of == k)
            out[:, sel] = self._parts[k](idx[sel] - p._rows[k]) / p.sigmas[k]
        return out


def _problem_many(part: Problem, full: FloatArray):  # type: ignore[no-untyped-def]
    from robcal.problem import ResidualsMany

    return ResidualsMany(part, full)


POSE_NAMES = ("inst.x", "inst.y", "inst.z", "inst.rx", "inst.ry", "inst.rz",
              "probe.rx", "probe.ry", "probe.rz")  # fmt: skip
POSE_UNITS = ("mm", "mm", "mm", "rad", "rad", "rad", "rad", "rad", "rad")


def _hat(v: FloatArray) -> FloatArray:
    """Skew matrices of vectors (..., 3) -> (..., 3, 3)."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_log(R: FloatArray) -> FloatArray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3), angles below pi."""
    from scipy.spatial.transform import Rotation

    flat = np.asarray(R).reshape(-1, 3, 3)
    return np.asarray(Rotation.from_matrix(flat).as_rotvec().reshape(*np.shape(R)[:-2], 3))


def _left_jacobian_inverse(e: FloatArray) -> FloatArray:
    """``J_l(e)^-1`` (..., 3, 3): how ``log(exp(u x) exp(e x))`` moves with small ``u``."""
    theta = np.linalg.norm(e, axis=-1)[..., None, None]
    E = _hat(e)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0,
        1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(np.where(small, 1.0, safe))),
    )
    return np.asarray(np.eye(3) - 0.5 * E + coef * (E @ E))


@dataclass(frozen=True, eq=False)
class PoseProblem(FreeParameters):
    """Full poses from a 6D probe on a laser tracker: position and orientation, each weighted.

    The instrument reads ``p = R_inst p_tool + t_inst`` and ``R = R_inst R_flange R_probe``, where
    ``R_probe`` (``probe.rx/ry/rz``, rad) is the probe's orientation on the flange. Residuals per
    pose: the position error over ``sigma_mm`` (3 rows), then the rotation
    ``log(R_measured^T R_predicted)`` over ``sigma_rad`` (3 rows): dimensionless, so the filters
    take ``R = 1`` (:attr:`noise_variance`).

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
    """

    robot: Robot
    inst: FloatArray
    q: FloatArray
    positions: FloatArray
    rotations: FloatArray
    sigma_mm: float
    sigma_rad: float
    free: tuple[str, ...]
    names: tuple[str, ...] = field(init=False)
    units: tuple[str, ...] = field(init=False)
    free_index: NDArray[np.intp] = field(init=False)
    x_ref: FloatArray = field(init=False)
    noise_variance = 1.0

    def __post_init__(self) -> None:
        q = self.robot.check_configurations(self.q)
        n = q.shape[0]
        pos = np.asarray(self.positions, dtype=np.float64).reshape(n, 3)
        rot = np.asarray(self.rotations, dtype=np.float64).reshape(n, 3, 3)
        if self.sigma_mm <= 0 or self.sigma_rad <= 0:
            raise InputError("sigma_mm and sigma_rad must be positive")
        names = tuple(self.robot.parameter_names()) + POSE_NAMES
        units = tuple(self.robot.parameter_units()) + POSE_UNITS
        inst = np.asarray(self.inst, dtype=np.float64).reshape(9)
        for key, value in (("q", q), ("positions", pos), ("rotations", rot), ("inst", inst)):
            object.__setattr__(self, key, value)
        self._bind(names, units, np.concatenate([self.robot.to_vector(), inst]))

    @property
    def n_measurements(self) -> int:
        """Six weighted rows per pose."""
        return 6 * int(self.q.shape[0])

    @property
    def characteristic_length(self) -> float:
        """A thousand: the rows are dimensionless, of order one per sigma."""
        return 1000.0

    def with_free(self, free: Sequence[str]) -> PoseProblem:
        """The same problem with another free set."""
        return PoseProblem(self.robot, self.inst, self.q, self.positions, self.rotations,
                           self.sigma_mm, self.sigma_rad, tuple(free))  # fmt: skip

    def split(self, full: ArrayLike) -> tuple[Robot, FloatArray]:
        """The robot and the nine instrument/probe parameters of a full vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.robot.n_parameters
        return self.robot.with_vector(x[:k]), x[k:]

    def _evaluate(self, full: ArrayLike, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        from robcal.kinematics import rpy_matrix, tool_pose_jacobian
        from robcal.measurements.position import _rotation_derivatives

        robot, own = self.split(full)
        p, Rwf, Jp, Ja = tool_pose_jacobian(robot, self.q)
        R_inst = rpy_matrix(*own[3:6])
        R_probe = rpy_matrix(*own[6:9])
        pos = p @ R_inst.T + own[:3]
        R_pred = R_inst @ Rwf @ R_probe
        E = np.swapaxes(self.rotations, 1, 2) @ R_pred
        e = rotation_log(E)
        n = p.shape[0]
        res = np.concatenate([(pos - self.positions) / self.sigma_mm, e / self.sigma_rad], axis=1)
        if not jac:
            return res.reshape(-1), None
        k = robot.n_parameters
        J = np.zeros((n, 6, k + 9))
        J[:, 0:3, :k] = np.einsum("ij,njp->nip", R_inst, Jp) / self.sigma_mm
        J[:, 0:3, k : k + 3] = np.eye(3) / self.sigma_mm
        dR = _rotation_derivatives(*own[3:6])
        for c in range(3):
            J[:, 0:3, k + 3 + c] = p @ dR[c].T / self.sigma_mm
        # Rotation rows: each parameter turns R_pred on the left by v; the residual moves by
        # J_l(e)^-1 R_meas^T v.
        Jl = _left_jacobian_inverse(e)
        M = Jl @ np.swapaxes(self.rotations, 1, 2)  # (n, 3, 3)
        V_robot = np.einsum("ij,njp->nip", R_inst, Ja)
        J[:, 3:6, :k] = np.einsum("nij,njp->nip", M, V_robot) / self.sigma_rad
        cz, sz = np.cos(own[5]), np.sin(own[5])
        Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
        Rzy = rpy_matrix(0.0, own[4], own[5])
        inst_axes = [Rzy[:, 0], Rz[:, 1], np.array([0.0, 0.0, 1.0])]  # rx, ry, rz
        for c, v in enumerate(inst_axes):
            J[:, 3:6, k + 3 + c] = (M @ v) / self.sigma_rad
        pz, psz = np.cos(own[8]), np.sin(own[8])
        Pz = np.array([[pz, -psz, 0.0], [psz, pz, 0.0], [0.0, 0.0, 1.0]])
        Pzy = rpy_matrix(0.0, own[7], own[8])
        probe_axes = [Pzy[:, 0], Pz[:, 1], np.array([0.0, 0.0, 1.0])]
        RW = R_inst @ Rwf  # (n, 3, 3)
        for c, v in enumerate(probe_axes):
            J[:, 3:6, k + 6 + c] = np.einsum("nij,nj->ni", M, RW @ v) / self.sigma_rad
        return res.reshape(-1), J.reshape(6 * n, k + 9)

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """Weighted residuals, six per pose (position over sigma_mm, rotation over sigma_rad)."""
        return self._evaluate(self.full(delta), jac=False)[0]

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`residuals` and their Jacobian for the free parameters."""
        r, J = self._evaluate(self.full(delta), jac=True)
        assert J is not None
        return r, J[:, self.free_index]

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals` for the free parameters."""
        return self.residuals_and_jacobian(delta)[1]

    def residuals_many(self, deltas: ArrayLike) -> _PosesMany:
        """Residuals of many ``deltas``, as a function of rows (one set at a time)."""
        return _PosesMany(self, self._full_many(deltas))


class _PosesMany:
    """Particles on full poses: evaluated set by set (the kinematics of rotations are not batched
    over parameter sets), so the nonlinear RPF is slow here; the linearized one is not."""

    def __init__(self, problem: PoseProblem, full: FloatArray) -> None:
        self._p = problem
        self._full = full

    def __call__(self, rows: ArrayLike | None = None) -> FloatArray:
        idx = np.arange(self._p.n_measurements) if rows is None else np.atleast_1d(rows)
        return np.stack([self._p._evaluate(x, jac=False)[0][idx] for x in self._full])
