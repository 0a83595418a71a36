"""Error statistics: max, mean and RMS of absolute errors; parameter recovery."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class ErrorStats:
    """Statistics of absolute errors (mm)."""

    max: float
    mean: float
    rms: float
    n: int

    def as_dict(self) -> dict[str, float]:
        """``{"max", "mean", "rms"}`` in mm."""
        return {"max": self.max, "mean": self.mean, "rms": self.rms}


def error_stats(errors: ArrayLike) -> ErrorStats:
    """Max, mean and RMS of ``|errors|`` (mm)."""
    e = np.abs(np.asarray(errors, dtype=np.float64).reshape(-1))
    if e.size == 0:
        return ErrorStats(float("nan"), float("nan"), float("nan"), 0)
    return ErrorStats(float(e.max()), float(e.mean()), float(np.sqrt(np.mean(e**2))), int(e.size))


#: ``1 / Phi^-1(3/4)``: turns a median absolute deviation into a Gaussian standard deviation.
MAD_TO_SIGMA = 1.4826


def robust_scale(residuals: ArrayLike, floor: float = 0.0) -> float:
    """``1.4826 * MAD``: a noise standard deviation that outliers do not inflate.

    The median absolute deviation from the median, scaled so that it estimates the standard
    deviation of Gaussian noise; at least ``floor``.
    """
    r = np.asarray(residuals, dtype=np.float64).reshape(-1)
    mad = float(np.median(np.abs(r - np.median(r))))
    return max(MAD_TO_SIGMA * mad, floor)


@dataclass(frozen=True)
class Recovery:
    """One identified parameter error against its true value (rad or mm)."""

    name: str
    unit: str
    true: float
    identified: float
    std: float

    @property
    def z(self) -> float:
        """``(identified - true) / std``."""
        return (self.identified - self.true) / self.std if self.std > 0 else float("inf")


def recovery(
    names: Sequence[str],
    units: Sequence[str],
    identified: ArrayLike,
    std: ArrayLike,
    true: Mapping[str, float],
) -> list[Recovery]:
    """Identified errors against ``true`` (name -> error; missing names are 0)."""
    ident = np.asarray(identified, dtype=np.float64)
    s = np.asarray(std, dtype=np.float64)
    return [
        Recovery(n, u, float(true.get(n, 0.0)), float(ident[i]), float(s[i]))
        for i, (n, u) in enumerate(zip(names, units, strict=True))
    ]
