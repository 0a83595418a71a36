"""Deprecated path, kept while the tests move: use :mod:`robcal.problems`."""

from robcal.problems import Problem, ResidualsMany

__all__ = ["Problem", "ResidualsMany"]
