"""Compiled kernels made ready before an estimator is timed.

The estimators' compiled loops (the EKF's sweep, the RPF's resampling and kernel draws, and the
kinematics every estimator calls) are numba functions cached on disk: the first run of an
installation compiles them (seconds), every later process loads them on their first call (tens
of milliseconds). :func:`warm_up` makes that first call on tiny inputs of the same types, so
that an estimator's ``wall_s`` is its own work, on a first run as on any other.
"""

from __future__ import annotations

import numpy as np

from robcal.estimators.ekf import kalman_updates
from robcal.estimators.rpf import kernel_draws, systematic_resample
from robcal.problems.protocols import CalibrationProblem


def warm_up(problem: CalibrationProblem) -> None:
    """Compile (first run) or load (later runs) every kernel the estimators call on ``problem``.

    Parameters
    ----------
    problem : CalibrationProblem
        Its residuals (alone, with their Jacobian, and for a batch of one) are evaluated at
        the reference (the kinematics' kernels, with the problem's own types); the filters'
        kernels run on two-element inputs. The results are discarded; nothing is changed.
    """
    problem.residuals(np.zeros(problem.n_free))
    problem.residuals_and_jacobian(np.zeros(problem.n_free))
    problem.residuals_many(np.zeros((1, problem.n_free)))
    n = 2
    kalman_updates(np.zeros(n), np.eye(n), np.ones((1, n)), np.zeros(1), 1.0, np.zeros((n, n)))
    rng = np.random.default_rng(0)
    systematic_resample(np.full(n, 1.0 / n), rng)
    for kernel in ("gaussian", "epanechnikov"):
        kernel_draws(kernel, n, n, rng)
