"""Contact files: joint angles and a label per row, for the touch-probe and socket instruments.

A contact file is a measurement table (CSV, XLSX or Parquet, the conventions of
:mod:`robcal.io.dataset`: header = row 1, errors naming the file, the row and the column) with
no reading at all: joint columns ``j1..jN`` (or another naming convention, or named), and a
label column saying which plane each touch is on (``plane`` by default) or which socket each
pose seats the ball in (``point``). What the rows mean beyond their columns rides along in
:class:`ContactColumns`: the probe's stated radius (planes) and the known distances between
sockets (``A-B: 50.0``, mm).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.io.dataset import ANGLE_UNITS, ColumnMap, joint_names, known_keys, table_of
from robcal.io.tables import (
    FORMATS,
    decimal_mark,
    numbers,
    require_columns,
    row_numbers,
    suggest,
    write_table,
)

FloatArray = NDArray[np.float64]

#: The label column each contact instrument reads by default.
LABEL_COLUMN = {"plane": "plane", "fixed-point": "point"}
#: Keys of a contact part's ``columns`` and ``units`` in a campaign file.
CONTACT_COLUMN_KEYS = ("joints", "label")
CONTACT_UNIT_KEYS = ("joints",)


@dataclass(frozen=True)
class ContactColumns:
    """Which columns of a contact file hold what, and what its rows mean.

    Attributes
    ----------
    instrument : {"plane", "fixed-point"}
    label : str
        The label column (default :data:`LABEL_COLUMN` of the instrument).
    joints : tuple of str, optional
        Joint columns in joint order; default found by the naming convention.
    joint_unit : {"deg", "rad"}
    decimal : {".", ","}
    sheet : str, optional
    header_row : int
    sigma : float, optional
        Stated accuracy of one contact (mm; one coordinate of a seated ball); default the
        instrument's (:mod:`robcal.instruments`).
    radius : float
        The probe ball's stated radius (mm; planes only).
    distances : tuple of (str, str, float)
        Known distances between sockets (mm; fixed points only).
    """

    instrument: str
    label: str = ""
    joints: tuple[str, ...] | None = None
    joint_unit: str = "deg"
    decimal: str = "."
    sheet: str | None = None
    header_row: int = 1
    sigma: float | None = None
    radius: float = 0.0
    distances: tuple[tuple[str, str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.instrument not in LABEL_COLUMN:
            raise DataError(f"a contact file is a plane or fixed-point file, not "
                            f"{self.instrument!r}")  # fmt: skip
        if not self.label:
            object.__setattr__(self, "label", LABEL_COLUMN[self.instrument])
        ColumnMap(joint_unit=self.joint_unit, decimal=self.decimal, sigma=self.sigma,
                  header_row=self.header_row)  # fmt: skip
        if not np.isfinite(self.radius) or self.radius < 0:
            raise DataError(f"the probe radius must be 0 or more mm, got {self.radius}")
        if self.radius and self.instrument != "plane":
            raise DataError("a probe radius applies to plane files (a socket's ball centre is "
                            "the tool point)")  # fmt: skip
        if self.distances and self.instrument != "fixed-point":
            raise DataError("known distances apply to fixed-point files (between two sockets)")


@dataclass(frozen=True)
class ContactDataset:
    """The rows of a contact file.

    Attributes
    ----------
    path : str
    q : array (n_poses, n_joints)
        Joint angles (rad).
    labels : tuple of str
        Each row's plane or socket label.
    rows : array (n_poses,)
        Each row's number in the file (header = row 1).
    columns : ContactColumns
    ignored : tuple of str
        Columns in the file that were not read.
    """

    path: str
    q: FloatArray
    labels: tuple[str, ...]
    rows: NDArray[np.intp]
    columns: ContactColumns
    ignored: tuple[str, ...] = field(default=())

    @property
    def n_poses(self) -> int:
        """Number of poses (rows)."""
        return int(self.q.shape[0])

    def select(self, keep: NDArray[np.intp] | NDArray[np.bool_]) -> ContactDataset:
        """The rows ``keep`` (indices or mask)."""
        idx = np.arange(self.n_poses)[keep]
        return replace(self, q=self.q[idx], labels=tuple(self.labels[i] for i in idx),
                       rows=self.rows[idx])  # fmt: skip


def read_contact_file(path: str | Path, n_joints: int, columns: ContactColumns) -> ContactDataset:
    """Read a plane or fixed-point file (CSV, XLSX or Parquet).

    Raises
    ------
    DataError
        A missing joint or label column (a near name suggested), a missing or non-numeric joint
        value or a missing label, naming the file, the row and the column.
    """
    p = Path(path)
    where = str(p)
    cmap = ColumnMap(joints=columns.joints, joint_unit=columns.joint_unit,
                     decimal=columns.decimal, sheet=columns.sheet,
                     header_row=columns.header_row)  # fmt: skip
    table, names = table_of(p, cmap)
    joints = joint_names(names, n_joints, cmap, where)
    what = "plane each touch is on" if columns.instrument == "plane" else "socket of each pose"
    require_columns(names, joints, where)
    if columns.label not in names:
        near = suggest(columns.label, [n for n in names if n not in joints])
        raise DataError(f"{where}: no label column {columns.label!r} (the {what}); the file has "
                        f"{', '.join(names)}" + (f"; did you mean {near!r}?" if near else "")
                        + "; name it with --label (or 'columns: {label: ...}' in a campaign "
                        "part)")  # fmt: skip
    decimal = decimal_mark(table, joints, columns.decimal)
    angle = ANGLE_UNITS[columns.joint_unit]
    q = np.stack([numbers(table, c, where, columns.joint_unit, decimal) for c in joints], 1)
    labels = tuple(str(v).strip() for v in table[columns.label])
    rows = row_numbers(table)
    for i, lab in enumerate(labels):
        if lab == "" or lab.lower() == "nan":
            raise DataError(f"{where} row {int(rows[i])}, column {columns.label!r}: missing "
                            f"label (the {what})")  # fmt: skip
    used = {*joints, columns.label}
    return ContactDataset(where, q * angle, labels, rows, replace(columns, joints=tuple(joints)),
                          tuple(c for c in names if c not in used))  # fmt: skip


def parse_distances(value: Any, where: str) -> tuple[tuple[str, str, float], ...]:
    """Known distances ``A-B: D`` (mm) from a mapping (a campaign's ``distances``) or text
    (``"A-B:50,B-C:30"``, the CLI's ``--distances``).

    Raises
    ------
    DataError
        A key that is not two labels joined by one ``-``, or a distance that is not a positive
        number of mm.
    """
    if isinstance(value, str):
        items: list[tuple[str, Any]] = []
        for item in value.split(","):
            key, sep, d = item.strip().rpartition(":")
            if not sep:
                raise DataError(f"{where}: {item.strip()!r} is not A-B:MM (two socket labels "
                                "and their distance in mm)")  # fmt: skip
            items.append((key, d))
    elif isinstance(value, Mapping):
        items = [(str(k), v) for k, v in value.items()]
    else:
        raise DataError(f"{where}: expected known distances as {{A-B: MM}}, got {value!r}")
    out = []
    for key, d in items:
        parts = [s.strip() for s in str(key).split("-")]
        if len(parts) != 2 or not all(parts):
            raise DataError(f"{where}: {key!r} must name two sockets joined by one '-' (A-B); "
                            "give labels without '-'")  # fmt: skip
        try:
            mm = float(d)
        except (TypeError, ValueError):
            mm = float("nan")
        if not (np.isfinite(mm) and mm > 0) or isinstance(d, bool):
            raise DataError(f"{where}: the distance {key} must be a positive number of mm, "
                            f"got {d!r}")  # fmt: skip
        out.append((parts[0], parts[1], mm))
    return tuple(out)


def contact_columns_from_doc(
    instrument: str, sub: Mapping[str, Any], where: str, prefix: str
) -> ContactColumns:
    """A contact part's :class:`ContactColumns` from its campaign entry (``columns``: ``joints``
    and ``label``; ``units``: ``joints``; ``decimal``, ``sheet``, ``sigma``, ``radius``,
    ``distances``)."""
    cols = sub.get("columns") or {}
    units = sub.get("units") or {}
    for name, section, known in (("columns", cols, CONTACT_COLUMN_KEYS),
                                 ("units", units, CONTACT_UNIT_KEYS)):  # fmt: skip
        if not isinstance(section, dict):
            raise DataError(f"{where}: field '{prefix}{name}' must be a mapping of "
                            f"{', '.join(known)}")  # fmt: skip
        known_keys(section, known, where, f"{prefix}{name}.")
    joints = cols.get("joints")
    if joints is not None and not isinstance(joints, list):
        raise DataError(f"{where}: field '{prefix}columns.joints' must be a list of column names")
    numbers = {}
    for key in ("sigma", "radius"):
        v = sub.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
            raise DataError(f"{where}: field '{prefix}{key}' must be a number of mm, got {v!r}")
        numbers[key] = v
    distances = () if sub.get("distances") is None else parse_distances(
        sub["distances"], f"{where}: field '{prefix}distances'")  # fmt: skip
    try:
        return ContactColumns(
            instrument, label=str(cols.get("label") or ""),
            joints=tuple(str(j) for j in joints) if joints else None,
            joint_unit=str(units.get("joints", "deg")), decimal=str(sub.get("decimal", ".")),
            sheet=None if sub.get("sheet") is None else str(sub["sheet"]),
            sigma=None if numbers["sigma"] is None else float(numbers["sigma"]),
            radius=0.0 if numbers["radius"] is None else float(numbers["radius"]),
            distances=distances,
        )  # fmt: skip
    except DataError as exc:
        raise DataError(f"{where}: {prefix.rstrip('.')}: {exc}") from None


def write_contact_file(
    path: str | Path, q: FloatArray, label_column: str, labels: Sequence[str],
    joint_unit: str = "deg",
) -> Path:  # fmt: skip
    """Write a contact file in robcal's default convention (``j1..jN``, then the label
    column); the format follows the suffix (``.csv``, ``.xlsx``, ``.parquet``)."""
    import pandas as pd

    p = Path(path)
    kind = FORMATS.get(p.suffix.lower())
    if kind is None:
        raise DataError(f"{p}: unknown file type {p.suffix!r}; expected .csv, .xlsx or .parquet")
    factor = 1.0 / ANGLE_UNITS[joint_unit]
    data: dict[str, Any] = {f"j{k + 1}": q[:, k] * factor for k in range(q.shape[1])}
    data[label_column] = list(labels)
    frame = pd.DataFrame(data)
    return write_table(frame, p, kind)
