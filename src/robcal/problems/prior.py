"""A maximum a posteriori problem: the readings, and one prior row per parameter with a tolerance.

:class:`PriorProblem` wraps any calibration problem. Its residuals are the wrapped problem's,
each divided by ``noise`` (the standard deviation of one of them, so that they are whitened),
followed by ``delta_i / tolerance_i`` for every free parameter that has a tolerance
(:attr:`robcal.parameters.Parameter.tolerance`; free ones get no row). Least squares on it is the
maximum a posteriori fit under a Gaussian prior centred on the reference values, and
``(J^T J)^-1`` of its Jacobian is the Laplace posterior covariance
(:func:`posterior_covariance`). Every estimator runs on it unchanged: it is a
:class:`~robcal.problems.protocols.CalibrationProblem`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.parameters import SpaceView
from robcal.problems.protocols import CalibrationProblem, ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


class PriorProblem(SpaceView):
    """``problem``'s residuals over ``noise``, then ``delta / (factor * tolerance)``.

    Parameters
    ----------
    problem : CalibrationProblem
        The readings (any problem: one instrument, pairs, poses, a combination).
    noise : float
        Standard deviation of one of ``problem``'s residuals as it returns them (mm for an
        unweighted problem, 1 for a sigma-weighted one).
    factor : float
        Every tolerance is multiplied by it (the prior-strength curve uses 0.5, 1, 2, 4).
    """

    def __init__(self, problem: CalibrationProblem, noise: float, factor: float = 1.0) -> None:
        if not noise > 0 or not factor > 0:
            raise ValueError(f"noise and factor must be positive, got {noise} and {factor}")
        self.inner = problem
        self.noise = float(noise)
        self.factor = float(factor)
        self.space = problem.space
        self.robot: Robot = problem.robot
        self.instrument = problem.instrument
        self.frame_note = problem.frame_note
        tol = self.space.tolerances() * self.factor
        self.prior_rows: NDArray[np.intp] = np.flatnonzero(np.isfinite(tol))
        self._w = 1.0 / tol[self.prior_rows]
        self._m = problem.n_measurements

    # --- sizes and noise ----------------------------------------------------------------------
    @property
    def n_readings(self) -> int:
        """Rows that are readings (the first ones)."""
        return self._m

    @property
    def n_measurements(self) -> int:
        """Readings plus prior rows."""
        return self._m + int(self.prior_rows.size)

    @property
    def reading_sigma(self) -> FloatArray:
        """Every row is whitened: ones."""
        return np.ones(self.n_measurements)

    @property
    def noise_variance(self) -> float:
        """1: the rows are whitened."""
        return 1.0

    @property
    def characteristic_length(self) -> float:
        """The wrapped problem's."""
        return self.inner.characteristic_length

    # --- residuals ----------------------------------------------------------------------------
    def _prior(self, delta: FloatArray) -> FloatArray:
        return np.asarray(delta, dtype=np.float64)[self.prior_rows] * self._w

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """Whitened readings, then the prior rows."""
        d = np.asarray(delta, dtype=np.float64)
        return np.concatenate([self.inner.residuals(d) / self.noise, self._prior(d)])

    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`residuals` and their Jacobian for the free parameters."""
        d = np.asarray(delta, dtype=np.float64)
        r, J = self.inner.residuals_and_jacobian(d)
        P = np.zeros((self.prior_rows.size, self.n_free))
        P[np.arange(self.prior_rows.size), self.prior_rows] = self._w
        return (
            np.concatenate([r / self.noise, self._prior(d)]),
            np.vstack([J / self.noise, P]),
        )

    def jacobian(self, delta: ArrayLike) -> FloatArray:
        """Jacobian of :meth:`residuals`."""
        return self.residuals_and_jacobian(delta)[1]

    def _stacked(
        self, readings: ResidualsOfRows, weights: FloatArray | None, prior: FloatArray
    ) -> ResidualsOfRows:
        """Rows of this problem from the inner problem's rows (times ``weights``, when given,
        and over ``noise``) and the prior rows ``prior`` (n_sets, n_prior)."""

        def rows_of(rows: ArrayLike | None = None) -> FloatArray:
            idx = np.arange(self.n_measurements) if rows is None else np.atleast_1d(rows)
            out = np.empty((prior.shape[0], idx.size))
            is_reading = idx < self._m
            if np.any(is_reading):
                at = idx[is_reading]
                r = readings(at) if weights is None else readings(at) * weights[at]
                out[:, is_reading] = r / self.noise
            if not np.all(is_reading):
                out[:, ~is_reading] = prior[:, idx[~is_reading] - self._m]
            return out

        return rows_of

    def _raw_weights(self) -> FloatArray | None:
        """What turns the inner problem's raw rows into its residuals (1 / sigma when it is
        weighted), or None."""
        return 1.0 / self.inner.reading_sigma if getattr(self.inner, "weighted", False) else None

    def residuals_many(self, deltas: ArrayLike) -> ResidualsOfRows:
        """Residuals of many free-parameter errors (n_sets, n_free), by rows of this problem."""
        D = np.atleast_2d(np.asarray(deltas, dtype=np.float64))
        return self._stacked(self.inner.residuals_many(D), None, D[:, self.prior_rows] * self._w)

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """The stacked rows of a full vector (whitened; the prior by the free parameters)."""
        r, J = self.inner.raw_residuals(full, jac)
        w = self._raw_weights()
        scale = 1.0 / self.noise if w is None else w / self.noise
        delta = (np.asarray(full) - self.x_ref)[self.free_index]
        rows = np.concatenate([r * scale, self._prior(delta)])
        if J is None:
            return rows, None
        P = np.zeros((self.prior_rows.size, full.size))
        P[np.arange(self.prior_rows.size), self.free_index[self.prior_rows]] = self._w
        return rows, np.vstack([J * np.reshape(scale, (-1, 1)), P])

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Stacked rows of many full vectors (n_sets, n_total)."""
        X = np.atleast_2d(np.asarray(full, dtype=np.float64))
        prior = (X - self.x_ref)[:, self.free_index][:, self.prior_rows] * self._w
        return self._stacked(self.inner.raw_residuals_many(X), self._raw_weights(), prior)

    # --- the rest of the protocol -------------------------------------------------------------
    def with_free(self, free: Sequence[str]) -> PriorProblem:
        """The same prior over another free set."""
        return PriorProblem(self.inner.with_free(free), self.noise, self.factor)

    def split(self, full: ArrayLike) -> tuple[Robot, Any]:
        """The wrapped problem's robot and instrument for a full vector."""
        return self.inner.split(full)


def posterior_covariance(J: FloatArray) -> FloatArray:
    """``(J^T J)^-1`` of whitened residuals (readings and prior rows), from the SVD of ``J``.

    Infinite on the diagonal when ``J`` is rank deficient (a parameter that neither the data nor
    a tolerance constrains).
    """
    n = J.shape[1]
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    if s.size < n or s[-1] <= s[0] * 1e-12:
        return np.full((n, n), np.inf)
    W = Vt.T / s
    return np.asarray(W @ W.T)
