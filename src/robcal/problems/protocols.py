"""The protocols every instrument and every calibration problem implement.

:class:`MeasurementModel` is what an instrument reads for given tool points and its own
parameters. :class:`CalibrationProblem` is what estimators, the identifiability analysis and the
report see: parameters, residuals, their Jacobian, batched residuals for particles. Anything that
has these members works with every estimator; ``tests/test_conformance.py`` checks each
implementation against central differences, a loop of single evaluations and the unit of every
record. :class:`EstimationProblem` is the narrow part of it the estimators use.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.parameters import Parameter, ParameterSpace
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: Residuals of many parameter sets at some measurement rows: ``rows -> (n_sets, n_rows)``.
ResidualsOfRows = Callable[[ArrayLike | None], FloatArray]


@runtime_checkable
class MeasurementModel(Protocol):
    """An instrument: readings of tool points, and the instrument's own parameters.

    ``index`` says which station took a reading (draw-wire stations) or which two poses a reading
    joins (pairs); models that need neither ignore it.
    """

    #: Readings per pose (1 for a distance, 3 for a position).
    n_outputs: int
    #: What the instrument is, in words ("draw-wire sensor", "laser tracker", "ballbar").
    instrument: str
    #: What the instrument cannot see, in words, used when frame parameters are eliminated.
    frame_note: str

    @property
    def sigma(self) -> float:
        """Stated standard deviation of one reading (mm)."""
        ...

    def parameters(self) -> list[Parameter]:
        """The model's own parameters as records, in the order of :meth:`to_vector`."""
        ...

    def to_vector(self) -> FloatArray:
        """The model's own parameters as a vector."""
        ...

    def with_vector(self, v: ArrayLike) -> Any:
        """The same model with parameters ``v``."""
        ...

    def predict(self, points: ArrayLike, index: Any = None) -> FloatArray:
        """Readings for tool points ``points`` (n_poses, 3), mm."""
        ...

    def jacobians(
        self, points: ArrayLike, index: Any = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings, their derivative by the tool point and by the model's own parameters."""
        ...


@runtime_checkable
class CalibrationProblem(Protocol):
    """Readings, a robot, and the parameters to identify: what every estimator needs."""

    space: ParameterSpace
    robot: Robot
    instrument: str
    frame_note: str

    @property
    def names(self) -> tuple[str, ...]: ...
    @property
    def units(self) -> tuple[str, ...]: ...
    @property
    def free(self) -> tuple[str, ...]: ...
    @property
    def free_index(self) -> NDArray[np.intp]: ...
    @property
    def free_units(self) -> tuple[str, ...]: ...
    @property
    def x_ref(self) -> FloatArray: ...
    @property
    def n_free(self) -> int: ...
    @property
    def n_measurements(self) -> int: ...
    @property
    def characteristic_length(self) -> float:
        """A typical distance of the problem (mm), to compare angle effects with lengths."""
        ...

    @property
    def reading_sigma(self) -> FloatArray:
        """Stated standard deviation of each reading, in its own unit, (n_measurements,)."""
        ...

    @property
    def noise_variance(self) -> float:
        """Variance of one residual as :meth:`residuals` returns it (1 when weighted)."""
        ...

    def full(self, delta: ArrayLike | None = None) -> FloatArray: ...
    def residuals(self, delta: ArrayLike) -> FloatArray: ...
    def jacobian(self, delta: ArrayLike) -> FloatArray: ...
    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]: ...
    def residuals_many(self, deltas: ArrayLike) -> ResidualsOfRows: ...
    def with_free(self, free: Sequence[str]) -> CalibrationProblem: ...
    def split(self, full: ArrayLike) -> tuple[Robot, Any]: ...
    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """Unweighted ``predicted - measured`` and its Jacobian for every parameter."""
        ...

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Unweighted residuals of many full vectors (n_sets, n_total), by rows."""
        ...


@runtime_checkable
class EstimationProblem(Protocol):
    """The part of :class:`CalibrationProblem` the estimators use (``robcal.estimators``): the
    free set and its size, the parameter space (angle mask and tolerances), the noise variance,
    residuals with their Jacobian, and batched residuals for particles. A problem that offers
    these can be estimated by every method, even if it is no full calibration problem."""

    space: ParameterSpace

    @property
    def free(self) -> tuple[str, ...]: ...
    @property
    def n_free(self) -> int: ...
    @property
    def n_measurements(self) -> int: ...
    @property
    def noise_variance(self) -> float: ...
    def full(self, delta: ArrayLike | None = None) -> FloatArray: ...
    def residuals(self, delta: ArrayLike) -> FloatArray: ...
    def residuals_and_jacobian(self, delta: ArrayLike) -> tuple[FloatArray, FloatArray]: ...
    def residuals_many(self, deltas: ArrayLike) -> ResidualsOfRows: ...
