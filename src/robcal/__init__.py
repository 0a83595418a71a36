"""robcal: kinematic calibration of serial robots from distance, position and pair measurements.

The names most users need, re-exported; everything else lives in its module (see docs/DESIGN.md).
"""

from robcal.calibration import CalibrationOptions, calibrate
from robcal.errors import RobcalError
from robcal.estimators import METHODS, Estimate
from robcal.identifiability import analyze
from robcal.io import load_robot, read_dataset, robot_from_urdf, robot_to_urdf, robot_to_yaml
from robcal.kinematics import forward, tool_point_jacobian, tool_points
from robcal.problems import Problem
from robcal.robot import Robot

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "CalibrationOptions",
    "Estimate",
    "Problem",
    "RobcalError",
    "Robot",
    "__version__",
    "analyze",
    "calibrate",
    "forward",
    "load_robot",
    "read_dataset",
    "robot_from_urdf",
    "robot_to_urdf",
    "robot_to_yaml",
    "tool_point_jacobian",
    "tool_points",
]
