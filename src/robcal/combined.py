"""Deprecated path, kept while the tests move: use :mod:`robcal.problems`."""

from robcal.measurements.pair_distance import consecutive_pairs
from robcal.problems import POSE_NAMES, POSE_UNITS, CombinedProblem, PairProblem, PoseProblem
from robcal.rotations import rotation_log

__all__ = [
    "POSE_NAMES",
    "POSE_UNITS",
    "CombinedProblem",
    "PairProblem",
    "PoseProblem",
    "consecutive_pairs",
    "rotation_log",
]
