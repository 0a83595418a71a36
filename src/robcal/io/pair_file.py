"""Ballbar and pair-distance files: one row per pair of poses and the length measured between
their tool points.

A pair file is a measurement table (CSV, XLSX or Parquet, the conventions of
:mod:`robcal.io.dataset`: header = row 1, errors naming the file, the row and the column). Each
row gives the pair's two poses in one of two ways:

- **joint values**: columns ``a_j1..a_jN`` and ``b_j1..b_jN`` (deg by default; other names with
  :attr:`PairColumns.a_joints` / :attr:`PairColumns.b_joints`). ``robcal plan --instrument
  ballbar`` writes a ``poses.csv`` of this shape (``pair, a_j1.., b_j1.., a_x_mm.., b_x_mm..,
  length_mm``): with the measured length in ``length_mm`` it is a pair file; the planned tool
  points and the pair number are not read.
- **pose numbers**: columns ``a_pose`` and ``b_pose`` naming poses of a poses file
  (:attr:`PairColumns.poses`, read by :func:`robcal.io.dataset.read_poses`): the value of its
  ``pose`` column when it has one, else the pose's row number there (header = row 1).

The length is the ``length_mm`` column (mm by default, ``length_unit`` ``m``). A pair whose two
poses are the same, or a length that is not positive, is refused with its row;
:func:`robcal.sanity.check_pair_lengths` refuses lengths whose scale the robot cannot produce
(metres read as mm).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.io.dataset import ANGLE_UNITS, LENGTH_UNITS, ColumnMap, read_poses, table_of
from robcal.io.tables import numbers as column_numbers
from robcal.io.tables import require_columns, row_numbers
from robcal.measurements.pair_distance import SIGMA_MM

FloatArray = NDArray[np.float64]

#: Stated accuracy of one ballbar reading (mm, 1 sigma) when none is given: the registry's
#: (:mod:`robcal.instruments.ballbar`, from :data:`robcal.measurements.pair_distance.SIGMA_MM`).
PAIR_SIGMA = SIGMA_MM
#: The column of each pair's temperature of the arm (deg C), read when present (the thermal
#: block's column, :data:`robcal.problems.thermal.TEMPERATURE`).
TEMPERATURE_COLUMN = "temperature_c"


@dataclass(frozen=True)
class PairColumns:
    """Which columns of a pair file hold what, and in which units.

    Attributes
    ----------
    a_joints, b_joints : tuple of str, optional
        The two poses' joint columns in joint order; default ``a_j1..a_jN`` and ``b_j1..b_jN``.
    length : str
        The measured length.
    a_pose, b_pose : str
        The pose-number columns, read instead of joint columns when ``poses`` is given.
    poses : str or Path, optional
        The poses file the pose numbers refer to.
    pose_joints : tuple of str, optional
        The joint columns of the poses file (default: its naming convention, ``j1..jN``).
    joint_unit : {"deg", "rad"}
    length_unit : {"mm", "m"}
    decimal : {".", ","}
    sheet : str, optional
    sigma : float, optional
        Stated accuracy of one length (mm, 1 sigma); default :data:`PAIR_SIGMA`.
    """

    a_joints: tuple[str, ...] | None = None
    b_joints: tuple[str, ...] | None = None
    length: str = "length_mm"
    a_pose: str = "a_pose"
    b_pose: str = "b_pose"
    poses: str | Path | None = None
    pose_joints: tuple[str, ...] | None = None
    joint_unit: str = "deg"
    length_unit: str = "mm"
    decimal: str = "."
    sheet: str | None = None
    sigma: float | None = None

    def __post_init__(self) -> None:
        ColumnMap(joint_unit=self.joint_unit, length_unit=self.length_unit, decimal=self.decimal,
                  sigma=self.sigma)  # fmt: skip


@dataclass(frozen=True)
class PairDataset:
    """Pairs of poses and the lengths measured between their tool points.

    Attributes
    ----------
    path : str
    q : array (n_poses, n_joints)
        Every pose a pair uses (rad).
    pairs : array (n_pairs, 2)
        Indices into ``q`` of each pair's two poses.
    length : array (n_pairs,)
        Measured lengths (mm).
    rows : array (n_pairs,)
        The row number of each pair in the file (header = row 1).
    columns : PairColumns
    sigma : float
        Stated accuracy of one length (mm).
    ignored : tuple of str
        Columns in the file that were not read.
    temperature_c : array (n_poses,), optional
        Each pose's temperature of the arm (deg C): its pair's ``temperature_c`` cell (a pose
        that several pairs use: the first one's), or a campaign part's key.
    """

    path: str
    q: FloatArray
    pairs: NDArray[np.intp]
    length: FloatArray
    rows: NDArray[np.intp]
    columns: PairColumns
    sigma: float = PAIR_SIGMA
    ignored: tuple[str, ...] = field(default=())
    temperature_c: FloatArray | None = None

    @property
    def n_pairs(self) -> int:
        """Number of pairs (rows)."""
        return int(self.pairs.shape[0])

    def select(self, keep: NDArray[np.intp] | NDArray[np.bool_]) -> PairDataset:
        """The pairs ``keep`` (indices or mask), with only the poses they use."""
        pairs = self.pairs[keep]
        used, inverse = np.unique(pairs, return_inverse=True)
        temps = None if self.temperature_c is None else self.temperature_c[used]
        return replace(self, q=self.q[used], pairs=inverse.reshape(-1, 2).astype(np.intp),
                       length=self.length[keep], rows=self.rows[keep],
                       temperature_c=temps)  # fmt: skip


def read_pair_file(
    path: str | Path, n_joints: int, columns: PairColumns | None = None
) -> PairDataset:
    """Read a ballbar / pair-distance file (CSV, XLSX or Parquet).

    Parameters
    ----------
    path : file path
    n_joints : int
        The robot's joint count.
    columns : PairColumns, optional
        Default: ``a_j1..``, ``b_j1..`` and ``length_mm``, degrees and millimetres.

    Raises
    ------
    DataError
        A missing column (with a near name suggested), a missing or non-numeric cell, a pose
        number the poses file does not have, a pair of one pose with itself or a length that is
        not positive: naming the file, the row and the column.
    """
    cols = columns or PairColumns()
    p = Path(path)
    where = str(p)
    cmap = ColumnMap(decimal=cols.decimal, sheet=cols.sheet)
    table, names = table_of(p, cmap)
    rows = row_numbers(table)

    def column(name: str, unit: str) -> FloatArray:
        return column_numbers(table, name, where, unit, cols.decimal)

    if cols.poses is not None:
        used = [cols.a_pose, cols.b_pose, cols.length]
        require_columns(names, used, where)
        q, pairs = _by_pose_number(table, cols, n_joints, where, rows)
    else:
        a = cols.a_joints or tuple(f"a_j{k + 1}" for k in range(n_joints))
        b = cols.b_joints or tuple(f"b_j{k + 1}" for k in range(n_joints))
        for side, given in (("a", a), ("b", b)):
            if len(given) != n_joints:
                raise DataError(f"{where}: {len(given)} joint columns named for pose {side} "
                                f"({', '.join(given)}) but the robot has {n_joints} "
                                "joints")  # fmt: skip
        used = [*a, *b, cols.length]
        require_columns(names, used, where)
        angle = ANGLE_UNITS[cols.joint_unit]
        qa = np.stack([column(c, cols.joint_unit) for c in a], axis=1) * angle
        qb = np.stack([column(c, cols.joint_unit) for c in b], axis=1) * angle
        same = np.flatnonzero(np.all(qa == qb, axis=1))
        if same.size:
            raise DataError(f"{where} row {int(rows[same[0]])}, columns {a[0]}.. and {b[0]}..: "
                            "both poses of the pair are the same, so the bar reads no length "
                            "between them")  # fmt: skip
        n = qa.shape[0]
        q = np.concatenate([qa, qb])
        pairs = np.stack([np.arange(n), n + np.arange(n)], axis=1).astype(np.intp)
    length = column(cols.length, cols.length_unit) * LENGTH_UNITS[cols.length_unit]
    bad = np.flatnonzero(~(length > 0))
    if bad.size:
        raise DataError(f"{where} row {int(rows[bad[0]])}, column {cols.length!r}: a length "
                        f"must be positive, got {length[bad[0]]:g} mm")  # fmt: skip
    temps = None
    if TEMPERATURE_COLUMN in names:
        used.append(TEMPERATURE_COLUMN)
        per_pair = column(TEMPERATURE_COLUMN, "deg C")
        temps = np.full(q.shape[0], float(np.mean(per_pair)))  # poses no pair uses: any
        for end in (1, 0):  # a pose several pairs use takes its first pair's temperature
            temps[pairs[::-1, end]] = per_pair[::-1]
    return PairDataset(
        path=where,
        q=q,
        pairs=pairs,
        length=length,
        rows=rows,
        columns=cols,
        sigma=PAIR_SIGMA if cols.sigma is None else float(cols.sigma),
        ignored=tuple(c for c in names if c not in set(used)),
        temperature_c=temps,
    )


def _by_pose_number(
    table: object, cols: PairColumns, n_joints: int, where: str, rows: NDArray[np.intp]
) -> tuple[FloatArray, NDArray[np.intp]]:
    """The poses file's configurations and each row's pair of indices into them."""
    assert cols.poses is not None
    poses = read_poses(cols.poses, n_joints, ColumnMap(joints=cols.pose_joints,
                                                       joint_unit=cols.joint_unit))  # fmt: skip
    number_col = "pose" if "pose" in poses.ignored else None
    if number_col is not None:
        ptable, _ = table_of(Path(cols.poses), ColumnMap())
        numbers = column_numbers(ptable, "pose", str(cols.poses), "a pose number")
        kind = "'pose' column"
    else:
        numbers = poses.rows.astype(np.float64)
        kind = "row numbers (it has no 'pose' column)"
    index = {float(v): i for i, v in enumerate(numbers)}
    if len(index) != numbers.size:
        raise DataError(f"{cols.poses}: the 'pose' column names a pose twice; pair files refer "
                        "to poses by it")  # fmt: skip
    out = np.zeros((len(rows), 2), dtype=np.intp)
    for k, name in enumerate((cols.a_pose, cols.b_pose)):
        values = column_numbers(table, name, where, "a pose number", cols.decimal)
        for i, v in enumerate(values):
            if float(v) not in index:
                raise DataError(f"{where} row {int(rows[i])}, column {name!r}: pose {v:g} is not "
                                f"in {cols.poses} (by its {kind})")  # fmt: skip
            out[i, k] = index[float(v)]
    same = np.flatnonzero(out[:, 0] == out[:, 1])
    if same.size:
        raise DataError(f"{where} row {int(rows[same[0]])}, columns {cols.a_pose!r} and "
                        f"{cols.b_pose!r}: both poses of the pair are the same pose")  # fmt: skip
    return poses.q, out
