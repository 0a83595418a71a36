"""Reading and writing files: robot descriptions (YAML)."""

from robcal.io.robot_file import builtin_names, load_robot, parse_robot, robot_to_yaml

__all__ = ["builtin_names", "load_robot", "parse_robot", "robot_to_yaml"]
