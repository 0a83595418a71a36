"""The masses a robot carries: each link's (:class:`LinkMass`), the payload's (:class:`Payload`)
and the gravity they weigh under (:data:`GRAVITY`). Plain data, checked when made; what they do
to the joints is :mod:`robcal.gravity`'s.

Masses are in kg, centres of mass in mm in the frame of their own link (``masses[i]`` for the
body that joint ``i + 1`` turns; robcal's MDH frames, :mod:`robcal.robot`), the payload's in the
flange frame, gravity in m/s^2 in the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError

FloatArray = NDArray[np.float64]

#: Standard gravity in the world frame (m/s^2): along ``-z`` (a floor-mounted robot whose world
#: frame has ``z`` up).
GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.80665)


def finite_point(values: ArrayLike, what: str) -> FloatArray:
    """``values`` as a read-only array of three finite floats; ``what`` names it in errors."""
    arr = np.array(values, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise InputError(f"{what} has {arr.size} values, expected 3 (x, y, z in mm)")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} holds a value that is not finite: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _mass(value: float, what: str) -> float:
    try:
        m = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number (kg), got {value!r}") from None
    if not math.isfinite(m) or m < 0.0:
        raise InputError(f"{what} must be a finite mass of 0 kg or more, got {m!r}")
    return m


@dataclass(frozen=True, eq=False)
class LinkMass:
    """The mass of one link and its centre of mass.

    Parameters
    ----------
    mass : float
        kg, 0 or more.
    com : array of shape (3,)
        Centre of mass (mm) in robcal's MDH frame of the same link (frame ``i`` for the body
        joint ``i`` turns).

    Notes
    -----
    Equal when mass and centre of mass are equal; hashable.
    """

    mass: float
    com: FloatArray
    _label: ClassVar[str] = "link"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _mass(self.mass, f"{self._label} mass"))
        object.__setattr__(self, "com", finite_point(self.com, f"{self._label} centre of mass"))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.mass == other.mass and bool(np.array_equal(self.com, other.com))

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.mass, tuple(self.com.tolist())))


@dataclass(frozen=True, eq=False)
class Payload(LinkMass):
    """A payload (tool plus workpiece) carried by the flange.

    Parameters
    ----------
    mass : float
        kg, 0 or more.
    com : array of shape (3,)
        Centre of mass (mm) in the flange frame (robcal's frame ``n``).
    """

    _label: ClassVar[str] = "payload"
