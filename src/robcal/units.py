"""Units: the tables that convert file units to robcal's internal ones, and display units.

Inside robcal lengths are millimetres and angles radians; scale errors are dimensionless
(``"1"``). Files state their units (``deg``/``rad``, ``mm``/``m``) and are converted on reading;
what users read shows angles in degrees. This module is the only place that knows those factors.
"""

from __future__ import annotations

import math

#: Factor from a file's angle unit to rad.
ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
#: Factor from a file's length unit to mm.
LENGTH_UNITS = {"mm": 1.0, "m": 1000.0}

#: Internal unit -> (display unit, factor from internal to display).
DISPLAY = {
    "rad": ("deg", 180.0 / math.pi),
    "mm": ("mm", 1.0),
    "1": ("1", 1.0),
    "rad/(N m)": ("deg/(kN m)", 180.0 / math.pi * 1000.0),
    "1/mm": ("1/mm", 1.0),
    "s": ("ms", 1000.0),
    "samples": ("samples", 1.0),
    "1/K": ("um/(m K)", 1e6),
}


def display_unit(unit: str) -> str:
    """The unit a value of internal unit ``unit`` is shown in (``rad`` -> ``deg``)."""
    return DISPLAY.get(unit, (unit, 1.0))[0]


def display_factor(unit: str) -> float:
    """The factor that turns a value of internal unit ``unit`` into its display unit."""
    return DISPLAY.get(unit, (unit, 1.0))[1]


def to_display(value: float, unit: str) -> float:
    """``value`` (internal unit ``unit``) in its display unit, e.g. rad -> deg."""
    return float(value) * display_factor(unit)


def from_display(value: float, unit: str) -> float:
    """``value`` given in the display unit of internal unit ``unit``, back in ``unit``."""
    return float(value) / display_factor(unit)
