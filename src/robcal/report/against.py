"""What a validation RMS is measured against, in the one wording ``robcal plan`` and
``robcal calibrate`` both print.

A calibrated model's prediction at a pose the fit did not use differs from the TRUE reading by
the model's own error, and from the MEASURED reading by that error and the reading's noise;
the noise being independent of the fit, the two add in squares. ``robcal plan`` predicts the
first from the parameters' uncertainty (and so both); ``robcal calibrate`` has only measured
readings, so it reports the second and relates it to the noise floor, the RMS that the noise
alone gives.
"""

from __future__ import annotations

import math

#: The readings' plural noun for an instrument (plan) or a data set's kind (calibrate).
_NOUNS = {"drawwire": "distances", "ballbar": "distances", "distance": "distances",
          "tracker": "positions", "tracker-position": "positions",
          "position": "positions"}  # fmt: skip


def noun(kind: str) -> str:
    """``distances``, ``positions`` or (contacts, mixes) ``readings``."""
    return _NOUNS.get(kind, "readings")


def against_true(kind: str) -> str:
    """``against true distances (noise-free)``: of a figure without the readings' noise."""
    return f"against true {noun(kind)} (noise-free)"


def against_measured(kind: str) -> str:
    """``against measured distances (includes the noise)``: of a figure with it."""
    return f"against measured {noun(kind)} (includes the noise)"


def noise_floor(sigma: float, components: int = 1) -> float:
    """The RMS (mm) the noise alone gives against measured readings: ``sigma`` per
    component, ``components`` of them in one error (3 for the length of a 3-vector)."""
    return math.sqrt(components) * sigma


def with_noise(rms_true: float, sigma: float, components: int = 1) -> float:
    """A validation RMS against true readings (mm) as it is against measured ones."""
    return math.hypot(rms_true, noise_floor(sigma, components))


def without_noise(rms_measured: float, sigma: float, components: int = 1) -> float:
    """A validation RMS against measured readings (mm) as it would be against true ones, if
    the noise is what ``sigma`` states (0 when the measured RMS is at or below the floor)."""
    return math.sqrt(max(rms_measured**2 - noise_floor(sigma, components) ** 2, 0.0))


def components(kind: str) -> int:
    """Noise components in one validation error: 3 where it is the length of a 3-vector (a
    tracker position in ``robcal calibrate``'s validation, a seated ball's distance from its
    socket), else 1 (a distance, a plan's tracker coordinate, a touch)."""
    return 3 if kind in ("position", "fixed-point") else 1
