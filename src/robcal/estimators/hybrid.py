"""The seed's hybrid (its Fig. 5): EKF pre-identification, then the RPF started from it."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from robcal.estimators.base import Estimate
from robcal.estimators.ekf import ekf
from robcal.estimators.rpf import rpf
from robcal.problems.protocols import CalibrationProblem


def ekf_rpf(
    problem: CalibrationProblem,
    rng: np.random.Generator | None = None,
    *,
    ekf_options: dict[str, Any] | None = None,
    rpf_options: dict[str, Any] | None = None,
) -> Estimate:
    """EKF, then an RPF whose particles start Gaussian around the EKF estimate and covariance.

    Parameters
    ----------
    problem : Problem
    rng : numpy.random.Generator, optional
        Drives the RPF (default ``numpy.random.default_rng(0)``).
    ekf_options, rpf_options : dict, optional
        Keyword arguments of :func:`~robcal.estimators.ekf.ekf` and
        :func:`~robcal.estimators.rpf.rpf`.

    Returns
    -------
    Estimate
        The RPF's estimate; ``stages`` holds ``("ekf", wall_s)`` and ``("rpf", wall_s)`` and
        ``iterations`` the two stages' sum.
    """
    start = time.perf_counter()
    first = ekf(problem, **(ekf_options or {}))
    second = rpf(
        problem,
        rng,
        prior_mean=first.delta,
        prior_cov=first.covariance,
        **(rpf_options or {}),
    )
    wall = time.perf_counter() - start
    return replace(
        second,
        method="ekf+rpf",
        wall_s=wall,
        iterations=first.iterations + second.iterations,
        message=f"EKF: {first.message}; RPF: {second.message}",
        stages=(("ekf", first.wall_s), ("rpf", second.wall_s)),
    )
