"""How many independent readings a residual is worth.

A fit whitens its readings as if each one carried independent noise. Readings taken along a
recorded path break that: an error the model lacks, smooth along the path, leaves a residual
whose neighbours agree, and 1,000 such readings carry the information of a few dozen. Counted
as 1,000, they outvote every tolerance of a prior. This module measures the residual's lag-1
correlation ``rho`` in the file's row order and turns it into an *effective* number of
readings, ``n_eff = n / tau`` with ``tau = (1 + rho) / (1 - rho)``: the variance inflation of a
mean of an AR(1) series, the simplest model of an error that drifts along a path. It is the
conservative choice: on robcal's simulated trajectory campaign (lag-1 correlation 0.96,
``tau`` 46) the integrated autocorrelation time summed over Sokal's window is only 5, because
the residual's autocorrelation turns negative after ten rows, and the MAP model whitened by it
stays twice as far from the true robot. Only a correlation that noise alone would not produce
counts: when the lag-1 correlation is below :data:`SIGNIFICANCE` standard errors of a white
residual (``1/sqrt(n)``), ``n_eff = n``, so a well-conditioned campaign in random order keeps
every reading.

A problem with several readings per pose (a tracker position: x, y, z) is read pose by pose,
each component a series of its own; a combination of parts is read part by part, each in its
own row order (correlation does not run across two files).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: A lag-1 correlation counts only beyond this many standard errors of white noise.
SIGNIFICANCE = 3.0


@dataclass(frozen=True)
class EffectiveCount:
    """``n`` readings worth ``n_eff`` independent ones (``rho1``: the lag-1 correlation of
    the residual in row order, averaged over the series; ``tau = n / n_eff``)."""

    n: int
    n_eff: float
    rho1: float

    @property
    def tau(self) -> float:
        return self.n / self.n_eff if self.n_eff > 0 else 1.0

    @property
    def inflation(self) -> float:
        """The factor on the noise level that makes ``n`` readings weigh as ``n_eff``."""
        return float(np.sqrt(self.tau))


def _autocorrelation(series: FloatArray) -> FloatArray:
    """Normalised autocorrelation of each column of ``series`` (n, k), averaged over columns
    weighted by their variance; ``rho[0] == 1``."""
    n = series.shape[0]
    x = series - series.mean(axis=0)
    size = 1 << int(2 * n - 1).bit_length()
    f = np.fft.rfft(x, n=size, axis=0)
    acov = np.fft.irfft(f * np.conj(f), n=size, axis=0)[:n].sum(axis=1)
    if acov[0] <= 0:
        return np.zeros(n)
    return np.asarray(acov / acov[0], dtype=np.float64)


def autocorrelation_time(series: ArrayLike) -> tuple[float, float]:
    """``(tau, rho1)`` of a residual in row order: shape (n,) or (n, k), one series a column.

    ``rho1`` is the lag-1 autocorrelation (the columns pooled, weighted by their variance);
    ``tau = (1 + rho1) / (1 - rho1)`` for a positive ``rho1``, else 1, never above ``n``.
    """
    x = np.asarray(series, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    if n < 3:
        return 1.0, 0.0
    rho1 = float(_autocorrelation(x)[1])
    if rho1 <= 0:
        return 1.0, rho1
    tau = (1.0 + rho1) / (1.0 - rho1) if rho1 < 1.0 else float(n)
    return float(min(tau, n)), rho1


def effective_count(series: ArrayLike) -> EffectiveCount:
    """The effective number of independent readings of one series (n,) or (n, k) of
    residuals in row order, counting every component: ``n * k`` readings."""
    x = np.asarray(series, dtype=np.float64)
    x2 = x[:, None] if x.ndim == 1 else x
    n, k = x2.shape
    tau, rho1 = autocorrelation_time(x2)
    if n < 3 or rho1 <= SIGNIFICANCE / np.sqrt(n):
        return EffectiveCount(n * k, float(n * k), rho1)
    return EffectiveCount(n * k, n * k / tau, rho1)


def combined(counts: Sequence[EffectiveCount]) -> EffectiveCount:
    """Several parts as one: readings and effective readings add; ``rho1`` is the readings'
    weighted mean."""
    n = sum(c.n for c in counts)
    if n == 0:
        return EffectiveCount(0, 0.0, 0.0)
    return EffectiveCount(
        n, float(sum(c.n_eff for c in counts)), float(sum(c.n * c.rho1 for c in counts) / n)
    )


def of_problem(problem: object, residuals: ArrayLike) -> EffectiveCount:
    """The effective count of ``residuals`` as ``problem`` gives them (its rows in its data's
    order): part by part for a combination (``parts``), pose by pose for a problem with
    several readings per pose (``model.n_outputs``), else the residual vector itself."""
    r = np.asarray(residuals, dtype=np.float64).reshape(-1)
    parts = getattr(problem, "parts", None)
    if parts:
        counts, start = [], 0
        for part in parts:
            m = int(part.n_measurements)
            counts.append(of_problem(part, r[start : start + m]))
            start += m
        return combined(counts)
    model = getattr(problem, "model", None)
    k = int(getattr(model, "n_outputs", 1) or 1)
    if k > 1 and r.size % k == 0:
        return effective_count(r.reshape(-1, k))
    return effective_count(r)
