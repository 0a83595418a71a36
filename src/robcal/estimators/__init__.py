"""Estimators: functions ``(problem, rng) -> Estimate``.

``METHODS`` maps the names the CLI and reports use to the functions; each takes a
:class:`~robcal.problems.Problem` and a ``numpy.random.Generator`` (ignored by the deterministic
ones) and returns an :class:`Estimate`.
"""

from collections.abc import Callable

import numpy as np

from robcal.estimators.base import Estimate, least_squares_covariance
from robcal.estimators.ekf import ekf, kalman_updates
from robcal.estimators.hybrid import ekf_rpf
from robcal.estimators.lm import levenberg_marquardt, linearized_step, robust_lm
from robcal.estimators.rpf import particle_filter, rpf
from robcal.problems.protocols import CalibrationProblem

Estimator = Callable[[CalibrationProblem, np.random.Generator], Estimate]

#: What users read for each method: the one list of labels of the CLI, the plots and the
#: reports, keyed by the names of :data:`METHODS` plus ``"before"`` (the nominal model), in the
#: order the reports list them.
LABELS: dict[str, str] = {
    "before": "Before (nominal)",
    "ls": "LS (one linear step)",
    "lm": "LM (iterated)",
    "lm_robust": "Robust LM (Cauchy)",
    "ekf": "EKF",
    "rpf": "RPF alone",
    "ekf+rpf": "EKF+RPF (the paper's hybrid)",
}

METHODS: dict[str, Estimator] = {
    "ls": linearized_step,
    "lm": levenberg_marquardt,
    "lm_robust": robust_lm,
    "ekf": ekf,
    "rpf": rpf,
    "ekf+rpf": ekf_rpf,
}

__all__ = [
    "LABELS",
    "METHODS",
    "Estimate",
    "Estimator",
    "ekf",
    "ekf_rpf",
    "kalman_updates",
    "least_squares_covariance",
    "levenberg_marquardt",
    "linearized_step",
    "particle_filter",
    "robust_lm",
    "rpf",
]
