"""Thermal expansion of the arm: a length block (:mod:`robcal.problems.chain`).

Every length of the arm, the MDH ``a`` and ``d`` and the tool point ``tool.x/y/z``, grows
with the temperature ``T`` of the pose's reading as ``L (1 + alpha (T - T0))``: one linear
coefficient ``alpha`` (1/K) for the whole arm, about the reference temperature ``T0`` (default
:data:`DEFAULT_REFERENCE_C`, 20 deg C; ``--extras thermal:T0`` for another). The geometric
parameters a calibration reports are then the lengths at ``T0``. The tool point is part of the
arm here: ``tool.z`` and ``d[n]`` cannot be told apart, so an expansion that left one of them
out would change with which of the two carried the length. The base translation is not: it is
where the robot stands in the instrument's frame, not a link (and the floor's expansion is not
the arm's).

The chain applies it exactly: scaling every length by ``1 + s`` scales the tool point about the
base by ``1 + s`` (:mod:`robcal.problems.chain`), so ``s = alpha (T - T0)`` per pose and
``d s / d alpha = T - T0``. The record is ``expansion``: kind ``expansion`` (1/K, shown in
um/(m K)), block ``thermal``, no tolerance (steel is about 12 um/(m K), aluminium 23).

Temperatures ride in the pose data (:data:`TEMPERATURE`, deg C per pose), read from the
file's ``temperature_c`` column before any pose is left out (:meth:`Thermal.file_data`).
Without them (configurations other than the file's own) the block adds nothing: the arm is
at ``T0``. A campaign whose temperature changes by less than :data:`MIN_SPAN_C` cannot tell an
expansion from the lengths themselves, and is refused in one line.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import DataError, InputError
from robcal.parameters import Parameter
from robcal.problems.chain import PoseData, register_joint_block
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: The file column of each row's temperature (deg C), and the pose-data key it rides in.
TEMPERATURE = "temperature_c"
#: The reference temperature (deg C) the lengths are reported at when none is given.
DEFAULT_REFERENCE_C = 20.0
#: The least change of temperature over a campaign (deg C, max - min) the block accepts: at
#: steel's 12 um/(m K) one degree changes a 1.5 m arm by 0.018 mm, about the stated accuracy
#: of a draw-wire sensor's or a tracker's reading; below it an expansion is noise.
MIN_SPAN_C = 1.0
#: The temperatures (deg C) an arm's structure takes in a shop, cold hall to hot enclosure. A
#: column beyond them is in other units: 68-86 read as deg C is a shop at 20-30 deg C in deg F,
#: 293 one at 20 deg C in kelvin, and either would be fitted as a large uniform expansion.
PLAUSIBLE_C = (-30.0, 60.0)


def parse_reference(text: str | float) -> float:
    """``T0`` of ``thermal:T0`` (deg C): a number between -50 and 100."""
    try:
        t0 = float(str(text).strip())
    except ValueError:
        t0 = float("nan")
    if not (np.isfinite(t0) and -50.0 <= t0 <= 100.0):
        raise InputError(f"--extras thermal:{text}: the reference temperature must be a number "
                         "of deg C (-50 to 100), e.g. thermal:20")  # fmt: skip
    return t0


def check_span(values: ArrayLike, where: str) -> None:
    """Refuse temperatures (deg C) beyond :data:`PLAUSIBLE_C` (another unit) or that change by
    less than :data:`MIN_SPAN_C`, in one line."""
    t = np.asarray(values, dtype=np.float64)
    low, high = PLAUSIBLE_C
    if t.size and not (low <= t.min() and t.max() <= high):
        worst = float(t.max() if t.max() > high else t.min())
        raise DataError(f"{where}: column {TEMPERATURE!r} reaches {worst:g}, beyond an arm's "
                        f"{low:g} to {high:g} deg C: convert a column in deg F (68 F = 20 C) "
                        "or in kelvin (293.15 K = 20 C) to deg C")  # fmt: skip
    span = float(np.ptp(t)) if t.size else 0.0
    if span < MIN_SPAN_C:
        raise DataError(f"{where}: column {TEMPERATURE!r} changes by {span:.3g} deg C; --extras "
                        f"thermal needs at least {MIN_SPAN_C:g} deg C of change to tell an "
                        "expansion from the lengths: drop it")  # fmt: skip


def read_temperatures(
    others: Mapping[str, Any], rows: ArrayLike, where: str, decimal: str = ".", whole: bool = True
) -> FloatArray:
    """The ``temperature_c`` column (deg C) of a file's other columns, checked.

    ``whole``: the file is the whole campaign, so its span is checked here (a campaign's
    parts are checked together, :func:`check_span`).

    Raises
    ------
    DataError
        No such column, a cell that is not a finite number (naming its row), or (``whole``) a
        span below :data:`MIN_SPAN_C`.
    """
    text = others.get(TEMPERATURE)
    if text is None:
        raise DataError(f"{where}: --extras thermal needs a {TEMPERATURE} column (each row's "
                        "temperature of the arm, deg C)")  # fmt: skip
    row_numbers = np.asarray(rows)
    values = np.empty(len(text))
    for i, cell in enumerate(text):
        try:
            values[i] = float(str(cell).replace(",", ".") if decimal == "," else cell)
        except ValueError:
            values[i] = np.nan
        if not np.isfinite(values[i]):
            raise DataError(f"{where} row {int(row_numbers[i])}, column {TEMPERATURE!r}: "
                            f"expected a temperature in deg C, got {cell!r}")  # fmt: skip
    if whole:
        check_span(values, where)
    return values


class Thermal:
    """One linear expansion coefficient ``alpha`` (1/K) of every length of the arm.

    Parameters
    ----------
    value : float
        ``alpha`` (1/K).
    reference_c : float
        ``T0`` (deg C): the temperature the lengths are given at.
    """

    name = "thermal"

    def __init__(self, value: float = 0.0, reference_c: float = DEFAULT_REFERENCE_C) -> None:
        self.value = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(self.value):
            raise InputError("the expansion coefficient holds a value that is not finite")
        self.reference_c = float(reference_c)

    @classmethod
    def zero(cls, robot: Robot, reference: str | None = None) -> Thermal:
        """No expansion, about ``reference`` (the text after ``thermal:``; default 20 deg C)."""
        return cls(0.0, DEFAULT_REFERENCE_C if reference is None else parse_reference(reference))

    # --- records and values -------------------------------------------------------------------
    def parameters(self, robot: Robot) -> list[Parameter]:
        """``expansion``: kind ``expansion`` (1/K), block ``thermal``, no joint, no tolerance."""
        return [Parameter("expansion", "expansion", "thermal", None, self.value)]

    def to_vector(self) -> FloatArray:
        """``[alpha]``."""
        return np.array([self.value])

    def with_vector(self, v: ArrayLike) -> Thermal:
        """The same block (reference temperature) with ``alpha = v[0]``."""
        return Thermal(float(np.asarray(v, dtype=np.float64).reshape(-1)[0]), self.reference_c)

    # --- the file -----------------------------------------------------------------------------
    def file_data(
        self,
        others: Mapping[str, Any],
        rows: ArrayLike,
        where: str,
        decimal: str = ".",
        whole: bool = True,
    ) -> dict[str, FloatArray]:
        """What the block reads from a whole file's other columns: :data:`TEMPERATURE`
        (``whole``: the file is all of the campaign; see :func:`read_temperatures`)."""
        return {TEMPERATURE: read_temperatures(others, rows, where, decimal, whole)}

    def words(self, robot: Robot, q: FloatArray, derived: PoseData) -> list[str]:
        """What a calibration says of the block: the reference and the temperatures seen."""
        t = np.asarray(derived.get(TEMPERATURE, np.zeros(0)), dtype=np.float64)
        seen = ""
        if t.size:
            at = f"{t.min():.1f} to {t.max():.1f}" if np.ptp(t) > 0 else f"{t[0]:.1f}"
            seen = f"; {TEMPERATURE} {at} deg C"
        return [f"thermal expansion of a, d and the tool point about {self.reference_c:g} deg C: "
                f"the lengths reported are at {self.reference_c:g} deg C{seen}"]  # fmt: skip

    # --- the model ----------------------------------------------------------------------------
    def _rise(self, n_poses: int, pose_data: PoseData) -> FloatArray:
        if TEMPERATURE not in pose_data:
            return np.zeros(n_poses)
        t = np.asarray(pose_data[TEMPERATURE], dtype=np.float64)
        if t.shape != (n_poses,):
            raise InputError(f"pose data {TEMPERATURE!r} has shape {t.shape}; expected "
                             f"({n_poses},)")  # fmt: skip
        return np.asarray(t - self.reference_c)

    def stretch(self, n_poses: int, pose_data: PoseData) -> tuple[FloatArray, FloatArray]:
        """``s = alpha (T - T0)`` (n_poses,) and ``d s / d alpha = T - T0`` (n_poses, 1)."""
        rise = self._rise(n_poses, pose_data)
        return self.value * rise, rise[:, None]

    def stretch_many(self, n_poses: int, values: FloatArray, pose_data: PoseData) -> FloatArray:
        """``s`` for many coefficients ``values`` (n_sets, 1): (n_sets, n_poses)."""
        alpha = np.asarray(values, dtype=np.float64).reshape(-1)[:, None]
        return np.asarray(alpha * self._rise(n_poses, pose_data)[None])


register_joint_block(Thermal.name, Thermal.zero)
