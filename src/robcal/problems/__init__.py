"""Calibration problems: readings, the robot, and the parameters to identify.

Every class here implements :class:`~robcal.problems.protocols.CalibrationProblem`, which is
all that estimators, the identifiability analysis and the report use:

- :class:`ReadingsProblem` (also ``Problem``): readings of one instrument at each
  configuration (draw-wire distances to one or several anchors, tracker positions);
- :class:`PairProblem`: distances between two configurations' tool points (ballbar, ISO 9283);
- :class:`PoseProblem`: full 6D poses from a probe on a tracker;
- :class:`ContactProblem`: touches of planes or a ball seated in fixed sockets (joint angles
  and a label only; :func:`plane_problem`, :func:`fixed_point_problem` check and build them);
- :class:`CombinedProblem`: any of these together, each weighted by its sigma.

Importing the package registers the joint blocks that ship with robcal (``compliance``:
:class:`~robcal.problems.compliance.Compliance`; ``latency``, ``harmonics`` and ``backlash``:
:mod:`~robcal.problems.latency`, :mod:`~robcal.problems.harmonics`,
:mod:`~robcal.problems.backlash`; and the length block ``thermal``:
:mod:`~robcal.problems.thermal`).
"""

from robcal.problems.backlash import Backlash
from robcal.problems.base import ProblemBase
from robcal.problems.chain import JointBlock, register_joint_block
from robcal.problems.combined import CombinedProblem
from robcal.problems.compliance import Compliance
from robcal.problems.contact import ContactProblem, fixed_point_problem, plane_problem
from robcal.problems.harmonics import Harmonics
from robcal.problems.latency import Latency
from robcal.problems.pairs import PairProblem
from robcal.problems.poses import POSE_NAMES, POSE_UNITS, PoseProblem
from robcal.problems.protocols import CalibrationProblem, MeasurementModel, ResidualsOfRows
from robcal.problems.readings import Problem, ReadingsProblem, ResidualsMany
from robcal.problems.thermal import Thermal

__all__ = [
    "POSE_NAMES",
    "POSE_UNITS",
    "Backlash",
    "CalibrationProblem",
    "CombinedProblem",
    "Compliance",
    "ContactProblem",
    "Harmonics",
    "JointBlock",
    "Latency",
    "MeasurementModel",
    "PairProblem",
    "PoseProblem",
    "Problem",
    "ProblemBase",
    "ReadingsProblem",
    "ResidualsMany",
    "ResidualsOfRows",
    "Thermal",
    "fixed_point_problem",
    "plane_problem",
    "register_joint_block",
]
