"""6D pose files: joint angles, the measured position and orientation of a probe at each pose.

A pose file is a measurement table (CSV, XLSX or Parquet, the conventions of
:mod:`robcal.io.dataset`: one pose per row, header = row 1) whose readings are a position and an
orientation in the instrument's frame. The orientation's convention is never guessed: it is
named (:class:`PoseColumns`, or ``orientation:`` in a column map), as are the two stated
accuracies, of one position coordinate (mm) and of the orientation (deg). The result holds what
:class:`robcal.problems.PoseProblem` takes: positions (mm), rotation matrices and the two sigmas
(mm and rad).

Default columns: ``j1..jN`` (deg), ``x_mm, y_mm, z_mm`` (mm) and the convention's components
(:attr:`robcal.orientation.Convention.components`: ``qw, qx, qy, qz`` for ``quat-wxyz``,
``rx, ry, rz`` for a rotation vector, ``e1, e2, e3`` for Euler angles); ``robcal import-bag``
writes ``qx, qy, qz, qw`` from a ``geometry_msgs/msg/PoseStamped`` topic, read with
``quat-xyzw``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError, InputError, RobcalError
from robcal.io.dataset import (
    ANGLE_UNITS,
    LENGTH_UNITS,
    ColumnMap,
    joint_names,
    known_keys,
    read_map,
    table_of,
)
from robcal.io.tables import numbers, require_columns, row_numbers
from robcal.orientation import Convention, parse_convention, to_matrix

FloatArray = NDArray[np.float64]

#: Keys of a pose column map, and of its sections.
POSE_MAP_KEYS = ("columns", "units", "orientation", "sigma", "decimal", "sheet")
POSE_COLUMN_KEYS = ("joints", "position", "orientation")
POSE_UNIT_KEYS = ("joints", "length")
POSE_SIGMA_KEYS = ("position", "orientation")


@dataclass(frozen=True)
class PoseColumns:
    """Which columns of a pose file hold what, in which units and convention.

    Attributes
    ----------
    convention : str
        The orientation convention (:func:`robcal.orientation.parse_convention`), e.g.
        ``quat-wxyz``, ``rotvec-rad``, ``euler-ZYX-deg``.
    sigma_mm : float
        Stated accuracy of one position coordinate (mm, 1 sigma).
    sigma_deg : float
        Stated accuracy of the orientation (deg, 1 sigma, about any axis).
    joints : tuple of str, optional
        Joint columns in joint order; default: found by the naming convention (``j1..jN``).
    position : tuple of 3 str
        Position columns x, y, z (instrument frame).
    orientation : tuple of str, optional
        Orientation columns in the convention's order; default its components' names.
    joint_unit : {"deg", "rad"}
    length_unit : {"mm", "m"}
    decimal : {".", ","}
    sheet : str, optional
    """

    convention: str
    sigma_mm: float
    sigma_deg: float
    joints: tuple[str, ...] | None = None
    position: tuple[str, str, str] = ("x_mm", "y_mm", "z_mm")
    orientation: tuple[str, ...] | None = None
    joint_unit: str = "deg"
    length_unit: str = "mm"
    decimal: str = "."
    sheet: str | None = None

    def __post_init__(self) -> None:
        conv = parse_convention(self.convention)
        for name, value in (("position", self.sigma_mm), ("orientation", self.sigma_deg)):
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                unit = "mm" if name == "position" else "deg"
                raise InputError(f"the {name} sigma must be a positive number of {unit}, "
                                 f"got {value!r}")  # fmt: skip
        if self.orientation is not None and len(self.orientation) != conv.n_values:
            got = f"{len(self.orientation)} ({', '.join(self.orientation)})"
            raise InputError(f"a {conv.text} orientation needs {conv.n_values} columns, got {got}")
        if len(self.position) != 3:
            raise InputError("the position needs three columns x, y, z")
        ColumnMap(joint_unit=self.joint_unit, length_unit=self.length_unit, decimal=self.decimal)

    @property
    def parsed(self) -> Convention:
        """The parsed orientation convention."""
        return parse_convention(self.convention)

    @property
    def orientation_columns(self) -> tuple[str, ...]:
        """The orientation columns: named, or the convention's components."""
        return self.orientation or self.parsed.components


@dataclass(frozen=True)
class PoseDataset:
    """Poses and 6D readings read from one pose file.

    Attributes
    ----------
    path : str
    q : array (n_poses, n_joints)
        Joint angles (rad).
    positions : array (n_poses, 3)
        Measured positions in the instrument's frame (mm).
    rotations : array (n_poses, 3, 3)
        Measured orientations in the instrument's frame.
    sigma_mm, sigma_rad : float
        Stated accuracy of one position coordinate (mm) and of the orientation (rad).
    convention : Convention
    rows : array (n_poses,)
        Row numbers in the file (header = row 1).
    columns : PoseColumns
        With the joint and orientation columns resolved.
    ignored : tuple of str
        Columns in the file that were not used.
    """

    path: str
    q: FloatArray
    positions: FloatArray
    rotations: FloatArray
    sigma_mm: float
    sigma_rad: float
    convention: Convention
    rows: NDArray[np.intp]
    columns: PoseColumns
    ignored: tuple[str, ...] = field(default=())
    #: Each pose's temperature of the arm (deg C), from a ``temperature_c`` column when the
    #: file has one (``--extras thermal``).
    temperature_c: FloatArray | None = None

    @property
    def n_poses(self) -> int:
        """Number of poses (rows)."""
        return int(self.q.shape[0])


def read_pose_file(path: str | Path, n_joints: int, columns: PoseColumns) -> PoseDataset:
    """Read a 6D pose file (CSV, XLSX or Parquet).

    Parameters
    ----------
    path : file path
    n_joints : int
        The robot's joint count.
    columns : PoseColumns
        The convention and sigmas (required) and the columns.

    Returns
    -------
    PoseDataset
        Joint angles in rad, positions in mm, rotation matrices.

    Raises
    ------
    DataError
        Everything :func:`robcal.io.dataset.read_dataset` refuses (missing column, missing or
        non-numeric cell, naming the row and the column), and a quaternion whose norm is off 1
        by more than :data:`robcal.orientation.QUAT_NORM_TOL` (naming the row).
    """
    p = Path(path)
    where = str(p)
    cmap = ColumnMap(joints=columns.joints, joint_unit=columns.joint_unit,
                     length_unit=columns.length_unit, decimal=columns.decimal,
                     sheet=columns.sheet)  # fmt: skip
    table, names = table_of(p, cmap)
    joints = joint_names(names, n_joints, cmap, where)
    orient = columns.orientation_columns
    wanted = [*joints, *columns.position, *orient]
    require_columns(names, wanted, where)
    conv = columns.parsed

    def column(name: str, unit: str) -> FloatArray:
        return numbers(table, name, where, unit, columns.decimal)

    q = np.stack([column(c, columns.joint_unit) for c in joints], 1)
    positions = np.stack([column(c, columns.length_unit) for c in columns.position], 1)
    values = np.stack([column(c, conv.unit) for c in orient], 1)
    rows = row_numbers(table)
    rotations = to_matrix(values, conv, where=where, rows=rows)
    used = set(wanted)
    temps = None
    if "temperature_c" in names:  # the thermal block's column (robcal.problems.thermal)
        used.add("temperature_c")
        temps = column("temperature_c", "deg C")
    return PoseDataset(
        path=where,
        q=q * ANGLE_UNITS[columns.joint_unit],
        positions=positions * LENGTH_UNITS[columns.length_unit],
        rotations=rotations,
        sigma_mm=float(columns.sigma_mm),
        sigma_rad=float(np.radians(columns.sigma_deg)),
        convention=conv,
        rows=rows,
        columns=PoseColumns(
            convention=conv.text,
            sigma_mm=columns.sigma_mm,
            sigma_deg=columns.sigma_deg,
            joints=tuple(joints),
            position=columns.position,
            orientation=tuple(orient),
            joint_unit=columns.joint_unit,
            length_unit=columns.length_unit,
            decimal=columns.decimal,
            sheet=columns.sheet,
        ),
        ignored=tuple(c for c in names if c not in used),
        temperature_c=temps,
    )


def load_pose_map(path: str | Path) -> PoseColumns:
    """A :class:`PoseColumns` from a small YAML file::

    columns:
      joints: [A1, A2, A3, A4, A5, A6]      # optional: j1..jN by default
      position: [X, Y, Z]                   # optional: x_mm, y_mm, z_mm by default
      orientation: [QW, QX, QY, QZ]         # optional: the convention's components
    orientation: quat-wxyz                  # required
    sigma: {position: 0.02, orientation: 0.01}   # required: mm and deg (1 sigma)
    units: {joints: deg, length: mm}
    decimal: "."
    sheet: Campaign 1

    A key robcal does not know is an error with a suggestion.
    """
    where = str(path)
    return pose_columns_from_doc(read_map(path), where)


def pose_columns_from_doc(doc: Any, where: str, prefix: str = "") -> PoseColumns:
    """A :class:`PoseColumns` from a parsed pose column map (:func:`load_pose_map`'s fields);
    ``where`` and ``prefix`` (e.g. ``"parts[0]."``) name it in messages."""
    if not isinstance(doc, dict):
        raise DataError(f"{where}: expected a mapping with 'columns', 'orientation' and 'sigma'")
    known_keys(doc, POSE_MAP_KEYS, where, prefix)
    sections: dict[str, dict[Any, Any]] = {}
    for name, known in (("columns", POSE_COLUMN_KEYS), ("units", POSE_UNIT_KEYS),
                        ("sigma", POSE_SIGMA_KEYS)):  # fmt: skip
        section = doc.get(name, {}) or {}
        if not isinstance(section, dict):
            raise DataError(f"{where}: field '{prefix}{name}' must be a mapping of "
                            f"{', '.join(known)}")  # fmt: skip
        known_keys(section, known, where, f"{prefix}{name}.")
        sections[name] = section
    cols, units, sigma = sections["columns"], sections["units"], sections["sigma"]
    if "orientation" not in doc:
        raise DataError(f"{where}: field '{prefix}orientation' is missing: name the "
                        "convention, e.g. 'orientation: quat-wxyz'")  # fmt: skip
    for key, unit in (("position", "mm"), ("orientation", "deg")):
        if not isinstance(sigma.get(key), int | float) or isinstance(sigma.get(key), bool):
            raise DataError(f"{where}: field '{prefix}sigma.{key}' must be a number of {unit} "
                            f"(1 sigma), got {sigma.get(key)!r}")  # fmt: skip

    def names(key: str, n: int | None) -> tuple[str, ...] | None:
        value = cols.get(key)
        if value is None:
            return None
        if not isinstance(value, list) or (n is not None and len(value) != n):
            count = f"{n} " if n is not None else ""
            raise DataError(f"{where}: field '{prefix}columns.{key}' must list {count}column names")
        return tuple(str(v) for v in value)

    position = names("position", 3)
    joints, orientation = names("joints", None), names("orientation", None)  # named once
    try:
        return PoseColumns(
            convention=str(doc["orientation"]),
            sigma_mm=float(sigma["position"]),
            sigma_deg=float(sigma["orientation"]),
            joints=joints,
            position=(position[0], position[1], position[2]) if position else
            ("x_mm", "y_mm", "z_mm"),
            orientation=orientation,
            joint_unit=str(units.get("joints", "deg")),
            length_unit=str(units.get("length", "mm")),
            decimal=str(doc.get("decimal", ".")),
            sheet=None if doc.get("sheet") is None else str(doc["sheet"]),
        )  # fmt: skip
    except RobcalError as exc:
        raise DataError(f"{where}: {exc}") from None
