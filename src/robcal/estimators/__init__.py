"""Estimators: functions from a :class:`~robcal.problem.Problem` to an :class:`Estimate`.

``METHODS`` maps the names the CLI and the reports use to the functions.
"""

from collections.abc import Callable

from robcal.estimators.base import Estimate, least_squares_covariance
from robcal.estimators.lm import levenberg_marquardt, linearized_step
from robcal.problem import Problem

METHODS: dict[str, Callable[[Problem], Estimate]] = {
    "ls": linearized_step,
    "lm": levenberg_marquardt,
}

__all__ = [
    "METHODS",
    "Estimate",
    "least_squares_covariance",
    "levenberg_marquardt",
    "linearized_step",
]
