"""Exceptions raised by robcal.

Every error that bad input can cause is a :class:`RobcalError`. Its message names
where the problem is (file, row, column or field) and what was expected; the CLI
prints it as one line and exits with status 2.
"""

from __future__ import annotations

from typing import Any


class RobcalError(Exception):
    """Base class of every error robcal raises on bad input."""


class RobotFileError(RobcalError):
    """A robot description file is missing a field or holds an invalid value."""


class InputError(RobcalError):
    """Arrays or options passed to robcal have the wrong shape or meaning."""


class DataError(RobcalError):
    """A measurement file holds a value robcal cannot use (names file, row and column)."""


class IdentifiabilityError(RobcalError):
    """A requested parameter subset cannot be identified from the data."""


class ClusterLostError(RobcalError):
    """The dask cluster running a fan-out went away before every task had finished.

    Attributes
    ----------
    outcomes : list of robcal.fanout.Outcome
        The tasks that had finished, in item order (each with its ``index``).
    """

    def __init__(self, message: str, outcomes: list[Any]) -> None:
        super().__init__(message)
        self.outcomes = outcomes


class TaskError(RobcalError):
    """A task that robcal fanned out (a data set of a study, ...) raised."""
