"""Measurement files: CSV, Excel (.xlsx) and Parquet tables of joint angles and distances.

One row is one pose. Columns are chosen by name (:class:`ColumnMap`); by default robcal looks for
joint columns ``j1..jN`` (or ``q1..qN``, ``joint_1..joint_N``, ``joint1..jointN``), a ``distance``
column, an optional ``station`` column (which draw-wire station took the reading) and optional
controller TCP columns ``tcp_x, tcp_y, tcp_z``. Units are declared, never guessed: joints in
``deg`` (default) or ``rad``, lengths in ``mm`` (default) or ``m``. Other columns are listed as
ignored.

Rows are reported as a spreadsheet shows them: the header is row 1, the first pose row 2.
Every problem raises :class:`~robcal.errors.DataError` naming the file, the row and the column.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from robcal.errors import DataError

FloatArray = NDArray[np.float64]

JOINT_PATTERNS = (r"j{}", r"q{}", r"joint_{}", r"joint{}", r"a{}")
ANGLE_UNITS = {"deg": np.pi / 180.0, "rad": 1.0}
LENGTH_UNITS = {"mm": 1.0, "m": 1000.0}
FORMATS = {".csv": "csv", ".txt": "csv", ".xlsx": "xlsx", ".parquet": "parquet", ".pq": "parquet"}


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
        used only if the file has such a column.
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
        The sheet of a spreadsheet (.xlsx) to read.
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

    def __post_init__(self) -> None:
        if self.sigma is not None and not (np.isfinite(self.sigma) and self.sigma > 0):
            raise DataError(f"the reading sigma must be a positive number of mm, got {self.sigma}")
        if self.joint_unit not in ANGLE_UNITS:
            raise DataError(f"joint unit {self.joint_unit!r} is unknown; expected deg or rad")
        if self.length_unit not in LENGTH_UNITS:
            raise DataError(f"length unit {self.length_unit!r} is unknown; expected mm or m")
        if self.decimal not in (".", ","):
            raise DataError(f"decimal mark {self.decimal!r} is unknown; expected . or ,")


def load_column_map(path: str | Path) -> ColumnMap:
    """A :class:`ColumnMap` from a small YAML file::

    columns:
      joints: [A1, A2, A3, A4, A5, A6]
      distance: wire_mm
      station: station        # optional
      tcp: [X, Y, Z]          # optional
    units: {joints: deg, length: mm}
    sigma: 0.02               # optional: accuracy of one reading, mm (1 sigma)
    """
    where = str(path)
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise DataError(f"{where}: cannot read the column map ({exc})".replace("\n", " ")) from None
    if not isinstance(doc, dict):
        raise DataError(f"{where}: expected a mapping with 'columns' and 'units'")
    cols = doc.get("columns", {}) or {}
    units = doc.get("units", {}) or {}
    joints = cols.get("joints")
    tcp = cols.get("tcp")
    if tcp is not None and (not isinstance(tcp, list) or len(tcp) != 3):
        raise DataError(f"{where}: field 'columns.tcp' must list three column names (x, y, z)")
    position = cols.get("position")
    if position is not None and (not isinstance(position, list) or len(position) != 3):
        raise DataError(f"{where}: field 'columns.position' must list three column names")
    if joints is not None and not isinstance(joints, list):
        raise DataError(f"{where}: field 'columns.joints' must be a list of column names")
    return ColumnMap(
        joints=tuple(str(j) for j in joints) if joints else None,
        distance=str(cols.get("distance", "distance")),
        station=str(cols["station"]) if cols.get("station") else "station",
        tcp=(str(tcp[0]), str(tcp[1]), str(tcp[2])) if tcp else None,
        joint_unit=str(units.get("joints", "deg")),
        length_unit=str(units.get("length", "mm")),
        position=(str(position[0]), str(position[1]), str(position[2])) if position else None,
        decimal=str(doc.get("decimal", ".")),
        sigma=_sigma(doc.get("sigma"), where),
    )


def _sigma(value: Any, where: str) -> float | None:
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise DataError(f"{where}: field 'sigma' must be a number of mm, got {value!r}") from None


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
        Columns present in the file but not used.
    positions : array of shape (n_poses, 3), optional
        Measured tool positions in the instrument frame (mm), for a position file.
    others : dict of str to array of str
        The ignored columns' cells as text, for splits by column (``--split column:NAME``).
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


def _read_table(path: Path) -> Any:
    import pandas as pd

    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise DataError(
            f"{path}: unknown file type {path.suffix!r}; expected .csv, .xlsx or .parquet"
        )
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    try:
        if kind == "csv":
            # sep=None: pandas sniffs ',' or ';' (files with decimal commas use ';').
            return pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True,
                               sep=None, engine="python")  # fmt: skip
        if kind == "xlsx":
            return pd.read_excel(path, dtype=object)
        return pd.read_parquet(path)
    except Exception as exc:  # the reader's own message, on one line
        raise DataError(f"{path}: cannot read the table ({exc})".replace("\n", " ")) from None


def _find_joints(columns: Sequence[str], n_joints: int, where: str) -> tuple[str, ...]:
    lower = {c.strip().lower(): c for c in columns}
    for pattern in JOINT_PATTERNS:
        found = []
        k = 1
        while pattern.format(k) in lower:
            found.append(lower[pattern.format(k)])
            k += 1
        if found:
            if len(found) != n_joints:
                raise DataError(
                    f"{where}: found {len(found)} joint columns ({', '.join(found)}) but the robot "
                    f"has {n_joints} joints; name the joint columns with --joints or a column map"
                )
            return tuple(found)
    raise DataError(
        f"{where}: no joint columns found; expected columns j1..j{n_joints} (or q1.., joint_1..), "
        "or name them with --joints or a column map"
    )


def _numbers(table: Any, column: str, where: str, unit: str, decimal: str = ".") -> FloatArray:
    """Column ``column`` as floats; missing or non-numeric cells raise with row and column."""
    import pandas as pd

    raw = table[column]
    if decimal == ",":
        raw = raw.astype(str).str.replace(",", ".", regex=False)
    values: FloatArray = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=np.float64)
    for i in np.flatnonzero(~np.isfinite(values)):
        cell = raw.iloc[i]
        text = "" if cell is None else str(cell).strip()
        row = int(i) + 2
        if text == "" or text.lower() in ("nan", "na", "n/a", "none", "null"):
            raise DataError(f"{where} row {row}, column '{column}': missing value; "
                            f"expected a number in {unit}")  # fmt: skip
        raise DataError(f"{where} row {row}, column '{column}': {text!r} is not a number; "
                        f"expected a number in {unit}")  # fmt: skip
    return values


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
    table = _read_table(p)
    names = [str(c) for c in table.columns]
    table.columns = names
    if len(table) == 0:
        raise DataError(f"{where}: the table has no rows")
    joints = cmap.joints or _find_joints(names, n_joints, where)
    if len(joints) != n_joints:
        raise DataError(f"{where}: {len(joints)} joint columns named ({', '.join(joints)}) but "
                        f"the robot has {n_joints} joints")  # fmt: skip
    readings = list(cmap.position) if cmap.position else [cmap.distance]
    wanted = [*joints, *readings, *(cmap.tcp or ())]
    missing = [c for c in wanted if c not in names]
    if missing:
        raise DataError(f"{where}: missing column(s) {', '.join(missing)}; "
                        f"the file has {', '.join(names)}")  # fmt: skip
    angle = ANGLE_UNITS[cmap.joint_unit]
    length = LENGTH_UNITS[cmap.length_unit]

    def column(name: str, unit: str) -> FloatArray:
        return _numbers(table, name, where, unit, cmap.decimal)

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
    station_col = cmap.station if cmap.station in names else None
    if station_col is not None:
        labels_raw = [str(v).strip() for v in table[station_col]]
        for i, lab in enumerate(labels_raw):
            if lab == "" or lab.lower() == "nan":
                raise DataError(f"{where} row {i + 2}, column '{station_col}': missing station "
                                "label")  # fmt: skip
        labels = tuple(sorted(set(labels_raw), key=_natural))
        station = np.array([labels.index(v) for v in labels_raw], dtype=np.intp)
    else:
        labels = ("",)
        station = np.zeros(len(table), dtype=np.intp)
    used = {*wanted, *([station_col] if station_col else [])}
    resolved = ColumnMap(tuple(joints), cmap.distance, station_col, cmap.tcp, cmap.joint_unit,
                         cmap.length_unit, cmap.position, cmap.decimal, cmap.sigma,
                         cmap.sheet)  # fmt: skip
    ignored = tuple(c for c in names if c not in used)
    return Dataset(
        path=where,
        q=q,
        distance=distance,
        station=station,
        station_labels=labels,
        rows=np.arange(2, len(table) + 2, dtype=np.intp),
        columns=resolved,
        tcp=tcp,
        ignored=ignored,
        positions=positions,
        others={c: np.array([str(v).strip() for v in table[c]]) for c in ignored},
    )


def _natural(text: str) -> tuple[Any, ...]:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text))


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
    if kind == "csv":
        frame.to_csv(p, index=False, float_format="%.10g")
    elif kind == "xlsx":
        frame.to_excel(p, index=False)
    else:
        frame.to_parquet(p, index=False)
    return p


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
    """

    q: FloatArray | None
    positions: FloatArray | None
    rows: NDArray[np.intp]


def read_targets(
    path: str | Path, n_joints: int, joint_unit: str = "deg", length_unit: str = "mm"
) -> Targets:
    """Read a targets file: columns ``x, y, z`` (positions) and/or joint columns ``j1..jN``."""
    p = Path(path)
    where = str(p)
    cmap = ColumnMap(joint_unit=joint_unit, length_unit=length_unit)
    table = _read_table(p)
    names = [str(c) for c in table.columns]
    table.columns = names
    if len(table) == 0:
        raise DataError(f"{where}: the table has no rows")
    has_xyz = all(c in names for c in ("x", "y", "z"))
    lower = {c.strip().lower() for c in names}
    some_joints = any(pattern.format(1) in lower for pattern in JOINT_PATTERNS)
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
        q = np.stack([_numbers(table, c, where, joint_unit) for c in joints], 1)
        q = q * ANGLE_UNITS[cmap.joint_unit]
    positions = None
    if has_xyz:
        positions = np.stack([_numbers(table, c, where, length_unit) for c in "xyz"], 1)
        positions = positions * LENGTH_UNITS[cmap.length_unit]
    return Targets(q, positions, np.arange(2, len(table) + 2, dtype=np.intp))
