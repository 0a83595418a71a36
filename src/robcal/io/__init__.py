"""Reading and writing files: robot descriptions (YAML, URDF) and measurement tables."""

from robcal.io.dataset import ColumnMap, Dataset, load_column_map, read_dataset, write_dataset
from robcal.io.robot_file import builtin_names, load_robot, parse_robot, robot_to_yaml
from robcal.io.urdf import robot_to_urdf, write_urdf
from robcal.io.urdf_import import robot_from_urdf

__all__ = [
    "ColumnMap",
    "Dataset",
    "builtin_names",
    "load_column_map",
    "load_robot",
    "parse_robot",
    "read_dataset",
    "robot_from_urdf",
    "robot_to_urdf",
    "robot_to_yaml",
    "write_dataset",
    "write_urdf",
]
