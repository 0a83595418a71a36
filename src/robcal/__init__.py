"""robcal: kinematic calibration of serial robots from distance, position and pair measurements.

The names most users need, re-exported; everything else lives in its module (see docs/DESIGN.md).
They are imported on first use (PEP 562), so that ``import robcal`` itself is light: the
command-line entry point (:mod:`robcal._entry`) can then catch a Ctrl-C that arrives while
numpy, scipy and numba are still loading.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from robcal._version import __version__ as __version__

#: Public name -> the module that defines it.
_EXPORTS = {
    "CalibrationOptions": "robcal.calibration",
    "calibrate": "robcal.calibration",
    "RobcalError": "robcal.errors",
    "METHODS": "robcal.estimators",
    "Estimate": "robcal.estimators",
    "analyze": "robcal.identifiability",
    "load_robot": "robcal.io",
    "read_dataset": "robcal.io",
    "robot_from_urdf": "robcal.io",
    "robot_to_urdf": "robcal.io",
    "robot_to_yaml": "robcal.io",
    "forward": "robcal.kinematics",
    "tool_point_jacobian": "robcal.kinematics",
    "tool_points": "robcal.kinematics",
    "Problem": "robcal.problems",
    "Robot": "robcal.robot",
}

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

if TYPE_CHECKING:  # what type checkers and editors see
    from robcal.calibration import CalibrationOptions, calibrate
    from robcal.errors import RobcalError
    from robcal.estimators import METHODS, Estimate
    from robcal.identifiability import analyze
    from robcal.io import load_robot, read_dataset, robot_from_urdf, robot_to_urdf, robot_to_yaml
    from robcal.kinematics import forward, tool_point_jacobian, tool_points
    from robcal.problems import Problem
    from robcal.robot import Robot


def __getattr__(name: str) -> Any:
    """Import a public name on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'robcal' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
