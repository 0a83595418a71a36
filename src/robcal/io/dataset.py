"""Measurement files: CSV, Excel (.xlsx) and Parquet tables of joint angles and distances.

One row is one pose. Columns are chosen by name (:class:`ColumnMap`); by default robcal looks for
joint columns ``j1..jN`` (or ``q1..qN``, ``joint_1..joint_N``, ``joint1..jointN``), a ``distance``
column, an optional ``station`` column (which draw-wire station took the reading) and optional
controller TCP columns ``tcp_x, tcp_y, tcp_z``. Units are declared, never guessed: joints in
``deg`` (default) or ``rad``, lengths in ``mm`` (default) or ``m``. Other columns are listed as
ignored, except the truth columns ``robcal simulate`` writes (:data:`TRUTH_COLUMNS`).

The cells are read by :mod:`robcal.io.tables`: a ``;``-separated CSV whose numbers are written
with decimal commas (European Excel) is read with them; title rows above the header are skipped
with ``header_row`` (``--header-row N``), and named when the joint columns' header is found
below row 1. A column of dates, durations or true/false values is refused naming its dtype.

Rows are reported as a spreadsheet shows them: the header is row 1, the first pose row 2.
Every problem raises :class:`~robcal.errors.DataError` naming the file, the row and the column.

Every column that is named (an option, a column map) must be in the file; a name that differs
only in case or spacing is suggested. A header naming one column twice, or two joint naming
conventions at once (``j1..j6`` and ``q1..q6``), is an error. A CSV file may start with a UTF-8
byte order mark (Excel's "CSV UTF-8"). A workbook (.xlsx) with more than one non-empty sheet must
be told which sheet to read (``--sheet NAME``).

A poses file (:func:`read_poses`, a plan's ``poses.csv``) follows the same conventions but holds
no readings; :func:`read_plan_anchors` reads the planned anchors from the ``plan.json`` beside it.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.io import yaml_text
from robcal.io.tables import (
    FORMATS,
    decimal_mark,
    numbers,
    read_table,
    require_columns,
    row_numbers,
    suggest,
    write_table,
)

FloatArray = NDArray[np.float64]

#: The readers of :mod:`robcal.io.tables` under the names the other file readers import.
_row_numbers = row_numbers
_suggest = suggest

JOINT_PATTERNS = (r"j{}", r"q{}", r"joint_{}", r"joint{}", r"a{}")
ANGLE_UNITS = {"deg": np.pi / 180.0, "rad": 1.0}
LENGTH_UNITS = {"mm": 1.0, "m": 1000.0}
#: Columns ``robcal simulate`` writes beside the readings (the truth of a simulation): read
#: as other columns (a split may use them) but never listed as ignored.
TRUTH_COLUMNS = ("true_distance", "unmodelled_mm")


@dataclass(frozen=True)
class ColumnMap:
    """Which columns hold what, and in which units.

    Attributes
    ----------
    joints : tuple of str, optional
        Joint columns in joint order; default: found by the naming convention.
    distance : str
        The distance reading.
    station : str, optional
        Station label of each reading; ``None`` for one station. The default ``"station"`` is
        used only if the file has such a column; any other name must be in the file.
    tcp : tuple of 3 str, optional
        The controller's nominal TCP position (x, y, z), for a consistency check.
    position : tuple of 3 str, optional
        Measured tool positions (x, y, z) in the instrument's frame (a laser tracker): the file
        then holds positions instead of distances, and ``distance`` is not read.
    decimal : {".", ","}
        Decimal mark of a CSV file (``","`` for decimal commas, with ``;`` between fields).
    joint_unit : {"deg", "rad"}
    length_unit : {"mm", "m"}
        Unit of the distance and TCP columns.
    sigma : float, optional
        Stated accuracy of one reading (mm, 1 sigma); default: the instrument's
        (:data:`robcal.calibration.INSTRUMENT_SIGMA`).
    sheet : str, optional
        The sheet of a spreadsheet (.xlsx) to read; needed when more than one sheet holds data.
    station_named : bool
        The station column was named (an option or a column map), so it must be in the file even
        when it is called ``"station"``.
    header_row : int
        The row holding the column names (as a spreadsheet numbers rows, from 1); the title rows
        above it are not read.
    """

    joints: tuple[str, ...] | None = None
    distance: str = "distance"
    station: str | None = "station"
    tcp: tuple[str, str, str] | None = None
    joint_unit: str = "deg"
    length_unit: str = "mm"
    position: tuple[str, str, str] | None = None
    decimal: str = "."
    sigma: float | None = None
    sheet: str | None = None
    station_named: bool = False
    header_row: int = 1

    def __post_init__(self) -> None:
        if (
            isinstance(self.header_row, bool)
            or not isinstance(self.header_row, int)
            or (self.header_row < 1)
        ):
            raise DataError(f"the header row must be a row number of 1 or more, got "
                            f"{self.header_row!r}")  # fmt: skip
        if self.sigma is not None and not (np.isfinite(self.sigma) and self.sigma > 0):
            raise DataError(f"the reading sigma must be a positive number of mm, got {self.sigma}")
        if self.joint_unit not in ANGLE_UNITS:
            raise DataError(f"joint unit {self.joint_unit!r} is unknown; expected deg or rad")
        if self.length_unit not in LENGTH_UNITS:
            raise DataError(f"length unit {self.length_unit!r} is unknown; expected mm or m")
        if self.decimal not in (".", ","):
            raise DataError(f"decimal mark {self.decimal!r} is unknown; expected . or ,")

    @property
    def station_required(self) -> bool:
        """Whether the station column must be in the file (it was named, or is not the
        default)."""
        return self.station is not None and (self.station_named or self.station != "station")


def load_column_map(path: str | Path) -> ColumnMap:
    """A :class:`ColumnMap` from a small YAML file::

    columns:
      joints: [A1, A2, A3, A4, A5, A6]
      distance: wire_mm
      station: station        # optional
      tcp: [X, Y, Z]          # optional
    units: {joints: deg, length: mm}
    sigma: 0.02               # optional: accuracy of one reading, mm (1 sigma)
    sheet: Campaign 1         # optional: the sheet of an .xlsx file
    header_row: 3             # optional: the row of the column names (title rows above it)

    A key robcal does not know (a typo such as ``unit:`` or ``joint:``) is an error, so that no
    setting is silently left at its default.
    """
    where = str(path)
    return column_map_from_doc(read_map(path), where)


def column_map_from_doc(doc: Any, where: str, prefix: str = "") -> ColumnMap:
    """A :class:`ColumnMap` from a parsed column map (:func:`load_column_map`'s fields);
    ``where`` and ``prefix`` (e.g. ``"parts[0]."``) name it in messages."""
    if not isinstance(doc, dict):
        raise DataError(f"{where}: expected a mapping with 'columns' and 'units'")
    known_keys(doc, MAP_KEYS, where, prefix)
    cols = doc.get("columns", {}) or {}
    units = doc.get("units", {}) or {}
    for name, section, known in (("columns", cols, COLUMN_KEYS), ("units", units, UNIT_KEYS)):
        if not isinstance(section, dict):
            raise DataError(f"{where}: field '{prefix}{name}' must be a mapping of "
                            f"{', '.join(known)}")  # fmt: skip
        known_keys(section, known, where, f"{prefix}{name}.")
    joints = cols.get("joints")
    tcp = cols.get("tcp")
    if tcp is not None and (not isinstance(tcp, list) or len(tcp) != 3):
        raise DataError(f"{where}: field '{prefix}columns.tcp' must list three column names "
                        "(x, y, z)")  # fmt: skip
    position = cols.get("position")
    if position is not None and (not isinstance(position, list) or len(position) != 3):
        raise DataError(f"{where}: field '{prefix}columns.position' must list three column names")
    if joints is not None and not isinstance(joints, list):
        raise DataError(f"{where}: field '{prefix}columns.joints' must be a list of column names")
    return ColumnMap(
        joints=tuple(str(j) for j in joints) if joints else None,
        distance=str(cols.get("distance", "distance")),
        station=str(cols["station"]) if cols.get("station") else "station",
        tcp=(str(tcp[0]), str(tcp[1]), str(tcp[2])) if tcp else None,
        joint_unit=str(units.get("joints", "deg")),
        length_unit=str(units.get("length", "mm")),
        position=(str(position[0]), str(position[1]), str(position[2])) if position else None,
        decimal=str(doc.get("decimal", ".")),
        sigma=_sigma(doc.get("sigma"), where, prefix),
        sheet=None if doc.get("sheet") is None else str(doc["sheet"]),
        station_named=bool(cols.get("station")),
        header_row=_header_row(doc.get("header_row", 1), where, prefix),
    )


def _header_row(value: Any, where: str, prefix: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise DataError(f"{where}: field '{prefix}header_row' must be a row number of 1 or "
                        f"more, got {value!r}")  # fmt: skip
    return value


MAP_KEYS = ("columns", "units", "decimal", "sigma", "sheet", "header_row")
COLUMN_KEYS = ("joints", "distance", "station", "tcp", "position")
UNIT_KEYS = ("joints", "length")


def read_map(path: str | Path) -> Any:
    """A column-map YAML file's content (``{}`` when empty); a file that cannot be read or is
    not YAML is a one-line :class:`DataError` (the caller checks the fields)."""
    try:
        return yaml_text.load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise DataError(f"{path}: cannot read the column map ({exc})".replace("\n", " ")) from None


def known_keys(doc: dict[Any, Any], known: Sequence[str], where: str, prefix: str) -> None:
    """Refuse the first key of ``doc`` not in ``known`` with a :class:`DataError` naming it
    (``where``, ``prefix`` + key) and the closest known key; the column map, pose map and
    campaign readers share it."""
    for key in doc:
        if str(key) not in known:
            hint = _suggest(str(key), known)
            raise DataError(f"{where}: field '{prefix}{key}' is unknown"
                            + (f"; did you mean '{prefix}{hint}'?" if hint else "")
                            + f" (known: {', '.join(known)})")  # fmt: skip


def _sigma(value: Any, where: str, prefix: str = "") -> float | None:
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise DataError(f"{where}: field '{prefix}sigma' must be a number of mm, "
                        f"got {value!r}") from None  # fmt: skip


@dataclass(frozen=True)
class Dataset:
    """Poses and readings read from one measurement file.

    Attributes
    ----------
    path : str
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    distance : array of shape (n_poses,)
        Distance readings (mm); empty for a position file.
    station : array of shape (n_poses,)
        Index into ``station_labels`` for each reading.
    station_labels : tuple of str
    rows : array of shape (n_poses,)
        The row number of each pose in the file (header = row 1).
    columns : ColumnMap
        The columns used, with the joint columns resolved.
    tcp : array of shape (n_poses, 3), optional
        Controller TCP positions (mm).
    ignored : tuple of str
        Columns present in the file but not used (robcal's own :data:`TRUTH_COLUMNS` left
        out: they are expected there).
    positions : array of shape (n_poses, 3), optional
        Measured tool positions in the instrument frame (mm), for a position file.
    others : dict of str to array of str
        The cells of the columns not read (the ignored ones and the truth columns) as text,
        for splits by column (``--split column:NAME``).
    derived : dict of str to array
        Per-pose quantities computed from the whole file in row order before any pose is
        left out (a joint block's ``row_data``: joint velocities, motion directions), each
        with the poses along its first axis; carried by :meth:`select`.
    segment : array of shape (n_poses,), optional
        Index into ``segment_labels`` of each pose's run (``--segments``,
        :mod:`robcal.segments`): each run gets its own reading offset or instrument pose.
    segment_labels : tuple of str
        ``""`` for the first run, then the file row where each later run starts.
    """

    path: str
    q: FloatArray
    distance: FloatArray
    station: NDArray[np.intp]
    station_labels: tuple[str, ...]
    rows: NDArray[np.intp]
    columns: ColumnMap
    tcp: FloatArray | None = None
    ignored: tuple[str, ...] = field(default=())
    positions: FloatArray | None = None
    others: dict[str, NDArray[np.str_]] = field(default_factory=dict)
    derived: dict[str, FloatArray] = field(default_factory=dict)
    segment: NDArray[np.intp] | None = None
    segment_labels: tuple[str, ...] = ()

    @property
    def n_poses(self) -> int:
        """Number of poses (rows)."""
        return int(self.q.shape[0])

    @property
    def kind(self) -> str:
        """``"distance"`` or ``"position"``."""
        return "distance" if self.positions is None else "position"

    def select(self, keep: NDArray[np.bool_] | NDArray[np.intp]) -> Dataset:
        """The poses ``keep`` (boolean mask or indices)."""
        return Dataset(
            self.path,
            self.q[keep],
            self.distance[keep] if self.distance.size else self.distance,
            self.station[keep],
            self.station_labels,
            self.rows[keep],
            self.columns,
            None if self.tcp is None else self.tcp[keep],
            self.ignored,
            None if self.positions is None else self.positions[keep],
            {k: v[keep] for k, v in self.others.items()},
            {k: v[keep] for k, v in self.derived.items()},
            None if self.segment is None else self.segment[keep],
            self.segment_labels,
        )

    def groups(self, column: str) -> NDArray[np.intp]:
        """One group index per pose from the values of ``column`` (the station column or an
        ignored one).

        Raises
        ------
        DataError
            When the file has no such column, listing the ones it has.
        """
        if column == self.columns.station:
            return self.station
        if column not in self.others:
            have = [self.columns.station] if self.columns.station else []
            can = ", ".join(have + list(self.others)) or "none"
            raise DataError(f"{self.path}: --split column:{column}: no such column; columns "
                            f"that can split: {can}")  # fmt: skip
        _, inverse = np.unique(self.others[column], return_inverse=True)
        return np.asarray(inverse.reshape(-1), dtype=np.intp)


def _joint_columns(columns: Sequence[str]) -> dict[str, dict[int, list[str]]]:
    """For each naming convention with a column in ``columns``: joint number -> columns."""
    out: dict[str, dict[int, list[str]]] = {}
    for pattern in JOINT_PATTERNS:
        regex = re.compile(pattern.format(r"([1-9][0-9]*)"))
        for c in columns:
            match = regex.fullmatch(c.strip().lower())
            if match:
                out.setdefault(pattern, {}).setdefault(int(match.group(1)), []).append(c)
    return out


def _find_joints(columns: Sequence[str], n_joints: int, where: str) -> tuple[str, ...]:
    conventions = _joint_columns(columns)
    fix = "name the joint columns with --joints or a column map"
    if not conventions:
        raise DataError(
            f"{where}: no joint columns found; expected columns j1..j{n_joints} (or q1.., "
            f"joint_1..), or {fix}"
        )
    if len(conventions) > 1:
        sets = [", ".join(c for k in sorted(v) for c in v[k]) for v in conventions.values()]
        raise DataError(f"{where}: joint columns of two naming conventions: "
                        + " and ".join(f"({s})" for s in sets)
                        + f"; {fix}")  # fmt: skip
    found = next(iter(conventions.values()))
    for k, names in sorted(found.items()):
        if len(names) > 1:
            raise DataError(f"{where}: columns {' and '.join(repr(c) for c in names)} both name "
                            f"joint {k}; {fix}")  # fmt: skip
    listed = ", ".join(found[k][0] for k in sorted(found))
    missing = [k for k in range(1, n_joints + 1) if k not in found]
    if missing and max(found) > missing[0]:  # a gap: a joint in the middle has no column
        looked = ", ".join(p.format(missing[0]) for p in JOINT_PATTERNS)
        more = f" (and joint {', '.join(str(k) for k in missing[1:])})" if missing[1:] else ""
        raise DataError(f"{where}: no column for joint {missing[0]} (looked for {looked}, in any "
                        f"case){more}; found {listed}")  # fmt: skip
    if len(found) != n_joints:
        absent = f"; no column for joint {missing[0]}" if len(missing) == 1 else ""
        raise DataError(
            f"{where}: found {len(found)} joint columns ({listed}) but the robot "
            f"has {n_joints} joints{absent}; {fix}"
        )
    return tuple(found[k][0] for k in range(1, n_joints + 1))


def table_of(p: Path, cmap: ColumnMap) -> tuple[Any, list[str]]:
    """The table of ``p`` and its column names, stripped (``"distance "`` is the distance
    column); a header without rows below it is refused."""

    def is_header(cells: list[str]) -> bool:
        if cmap.joints:
            return all(j.strip() in cells for j in cmap.joints)
        return any(len(found) > 1 for found in _joint_columns(cells).values())

    table = read_table(p, cmap.sheet, cmap.header_row, is_header)
    names = [str(c).strip() for c in table.columns]
    table.columns = names
    if len(table) == 0:
        raise DataError(f"{p}: the table has no rows: a header (row {cmap.header_row}) and no "
                        "data rows below it")  # fmt: skip
    return table, names


def joint_names(
    names: Sequence[str], n_joints: int, cmap: ColumnMap, where: str
) -> tuple[str, ...]:
    """The joint columns: named by ``cmap`` or found by the naming convention."""
    joints = cmap.joints or _find_joints(names, n_joints, where)
    if len(joints) != n_joints:
        raise DataError(f"{where}: {len(joints)} joint columns named ({', '.join(joints)}) but "
                        f"the robot has {n_joints} joints")  # fmt: skip
    return tuple(joints)


def _named_station(cmap: ColumnMap) -> list[str]:
    """The station column, if it must be in the file."""
    return [cmap.station] if cmap.station is not None and cmap.station_required else []


def _station_column(names: Sequence[str], cmap: ColumnMap, where: str) -> str | None:
    """The station column of the file, or None; a default ``station`` spelt otherwise (e.g.
    ``Station``) is refused rather than read as one station."""
    if cmap.station == "station" and not cmap.station_required and "station" not in names:
        like = _suggest("station", names)
        if like is not None and like.strip().lower() == "station":
            raise DataError(f"{where}: no column 'station', but {like!r} looks like one; name it "
                            f"with --station {like.strip()!r} (or 'columns: {{station: ...}}' "
                            "in a column map)")  # fmt: skip
    return cmap.station if cmap.station in names else None


def _stations(
    table: Any, column: str | None, where: str
) -> tuple[tuple[str, ...], NDArray[np.intp]]:
    """The station labels (in natural order) and each row's index into them; without a
    station column one station labelled ``""``."""
    if column is None:
        return ("",), np.zeros(len(table), dtype=np.intp)
    labels_raw = [str(v).strip() for v in table[column]]
    for i, lab in enumerate(labels_raw):
        if lab == "" or lab.lower() == "nan":
            raise DataError(f"{where} row {_row_numbers(table)[i]}, column '{column}': "
                            "missing station label")  # fmt: skip
    labels = tuple(sorted(set(labels_raw), key=_natural))
    return labels, np.array([labels.index(v) for v in labels_raw], dtype=np.intp)


def read_dataset(path: str | Path, n_joints: int, columns: ColumnMap | None = None) -> Dataset:
    """Read a measurement file (CSV, XLSX or Parquet).

    Parameters
    ----------
    path : file path
    n_joints : int
        The robot's joint count (the joint columns must match it).
    columns : ColumnMap, optional
        Default: the naming convention, degrees and millimetres.

    Returns
    -------
    Dataset
        Values converted to rad and mm. Only reading is checked here (missing, non-numeric,
        joint count); :func:`robcal.checks.check_dataset` checks the values against a robot.
    """
    cmap = columns or ColumnMap()
    p = Path(path)
    where = str(p)
    table, names = table_of(p, cmap)
    joints = joint_names(names, n_joints, cmap, where)
    readings = list(cmap.position) if cmap.position else [cmap.distance]
    wanted = [*joints, *readings, *(cmap.tcp or ())]
    require_columns(names, [*wanted, *_named_station(cmap)], where)
    station_col = _station_column(names, cmap, where)
    angle = ANGLE_UNITS[cmap.joint_unit]
    length = LENGTH_UNITS[cmap.length_unit]
    cmap = replace(cmap, decimal=decimal_mark(table, wanted, cmap.decimal))

    def column(name: str, unit: str) -> FloatArray:
        return numbers(table, name, where, unit, cmap.decimal)

    q = np.stack([column(c, cmap.joint_unit) for c in joints], axis=1) * angle
    positions = None
    if cmap.position:
        positions = np.stack([column(c, cmap.length_unit) for c in cmap.position], 1) * length
        distance = np.zeros(0)
    else:
        distance = column(cmap.distance, cmap.length_unit) * length
    tcp = None
    if cmap.tcp:
        tcp = np.stack([column(c, cmap.length_unit) for c in cmap.tcp], 1) * length
    labels, station = _stations(table, station_col, where)
    used = {*wanted, *([station_col] if station_col else [])}
    resolved = replace(cmap, joints=tuple(joints), station=station_col)
    others = [c for c in names if c not in used]
    ignored = tuple(c for c in others if c not in TRUTH_COLUMNS)
    return Dataset(
        path=where,
        q=q,
        distance=distance,
        station=station,
        station_labels=labels,
        rows=_row_numbers(table),
        columns=resolved,
        tcp=tcp,
        ignored=ignored,
        positions=positions,
        others={c: np.array([str(v).strip() for v in table[c]]) for c in others},
    )


def _natural(text: str) -> tuple[Any, ...]:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text))


@dataclass(frozen=True)
class Poses:
    """The joint configurations of a measurement plan (``poses.csv``), and which station reads
    each one; no readings.

    Attributes
    ----------
    path : str
    q : array of shape (n_poses, n_joints)
        Joint angles (rad), in file order.
    station : array of shape (n_poses,)
        Index into ``station_labels`` for each pose.
    station_labels : tuple of str
        In natural order (``A``, ``B``, ``S2``, ``S10``); ``("",)`` when the file has no station
        column (one station).
    rows : array of shape (n_poses,)
        The row number of each pose in the file (header = row 1).
    ignored : tuple of str
        Columns present in the file but not used (``pose``, ``x_mm``, ``distance``, ...).
    """

    path: str
    q: FloatArray
    station: NDArray[np.intp]
    station_labels: tuple[str, ...]
    rows: NDArray[np.intp]
    ignored: tuple[str, ...] = field(default=())

    @property
    def n_poses(self) -> int:
        """Number of poses (rows)."""
        return int(self.q.shape[0])


def read_poses(path: str | Path, n_joints: int, columns: ColumnMap | None = None) -> Poses:
    """Read a poses file (CSV, XLSX or Parquet): joint configurations to measure at.

    The columns follow :func:`read_dataset`'s conventions (joint columns ``j1..jN`` or another
    naming convention, or named by ``columns``; an optional ``station`` column; ``joint_unit``,
    ``decimal`` and ``sheet`` of ``columns``), but no reading is needed: a ``distance`` column,
    like a ``pose`` number or the planned tool point ``x_mm, y_mm, z_mm``, is not read (listed in
    :attr:`Poses.ignored`). The distance, position and TCP fields of ``columns`` are not used.

    Parameters
    ----------
    path : file path
    n_joints : int
        The robot's joint count (the joint columns must match it).
    columns : ColumnMap, optional
        Default: the naming convention, degrees.

    Returns
    -------
    Poses
        Joint angles in rad.

    Raises
    ------
    DataError
        For an empty file or table, missing joint columns, a missing or non-numeric joint value
        or a missing station label (naming the file, the row and the column).
    """
    cmap = columns or ColumnMap()
    p = Path(path)
    where = str(p)
    table, names = table_of(p, cmap)
    joints = joint_names(names, n_joints, cmap, where)
    require_columns(names, [*joints, *_named_station(cmap)], where)
    station_col = _station_column(names, cmap, where)
    angle = ANGLE_UNITS[cmap.joint_unit]
    decimal = decimal_mark(table, joints, cmap.decimal)
    q = np.stack([numbers(table, c, where, cmap.joint_unit, decimal) for c in joints], axis=1)
    labels, station = _stations(table, station_col, where)
    used = {*joints, *([station_col] if station_col else [])}
    return Poses(
        path=where,
        q=q * angle,
        station=station,
        station_labels=labels,
        rows=_row_numbers(table),
        ignored=tuple(c for c in names if c not in used),
    )


def read_plan_anchors(path: str | Path) -> dict[str, tuple[float, float, float]] | None:
    """The planned anchor of each draw-wire station from a plan's ``plan.json``.

    Reads the field ``anchors_mm``, ``{"A": [x, y, z], ...}`` (mm, robot base frame).

    Returns
    -------
    dict of str to 3 floats, or None
        Station label -> anchor (mm); None when the plan has no ``anchors_mm``.

    Raises
    ------
    DataError
        For a file that cannot be read or is not a JSON object (or names a key twice), a plan
        whose ``instrument`` is not ``"drawwire"``, or an ``anchors_mm`` that is not a mapping
        of labels to three finite numbers.
    """
    where = str(path)

    def unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        doc: dict[str, Any] = {}
        for key, value in pairs:
            if key in doc:
                raise DataError(f"{where}: key {key!r} appears twice in one object")
            doc[key] = value
        return doc

    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"), object_pairs_hook=unique)
    except OSError as exc:
        raise DataError(f"{where}: cannot read the plan ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"{where}: not a JSON file ({exc})".replace("\n", " ")) from None
    if not isinstance(doc, dict):
        raise DataError(f"{where}: expected a JSON object with 'anchors_mm' and 'instrument'")
    instrument = doc.get("instrument")
    if instrument is not None and instrument != "drawwire":
        raise DataError(f"{where}: field 'instrument' is {instrument!r}; draw-wire stations "
                        "and their anchors belong to a 'drawwire' plan")  # fmt: skip
    if "anchors_mm" not in doc:
        return None
    anchors = doc["anchors_mm"]
    if not isinstance(anchors, dict) or not anchors:
        raise DataError(f"{where}: field 'anchors_mm' must map each station label to its anchor "
                        f"[x, y, z] in mm, got {anchors!r}")  # fmt: skip
    out: dict[str, tuple[float, float, float]] = {}
    for label, value in anchors.items():
        ok = isinstance(value, list) and len(value) == 3
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if not ok or not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
            raise DataError(f"{where}: field 'anchors_mm.{label}' must be three numbers "
                            f"[x, y, z] in mm, got {value!r}")  # fmt: skip
        out[str(label).strip()] = (float(value[0]), float(value[1]), float(value[2]))
    return out


def write_dataset(
    path: str | Path,
    q: FloatArray,
    distance: FloatArray,
    station_labels: Sequence[str] | None = None,
    joint_unit: str = "deg",
    extra: dict[str, FloatArray] | None = None,
) -> Path:
    """Write poses and readings in robcal's default convention (j1..jN, distance in mm).

    The format follows the suffix: ``.csv``, ``.xlsx`` or ``.parquet``.
    """
    import pandas as pd

    p = Path(path)
    kind = FORMATS.get(p.suffix.lower())
    if kind is None:
        raise DataError(f"{p}: unknown file type {p.suffix!r}; expected .csv, .xlsx or .parquet")
    factor = 1.0 / ANGLE_UNITS[joint_unit]
    data: dict[str, Any] = {f"j{k + 1}": q[:, k] * factor for k in range(q.shape[1])}
    data["distance"] = distance
    if station_labels is not None:
        data["station"] = list(station_labels)
    for name, values in (extra or {}).items():
        data[name] = values
    frame = pd.DataFrame(data)
    return write_table(frame, p, kind)


@dataclass(frozen=True)
class Targets:
    """What a robot should reach: joint programs, tool positions, or positions with start joints.

    Attributes
    ----------
    q : array (n, n_joints) of rad, optional
        Joint programs (the nominal model maps them to targets), or the start of the search when
        ``positions`` are given too.
    positions : array (n, 3) of mm, optional
        Desired tool positions, columns ``x, y, z``.
    rows : array (n,)
        Row numbers in the file (header = 1).
    others : dict of str to list
        The file's other columns (a program's name, a comment), cell by cell as read, so that
        what is written beside the corrected joints can carry them.
    """

    q: FloatArray | None
    positions: FloatArray | None
    rows: NDArray[np.intp]
    others: dict[str, list[object]] = field(default_factory=dict)


def read_targets(
    path: str | Path,
    n_joints: int,
    joint_unit: str = "deg",
    length_unit: str = "mm",
    sheet: str | None = None,
) -> Targets:
    """Read a targets file: columns ``x, y, z`` (positions) and/or joint columns ``j1..jN``
    (``sheet``: the sheet of an .xlsx file, needed when more than one holds data)."""
    p = Path(path)
    where = str(p)
    cmap = ColumnMap(joint_unit=joint_unit, length_unit=length_unit)
    table = read_table(p, sheet)
    names = [str(c).strip() for c in table.columns]  # "distance " is the distance column
    table.columns = names
    if len(table) == 0:
        raise DataError(f"{where}: the table has no rows")
    has_xyz = all(c in names for c in ("x", "y", "z"))
    some_joints = bool(_joint_columns(names))
    try:
        joints = _find_joints(names, n_joints, where)
    except DataError:
        if some_joints:  # joint columns, but not the robot's number of them: never drop them
            raise
        if not has_xyz:
            raise DataError(
                f"{where}: expected tool positions in columns x, y, z ({length_unit}) "
                f"or joint programs in columns j1..j{n_joints} ({joint_unit})"
            ) from None
        joints = ()
    q = None
    if joints:
        q = np.stack([numbers(table, c, where, joint_unit) for c in joints], 1)
        q = q * ANGLE_UNITS[cmap.joint_unit]
    positions = None
    if has_xyz:
        positions = np.stack([numbers(table, c, where, length_unit) for c in "xyz"], 1)
        positions = positions * LENGTH_UNITS[cmap.length_unit]
    used = set(joints) | ({"x", "y", "z"} if has_xyz else set())
    others = {c: table[c].tolist() for c in names if c not in used}
    return Targets(q, positions, _row_numbers(table), others)
