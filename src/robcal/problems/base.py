"""What every problem class shares: free-parameter bookkeeping, weighting, and the estimator API.

A problem class supplies its :class:`~robcal.parameters.ParameterSpace` (``self.space``), the
unweighted residuals and Jacobian of a full parameter vector (:meth:`ProblemBase.raw_residuals`),
their batched form for particles (:meth:`ProblemBase.raw_residuals_many`), and each reading's
stated sigma. This base class turns those into the members estimators call: residuals and
Jacobians of the free errors, weighted by sigma when ``weighted`` is set, and ``with_free``.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.parameters import ParameterSpace, SpaceView, parse_tolerances, with_tolerances
from robcal.problems.chain import Chain, JointBlock, PoseData
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


class ProblemBase(SpaceView):
    """Shared members of every calibration problem (see :mod:`robcal.problems.protocols`).

    Subclasses set ``space``, ``robot``, ``instrument``, ``frame_note`` and ``weighted`` and
    implement :meth:`raw_residuals`, :meth:`raw_residuals_many`, :attr:`n_measurements`,
    :attr:`reading_sigma`, :attr:`characteristic_length` and :meth:`split`.
    """

    robot: Robot
    chain: Chain
    instrument: str
    frame_note: str
    #: Residuals divided by each reading's sigma (dimensionless) rather than in mm.
    weighted: bool = False

    # --- to be provided -----------------------------------------------------------------------
    @property
    def n_measurements(self) -> int:
        """Number of scalar readings."""
        raise NotImplementedError

    @property
    def reading_sigma(self) -> FloatArray:
        """Stated standard deviation of each reading, in its own unit, (n_measurements,)."""
        raise NotImplementedError

    @property
    def characteristic_length(self) -> float:
        """A typical distance of the problem (mm)."""
        raise NotImplementedError

    def split(self, full: ArrayLike) -> tuple[Robot, Any]:
        """The robot and the instrument parameters a full vector describes."""
        raise NotImplementedError

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """Unweighted ``predicted - measured`` (n_measurements,) and, with ``jac``, its
        Jacobian for every parameter (n_measurements, n_total)."""
        raise NotImplementedError

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Unweighted residuals of many full vectors (n_sets, n_total), as a function of rows."""
        raise NotImplementedError

    # --- shared -------------------------------------------------------------------------------
    @property
    def noise_variance(self) -> float:
        """Variance of one residual as :meth:`residuals` returns it: 1 when weighted, else the
        mean stated variance of a reading (the paper's R = 1e-4 mm^2 by default)."""
        if self.weighted:
            return 1.0
        sigma = self.reading_sigma
        if sigma.size and np.all(sigma == sigma[0]):
            return float(sigma[0]) ** 2  # exactly the stated variance, not a mean's round-off
        return float(np.mean(sigma**2))

    def _weights(self) -> FloatArray | None:
        return 1.0 / self.reading_sigma if self.weighted else None

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """``predicted - measured`` (mm; over sigma when weighted), shape (n_measurements,)."""
        r, _ = self.raw_residuals(self.full(delta), False)
        w = self._weights()
        return r if w is None else r * w

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`residuals` and their Jacobian for the free parameters, one model pass."""
        r, J = self.raw_residuals(self.full(delta), True)
        assert J is not None
        Jf = J[:, self.free_index]
        w = self._weights()
        if w is None:
            return r, Jf
        return r * w, Jf * w[:, None]

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals` for the free parameters, (n_measurements, n_free)."""
        return self.residuals_and_jacobian(delta)[1]

    def residuals_many(self, deltas: ArrayLike) -> ResidualsOfRows:
        """Residuals of many free-parameter errors (n_sets, n_free), as a function of rows.

        The returned function takes an index array of measurement rows (all rows if None) and
        gives ``(n_sets, n_rows)``; the kinematics of every set is prepared once.
        """
        raw = self.raw_residuals_many(self.space.full_many(deltas))
        w = self._weights()
        if w is None:
            return raw
        weights = w

        def weighted(rows: ArrayLike | None = None) -> FloatArray:
            idx = np.arange(self.n_measurements) if rows is None else np.atleast_1d(rows)
            return raw(idx) * weights[idx]

        return weighted

    def with_free(self, free: Sequence[str]) -> Any:
        """The same problem with another free set (names checked against the records)."""
        new = copy.copy(self)
        new.space = self.space.with_free(tuple(free))
        return new

    def with_tolerances(self, text: str) -> Any:
        """The same problem with ``--tolerance`` text applied over its records' tolerances
        (:func:`robcal.parameters.parse_tolerances`: keys are parameter names, blocks or kinds
        of this problem, values in mm, deg or 1, ``free`` removes one); ``""`` changes nothing.

        Raises
        ------
        InputError
            An entry that is not ``key=value``, a key this problem has no parameter for, or a
            value that is not a positive number.
        """
        if not text:
            return self
        records = self.space.records
        new = copy.copy(self)
        stated = parse_tolerances(text, records)
        new.space = ParameterSpace(with_tolerances(records, stated), self.space.free)
        return new


class MeasuredProblem(ProblemBase):
    """A problem whose readings are one instrument's predicted values compared with ``measured``
    ones (mm): subclasses call :meth:`_bind` and provide ``predict(full)`` and
    ``predict_with_jacobian(full)``."""

    measured: FloatArray
    model: Any

    def _bind(
        self,
        robot: Robot,
        model: Any,
        free: Sequence[str],
        blocks: Sequence[JointBlock],
        pose_data: PoseData | None,
    ) -> None:
        """Set the robot, the model, the instrument's words, the chain and the space."""
        self.robot = robot
        self.model = model
        self.instrument = model.instrument
        self.frame_note = model.frame_note
        self.chain = Chain(robot, blocks, pose_data)
        self.space = ParameterSpace(self.chain.parameters() + model.parameters(), tuple(free))

    @property
    def n_measurements(self) -> int:
        """Number of scalar readings."""
        return int(self.measured.size)

    @property
    def reading_sigma(self) -> FloatArray:
        """The model's stated sigma for every reading (mm)."""
        return np.full(self.n_measurements, float(self.model.sigma))

    @property
    def characteristic_length(self) -> float:
        """A typical distance of the problem (mm): the RMS measured value, at least 1 mm.

        It turns angle columns (mm per rad) into lengths when deciding whether an effect is
        negligible.
        """
        return float(max(1.0, np.sqrt(np.mean(self.measured**2))))

    def predict(self, full: ArrayLike) -> FloatArray:
        """Predicted readings (mm) for a full parameter vector."""
        raise NotImplementedError

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Predicted readings and their Jacobian for every parameter."""
        raise NotImplementedError

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """``predicted - measured`` (mm) and, with ``jac``, its Jacobian for every parameter."""
        if not jac:
            return self.predict(full) - self.measured, None
        pred, J = self.predict_with_jacobian(full)
        return pred - self.measured, J


def check_rows(rows: ArrayLike | None, n: int) -> NDArray[np.intp]:
    """Rows as an index array (all ``n`` when None)."""
    return np.arange(n) if rows is None else np.atleast_1d(np.asarray(rows, dtype=np.intp))
