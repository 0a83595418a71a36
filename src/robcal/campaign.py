"""Campaign files: several measurement files of one robot, each with its instrument, in one fit.

A campaign file is YAML (safe, a key written twice refused; paths relative to the file)::

    parts:
      - name: grid                      # optional; default the file's stem
        instrument: tracker-position    # drawwire | tracker-position | tracker-pose | ballbar
        file: grid.csv                  # .csv, .xlsx or .parquet
        columns: {joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6],
                  position: [x_t, y_t, z_t], subtract: [x_dif, y_dif, z_dif]}
        units: {joints: deg, length: mm}
        sigma: 0.02                     # stated accuracy of one reading, mm (1 sigma)
        use: identify                   # identify | validate | both (default both)
        rows: "2-1001/5"                # optional: only these rows are used
      - file: random.csv
        instrument: tracker-position
        columns: {...}
        use: validate

Each part's ``columns``, ``units``, ``sigma``, ``decimal`` and ``sheet`` are those of the
single-file column map (:func:`robcal.io.dataset.load_column_map`) for ``drawwire``
(``joints``, ``distance``, ``station``, ``tcp``) and ``tracker-position`` (``joints``,
``position``, default ``x_mm, y_mm, z_mm``, and ``subtract``: three columns subtracted from the
position ones, for files that record the nominal point and the deviation "nominal minus
measured"); those of a pose column map (:func:`robcal.io.pose_file.load_pose_map`: the
``orientation`` convention and ``sigma: {position: MM, orientation: DEG}``, both required) for
``tracker-pose``; and for ``ballbar`` (:mod:`robcal.io.pair_file`) ``a_joints``, ``b_joints``,
``length`` (default ``length_mm``), or ``a_pose``, ``b_pose`` with ``poses: FILE`` (a poses file;
``pose_joints`` its joint columns).

Rows are file rows as robcal numbers them (header = row 1, the first data row 2). A row list is
comma-separated items, each ``N``, ``A-B`` (both included) or ``A-B/S`` (every S-th row from A to
B): ``"2-201"``, ``"2-1001/5"``, ``"2-50, 60, 70-80"``. ``rows:`` keeps only those rows of the
file (the others are counted in a note). With ``use: both``, ``identify_rows:`` names the rows
that identify (the others validate), or ``validate_rows:`` those that validate (the others
identify), or both (rows in neither are counted in a note); without either, the file is split as
``calibrate`` splits one (``holdout``, ``split``, ``seed``).

Parts of one instrument share its parameters: every ``tracker-position`` part is one tracker
set-up (one ``inst.*`` pose), every ``drawwire`` part's stations are matched by label (one anchor
per label), every ``ballbar`` part is one bar (``pair.offset``/``pair.scale`` with ``--extras
offset,scale``). So a part can validate without identifying: its instrument is fitted on the
other parts (a ballbar needs nothing fitted). A tracker-position and a tracker-pose part in one
campaign would be two tracker set-ups with the same parameter names: refused.

:func:`calibrate_campaign` builds one problem per instrument (:class:`~robcal.problems.Problem`
for draw-wire stations and tracker positions, :class:`~robcal.problems.PoseProblem`,
:class:`~robcal.problems.PairProblem`), combines them weighted by each one's stated sigma
(:class:`~robcal.problems.CombinedProblem`), analyses identifiability, fits (MAP by default, as
:func:`robcal.calibration.calibrate`) and validates every part with validation rows against the
same two baselines and by the same sign test. No printing.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from robcal import adequacy as adq
from robcal.assessment import (
    Determination,
    Implausible,
    JointUse,
    determination,
    implausible,
    joint_usage,
    summary_sentence,
)
from robcal.calibration import (
    ADEQUACY_LIMIT,
    INSTRUMENT_SIGMA,
    CalibrationOptions,
    ParameterRow,
    Validation,
    Verdict,
    _correlations,
    _prepare,
    _tool_baseline,
    candidates,
    identify,
    parameter_rows,
    per_pose,
    start_model,
    verdict,
)
from robcal.checks import check_pose_count
from robcal.errors import DataError, InputError
from robcal.estimators import Estimate
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io import yaml_text
from robcal.io.dataset import (
    ColumnMap,
    Dataset,
    _known_keys,
    _suggest,
    column_map_from_doc,
    read_dataset,
)
from robcal.io.pair_file import PAIR_SIGMA, PairColumns, PairDataset, read_pair_file
from robcal.io.pose_file import PoseColumns, PoseDataset, pose_columns_from_doc, read_pose_file
from robcal.kinematics import forward, tool_points
from robcal.measurements.pair_distance import PairDistance
from robcal.measurements.point_distance import DistanceStations
from robcal.measurements.position import Position, fit_instrument
from robcal.metrics import ErrorStats, error_stats
from robcal.parameters import ParameterSpace, parse_tolerances, with_tolerances
from robcal.problems import CombinedProblem, PairProblem, PoseProblem, Problem
from robcal.problems.base import ProblemBase
from robcal.problems.poses import POSE_NAMES
from robcal.robot import Robot, parallel_betas
from robcal.rotations import rpy_from_matrix, rpy_matrix
from robcal.sanity import check_pair_lengths
from robcal.splits import parse_split, split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: The instruments a campaign part may name.
INSTRUMENTS = ("drawwire", "tracker-position", "tracker-pose", "ballbar")
#: Top-level keys of a campaign file, and the keys of one part.
CAMPAIGN_KEYS = ("parts", "description")
PART_KEYS = ("name", "instrument", "file", "columns", "units", "sigma", "decimal", "sheet",
             "orientation", "poses", "use", "rows", "identify_rows", "validate_rows")  # fmt: skip
USES = ("identify", "validate", "both")
PAIR_COLUMN_KEYS = ("a_joints", "b_joints", "length", "a_pose", "b_pose", "pose_joints")
#: What each instrument's validation error is.
ERROR_KIND = {"drawwire": "distance", "tracker-position": "position", "tracker-pose": "position",
              "ballbar": "length"}  # fmt: skip
#: Extras a campaign accepts (no joint blocks yet).
CAMPAIGN_EXTRAS = ("tool", "offset", "scale", "sensor-poly", "pulley", "beta")


@dataclass(frozen=True)
class Part:
    """One measurement file of a campaign.

    Attributes
    ----------
    name : str
    instrument : str
        One of :data:`INSTRUMENTS`.
    file : Path
        Resolved against the campaign file's folder.
    columns : ColumnMap, PoseColumns or PairColumns
    sigma : float
        Stated accuracy of one reading (mm; of one position coordinate for a 6D part).
    use : {"identify", "validate", "both"}
    rows, identify_rows, validate_rows : tuple of int, optional
        File row numbers (header = row 1).
    subtract : tuple of 3 str, optional
        Columns subtracted from a tracker part's position columns.
    """

    name: str
    instrument: str
    file: Path
    columns: ColumnMap | PoseColumns | PairColumns
    sigma: float
    use: str = "both"
    rows: tuple[int, ...] | None = None
    identify_rows: tuple[int, ...] | None = None
    validate_rows: tuple[int, ...] | None = None
    subtract: tuple[str, str, str] | None = None


@dataclass(frozen=True)
class Campaign:
    """A campaign file: its path and its parts, in file order."""

    path: str
    parts: tuple[Part, ...]
    description: str = ""


_ITEM = re.compile(r"^(\d+)(?:\s*-\s*(\d+)(?:\s*/\s*(\d+))?)?$")


def parse_rows(text: Any, where: str) -> tuple[int, ...]:
    """File row numbers from a row list (``"2-201"``, ``"2-1001/5"``, ``"2, 5-9"``, or one
    integer), sorted, each once.

    Raises
    ------
    DataError
        For an item that is not ``N``, ``A-B`` or ``A-B/S``, a row below 2 (row 1 is the
        header), a range that runs backwards or a step below 1.
    """
    if isinstance(text, int) and not isinstance(text, bool):
        text = str(text)
    if not isinstance(text, str) or not text.strip():
        raise DataError(f"{where}: expected row numbers such as \"2-201\" or \"2-1001/5\", "
                        f"got {text!r}")  # fmt: skip
    out: set[int] = set()
    for item in text.split(","):
        m = _ITEM.match(item.strip())
        if not m:
            raise DataError(f"{where}: {item.strip()!r} is not a row number N, a range A-B or a "
                            "stepped range A-B/S (file rows, header = row 1)")  # fmt: skip
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) else a
        step = int(m.group(3)) if m.group(3) else 1
        if a < 2:
            raise DataError(f"{where}: row {a} is the header or before it; data rows start at 2")
        if b < a or step < 1:
            raise DataError(f"{where}: {item.strip()!r}: a range runs from its first row up to "
                            "its last, with a step of 1 or more")  # fmt: skip
        out.update(range(a, b + 1, step))
    return tuple(sorted(out))


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign file (see the module's text for its fields).

    Raises
    ------
    DataError
        One line naming the file and the field: YAML that does not parse, an unknown key (with
        a suggestion), an unknown instrument (with a suggestion), a missing file, a bad row list,
        a part that neither identifies nor validates, or no part that validates.
    """
    where = str(path)
    folder = Path(path).parent
    try:
        doc = yaml_text.load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise DataError(f"{where}: cannot read the campaign file ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise DataError(f"{where}: not a YAML campaign file ({exc})".replace("\n", " ")) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("parts"), list) or not doc["parts"]:
        if isinstance(doc, dict):
            _known_keys(doc, CAMPAIGN_KEYS, where, "")
        raise DataError(f"{where}: expected a mapping with 'parts', a list of measurement files "
                        "(each with 'instrument' and 'file')")  # fmt: skip
    _known_keys(doc, CAMPAIGN_KEYS, where, "")
    parts = tuple(_part(entry, k, where, folder) for k, entry in enumerate(doc["parts"]))
    names = [p.name for p in parts]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise DataError(f"{where}: two parts are named {twice[0]!r}; give each its own 'name'")
    kinds = {p.instrument for p in parts}
    if {"tracker-position", "tracker-pose"} <= kinds:
        raise DataError(f"{where}: tracker-position and tracker-pose parts in one campaign are two "
                        "tracker set-ups with the same parameters (inst.*); calibrate them in "
                        "separate campaigns")  # fmt: skip
    if all(p.use == "identify" for p in parts):
        raise DataError(f"{where}: no part validates; give a part 'use: validate' or 'use: both' "
                        "so that the result is checked on rows the fit did not see")  # fmt: skip
    return Campaign(where, parts, str(doc.get("description") or ""))


def _part(entry: Any, k: int, where: str, folder: Path) -> Part:
    prefix = f"parts[{k}]."
    if not isinstance(entry, dict):
        raise DataError(f"{where}: field 'parts[{k}]' must be a mapping with 'instrument' and "
                        "'file'")  # fmt: skip
    _known_keys(entry, PART_KEYS, where, prefix)
    for key in ("instrument", "file"):
        if not entry.get(key):
            raise DataError(f"{where}: field '{prefix}{key}' is missing")
    instrument = str(entry["instrument"])
    if instrument not in INSTRUMENTS:
        hint = _suggest(instrument, INSTRUMENTS)
        raise DataError(f"{where}: field '{prefix}instrument': unknown {instrument!r}"
                        + (f"; did you mean {hint!r}?" if hint else "")
                        + f" (known: {', '.join(INSTRUMENTS)})")  # fmt: skip
    file = folder / str(entry["file"])
    name = str(entry.get("name") or Path(str(entry["file"])).stem)
    at = f"{where}: part {name!r}"
    if not file.is_file():
        raise DataError(f"{at}: {file}: no such file")
    use = str(entry.get("use", "both"))
    if use not in USES:
        raise DataError(f"{where}: field '{prefix}use' must be {', '.join(USES)}, got {use!r}")
    rows = {key: None if entry.get(key) is None else parse_rows(entry[key], f"{at}, {key}")
            for key in ("rows", "identify_rows", "validate_rows")}  # fmt: skip
    if use != "both" and (rows["identify_rows"] or rows["validate_rows"]):
        raise DataError(f"{at}: identify_rows and validate_rows split a part with 'use: both', "
                        f"not 'use: {use}'")  # fmt: skip
    sub = {key: entry[key] for key in ("columns", "units", "sigma", "decimal", "sheet",
                                        "orientation") if key in entry}  # fmt: skip
    columns, sigma, subtract = _columns(instrument, sub, entry, where, prefix, folder)
    return Part(name, instrument, file, columns, sigma, use, rows["rows"], rows["identify_rows"],
                rows["validate_rows"], subtract)  # fmt: skip


def _columns(
    instrument: str,
    sub: dict[str, Any],
    entry: dict[str, Any],
    where: str,
    prefix: str,
    folder: Path,
) -> tuple[ColumnMap | PoseColumns | PairColumns, float, tuple[str, str, str] | None]:
    """A part's column map, its stated sigma and its subtracted columns."""
    if instrument != "tracker-pose" and "orientation" in sub:
        raise DataError(f"{where}: field '{prefix}orientation' is for tracker-pose parts")
    if instrument != "ballbar" and "poses" in entry:
        raise DataError(f"{where}: field '{prefix}poses' is for ballbar parts")
    if instrument == "tracker-pose":
        pose = pose_columns_from_doc(sub, where, prefix)
        return pose, float(pose.sigma_mm), None
    if instrument == "ballbar":
        return _pair_columns(sub, entry, where, prefix, folder)
    cols = dict(sub.get("columns") or {})
    subtract = cols.pop("subtract", None)
    if instrument == "tracker-position":
        cols.setdefault("position", ["x_mm", "y_mm", "z_mm"])
        if subtract is not None and (not isinstance(subtract, list) or len(subtract) != 3):
            raise DataError(f"{where}: field '{prefix}columns.subtract' must list three column "
                            "names")  # fmt: skip
    elif subtract is not None:
        raise DataError(f"{where}: field '{prefix}columns.subtract' is for tracker-position parts")
    elif "position" in cols:
        raise DataError(f"{where}: field '{prefix}columns.position' is for tracker-position "
                        "parts; this one is a drawwire part")  # fmt: skip
    try:
        cmap = column_map_from_doc({**sub, "columns": cols}, where, prefix)
    except DataError as exc:
        raise exc from None
    kind = "position" if instrument == "tracker-position" else "distance"
    sigma = INSTRUMENT_SIGMA[kind] if cmap.sigma is None else float(cmap.sigma)
    sub3 = (str(subtract[0]), str(subtract[1]), str(subtract[2])) if subtract else None
    return cmap, sigma, sub3


def _pair_columns(
    sub: dict[str, Any], entry: dict[str, Any], where: str, prefix: str, folder: Path
) -> tuple[PairColumns, float, None]:
    cols = sub.get("columns") or {}
    units = sub.get("units") or {}
    for name, section, known in (("columns", cols, PAIR_COLUMN_KEYS),
                                 ("units", units, ("joints", "length"))):  # fmt: skip
        if not isinstance(section, dict):
            raise DataError(f"{where}: field '{prefix}{name}' must be a mapping of "
                            f"{', '.join(known)}")  # fmt: skip
        _known_keys(section, known, where, f"{prefix}{name}.")

    def names(key: str) -> tuple[str, ...] | None:
        value = cols.get(key)
        if value is None:
            return None
        if not isinstance(value, list):
            raise DataError(f"{where}: field '{prefix}columns.{key}' must list column names")
        return tuple(str(v) for v in value)

    sigma = sub.get("sigma")
    if sigma is not None and (isinstance(sigma, bool) or not isinstance(sigma, int | float)):
        raise DataError(f"{where}: field '{prefix}sigma' must be a number of mm, got {sigma!r}")
    poses = None
    if entry.get("poses") is not None:
        poses = folder / str(entry["poses"])
        if not poses.is_file():
            raise DataError(f"{where}: field '{prefix}poses': {poses}: no such file")
    try:
        pc = PairColumns(
            a_joints=names("a_joints"), b_joints=names("b_joints"),
            length=str(cols.get("length", "length_mm")), a_pose=str(cols.get("a_pose", "a_pose")),
            b_pose=str(cols.get("b_pose", "b_pose")), poses=poses,
            pose_joints=names("pose_joints"), joint_unit=str(units.get("joints", "deg")),
            length_unit=str(units.get("length", "mm")), decimal=str(sub.get("decimal", ".")),
            sheet=None if sub.get("sheet") is None else str(sub["sheet"]),
            sigma=None if sigma is None else float(sigma),
        )  # fmt: skip
    except DataError as exc:
        raise DataError(f"{where}: {prefix.rstrip('.')}: {exc}") from None
    return pc, PAIR_SIGMA if pc.sigma is None else float(pc.sigma), None


# --- reading ----------------------------------------------------------------------------------


Data = Dataset | PairDataset | PoseDataset


def _n_rows(data: Data) -> int:
    return data.n_pairs if isinstance(data, PairDataset) else data.n_poses


def _select(data: Data, keep: IntArray) -> Data:
    """Rows ``keep`` (indices) of any part's data."""
    if isinstance(data, Dataset | PairDataset):
        return data.select(keep)
    return replace(data, q=data.q[keep], positions=data.positions[keep],
                   rotations=data.rotations[keep], rows=data.rows[keep])  # fmt: skip


def _row_indices(data: Data, rows: Sequence[int], what: str) -> IntArray:
    """Indices of the file rows ``rows`` in ``data``; a row it lacks is an error."""
    have = {int(r): i for i, r in enumerate(data.rows)}
    missing = [r for r in rows if r not in have]
    if missing:
        span = f"rows {int(data.rows.min())}-{int(data.rows.max())}" if data.rows.size else "none"
        raise DataError(f"{data.path}: {what} names row {missing[0]}, which holds no data "
                        f"({len(missing)} such row(s); the file's data rows: {span})")  # fmt: skip
    return np.array([have[r] for r in rows], dtype=np.intp)


def _subtracted(data: Dataset, columns: tuple[str, str, str]) -> Dataset:
    """``data`` with ``columns`` (read from its unused columns) subtracted from the positions."""
    assert data.positions is not None
    missing = [c for c in columns if c not in data.others]
    if missing:
        raise DataError(f"{data.path}: missing column(s) {', '.join(missing)} (columns.subtract); "
                        f"the unused columns are {', '.join(data.others) or 'none'}")  # fmt: skip
    unit = data.columns.length_unit
    values = np.zeros((data.n_poses, 3))
    for j, c in enumerate(columns):
        for i, text in enumerate(data.others[c]):
            try:
                values[i, j] = float(text.replace(",", ".") if data.columns.decimal == "," else
                                     text)  # fmt: skip
            except ValueError:
                raise DataError(f"{data.path} row {int(data.rows[i])}, column {c!r}: expected a "
                                f"number in {unit}, got {text!r}") from None  # fmt: skip
    factor = 1000.0 if unit == "m" else 1.0
    others = {k: v for k, v in data.others.items() if k not in columns}
    return replace(data, positions=data.positions - values * factor, others=others,
                   ignored=tuple(c for c in data.ignored if c not in columns))  # fmt: skip


def _check_limits(q: FloatArray, rows: IntArray, robot: Robot, where: str) -> None:
    """Refuse a joint value outside the robot's limits (``rows``: each configuration's row)."""
    bad = np.argwhere((q < robot.q_min - 1e-12) | (q > robot.q_max + 1e-12))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise DataError(f"{where} row {int(rows[i])}: joint {j + 1} at "
                        f"{np.degrees(q[i, j]):g} deg is outside its limits "
                        f"[{np.degrees(robot.q_min[j]):g}, {np.degrees(robot.q_max[j]):g}] deg "
                        f"of robot {robot.name}")  # fmt: skip


def _read(part: Part, robot: Robot, options: CalibrationOptions, notes: list[str]) -> Data:
    """The part's file, its ``rows:`` kept, checked as ``calibrate`` checks one file."""
    n = robot.n_joints
    data: Data
    if part.instrument == "ballbar":
        assert isinstance(part.columns, PairColumns)
        data = read_pair_file(part.file, n, part.columns)
    elif part.instrument == "tracker-pose":
        assert isinstance(part.columns, PoseColumns)
        data = read_pose_file(part.file, n, part.columns)
    else:
        assert isinstance(part.columns, ColumnMap)
        data = read_dataset(part.file, n, replace(part.columns, sigma=part.sigma))
        if part.subtract:
            data = _subtracted(data, part.subtract)
    if part.rows is not None:
        keep = _row_indices(data, part.rows, "rows:")
        left = _n_rows(data) - keep.size
        if left:
            notes.append(f"part {part.name!r}: {left} row(s) of {part.file.name} not used "
                         "(rows:)")  # fmt: skip
        data = _select(data, keep)
    if isinstance(data, Dataset):
        data, _, _ = _prepare(data, robot, options, notes)
        if data.ignored:
            notes.append(f"part {part.name!r}: columns not used: {', '.join(data.ignored)}")
    elif isinstance(data, PairDataset):
        used = np.zeros(data.q.shape[0], dtype=bool)
        row_of = np.zeros(data.q.shape[0], dtype=np.intp)
        for side in (1, 0):  # a pose used by several pairs is named by its first pair's row
            row_of[data.pairs[::-1, side]] = data.rows[::-1]
            used[data.pairs[:, side]] = True
        _check_limits(data.q[used], row_of[used], robot, data.path)
        check_pair_lengths(data, robot)
    else:
        _check_limits(data.q, data.rows, robot, data.path)
    return data


def _roles(part: Part, data: Data, options: CalibrationOptions, notes: list[str]
           ) -> tuple[IntArray, IntArray]:  # fmt: skip
    """Indices of the part's identify and validate rows."""
    n = _n_rows(data)
    every = np.arange(n, dtype=np.intp)
    none = np.zeros(0, dtype=np.intp)
    if part.use == "identify":
        return every, none
    if part.use == "validate":
        return none, every
    ident = (None if part.identify_rows is None else
             _row_indices(data, part.identify_rows, "identify_rows:"))  # fmt: skip
    val = (None if part.validate_rows is None else
           _row_indices(data, part.validate_rows, "validate_rows:"))  # fmt: skip
    if ident is None and val is None:
        spec = parse_split(options.split)
        if spec.kind == "column":
            raise InputError("--split column:NAME does not apply to campaigns; split a part with "
                             "identify_rows or validate_rows")  # fmt: skip
        folds, fit = split(n, spec, options.holdout, 0, options.seed, None, data.path)
        return fit, folds[0]
    if ident is not None and val is not None:
        both = np.intersect1d(ident, val)
        if both.size:
            raise DataError(f"{data.path}: row {int(data.rows[both[0]])} is in both identify_rows "
                            "and validate_rows")  # fmt: skip
        left = n - ident.size - val.size
        if left:
            notes.append(f"part {part.name!r}: {left} row(s) in neither identify_rows nor "
                         "validate_rows, not used")  # fmt: skip
        return np.sort(ident), np.sort(val)
    if ident is not None:
        return np.sort(ident), np.setdiff1d(every, ident)
    assert val is not None
    return np.setdiff1d(every, val), np.sort(val)


# --- the problems -----------------------------------------------------------------------------


@dataclass
class _Group:
    """The parts of one instrument, their data and roles, and its problem (if it identifies)."""

    instrument: str
    parts: list[Part] = field(default_factory=list)
    data: list[Data] = field(default_factory=list)
    ident: list[IntArray] = field(default_factory=list)
    val: list[IntArray] = field(default_factory=list)
    problem: ProblemBase | None = None
    own: list[str] = field(default_factory=list)


def _concat_datasets(items: list[Dataset]) -> Dataset:
    """Several draw-wire or tracker datasets as one, stations matched by label."""
    labels = tuple(sorted({lab for d in items for lab in d.station_labels}))
    if len(labels) > 1 and "" in labels:
        raise DataError(f"{items[0].path}: one part of this instrument has a station column and "
                        "another has none; name every part's stations")  # fmt: skip
    station = np.concatenate([np.array([labels.index(d.station_labels[s]) for s in d.station],
                                       dtype=np.intp) for d in items])  # fmt: skip
    first = items[0]
    return Dataset(
        path=", ".join(dict.fromkeys(d.path for d in items)),
        q=np.concatenate([d.q for d in items]),
        distance=np.concatenate([d.distance for d in items]),
        station=station,
        station_labels=labels,
        rows=np.concatenate([d.rows for d in items]),
        columns=first.columns,
        positions=None if first.positions is None else
        np.concatenate([d.positions for d in items if d.positions is not None]),
    )  # fmt: skip


def _one_sigma(group: _Group) -> float:
    """The stated sigma of the group's identifying parts (one instrument, one accuracy)."""
    stated = {p.sigma for p, i in zip(group.parts, group.ident, strict=True) if i.size}
    if len(stated) > 1:
        names = [p.name for p, i in zip(group.parts, group.ident, strict=True) if i.size]
        raise DataError(f"parts {', '.join(names)} are one {group.instrument} instrument but "
                        f"state different sigmas ({', '.join(f'{s:g}' for s in sorted(stated))} "
                        "mm); give them one")  # fmt: skip
    return stated.pop()


def _probe_start(robot: Robot, inst: Position, data: PoseDataset) -> tuple[float, float, float]:
    """The probe's orientation on the flange that best maps the nominal flange orientations
    onto the measured ones (the mean rotation, projected onto SO(3))."""
    R_inst = rpy_matrix(*inst.inst[3:])
    flange = forward(robot, data.q)[:, :3, :3]
    M = np.einsum("nji,njk->ik", R_inst @ flange, data.rotations)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return rpy_from_matrix(U @ D @ Vt)


def _build(group: _Group, robot: Robot, names: list[str], options: CalibrationOptions) -> None:
    """The group's identify problem (on its identify rows) and its own candidate names."""
    chosen = [_select(d, i) for d, i in zip(group.data, group.ident, strict=True) if i.size]
    if not chosen:
        if group.instrument != "ballbar":
            what = {
                "drawwire": "its stations' anchors",
                "tracker-position": "the tracker's pose",
                "tracker-pose": "the tracker's pose and the probe",
            }[group.instrument]
            which = ", ".join(p.name for p in group.parts)
            raise DataError(f"the {group.instrument} part(s) {which} "
                            f"only validate, but {what} must be fitted from rows that identify; "
                            "give one of them 'use: identify' or 'use: both'")  # fmt: skip
        return
    sigma = _one_sigma(group)
    extras = options.extras
    if group.instrument in ("drawwire", "tracker-position"):
        data = _concat_datasets([d for d in chosen if isinstance(d, Dataset)])
        model = start_model(robot, data, "offset" in extras, sigma)
        own = [n for n in candidates(robot, model, extras) if n not in names]
        readings = data.distance if data.positions is None else data.positions.reshape(-1)
        group.problem = Problem(robot, model, data.q, readings, (*names, *own), data.station)
    elif group.instrument == "ballbar":
        pairs = [d for d in chosen if isinstance(d, PairDataset)]
        offset = np.cumsum([0] + [d.q.shape[0] for d in pairs])
        own = [n for e, n in (("offset", "pair.offset"), ("scale", "pair.scale")) if e in extras]
        group.problem = PairProblem(
            robot, PairDistance(sigma=sigma), np.concatenate([d.q for d in pairs]),
            np.concatenate([d.pairs + o for d, o in zip(pairs, offset, strict=False)]),
            np.concatenate([d.length for d in pairs]), (*names, *own),
        )  # fmt: skip
    else:
        poses = [d for d in chosen if isinstance(d, PoseDataset)]
        q = np.concatenate([d.q for d in poses])
        positions = np.concatenate([d.positions for d in poses])
        rotations = np.concatenate([d.rotations for d in poses])
        pd = replace(poses[0], q=q, positions=positions, rotations=rotations)
        inst = fit_instrument(tool_points(robot, q), positions)
        start = np.concatenate([inst.to_vector(), _probe_start(robot, inst, pd)])
        own = list(POSE_NAMES)
        group.problem = PoseProblem(robot, start, q, positions, rotations, poses[0].sigma_mm,
                                    poses[0].sigma_rad, (*names, *own))  # fmt: skip
    group.own = own


def _robot_names(robot: Robot, groups: Sequence[_Group], extras: Sequence[str]) -> list[str]:
    """The robot's candidates: MDH, the tool point when a tracker sees it or ``tool`` is asked
    for (as :func:`robcal.calibration.candidates`), the betas with ``beta``."""
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    tracker = any(g.instrument.startswith("tracker") for g in groups)
    if tracker or "tool" in extras:
        names += [r.name for r in robot.parameters() if r.block == "tool"]
    if "beta" in extras:
        names += parallel_betas(robot)
    return names


# --- validation -------------------------------------------------------------------------------


@dataclass(frozen=True)
class PartValidation:
    """The errors of one part's validation rows (mm: distances, position-error lengths or bar
    lengths), with the verdict of :func:`robcal.calibration.verdict` for that part.

    ``orientation``: for a 6D part, the orientation errors (deg) of the same three models."""

    name: str
    instrument: str
    kind: str
    validation: Validation
    verdict: Verdict
    orientation: tuple[ErrorStats, ErrorStats, ErrorStats] | None = None


def _own_vector(group: _Group, combined: CombinedProblem, index: dict[int, int],
                full: FloatArray) -> FloatArray:  # fmt: skip
    """The group's problem's full vector from a combined one (a ballbar that only validates:
    the robot's part and a perfect bar)."""
    k = id(group)
    if k in index:
        return combined.split_part(full, index[k])
    return np.concatenate([full[: combined.chain.n_parameters], PairDistance().to_vector()])


def _validation_errors(
    group: _Group, data: Data, full: FloatArray, robot: Robot
) -> tuple[FloatArray, FloatArray | None]:
    """Per-row errors of ``data`` under the group's full vector ``full`` (and, for 6D poses, the
    orientation errors in deg)."""
    ref = group.problem
    if isinstance(data, PairDataset):
        model = ref.model if isinstance(ref, PairProblem) else PairDistance()
        names = list(ref.free) if ref is not None else []
        vp = PairProblem(robot, model, data.q, data.pairs, data.length, names)
        return vp.raw_residuals(full, False)[0], None
    if isinstance(data, PoseDataset):
        assert isinstance(ref, PoseProblem)
        pp = PoseProblem(robot, ref.inst, data.q, data.positions, data.rotations, ref.sigma_mm,
                         ref.sigma_rad, ref.free)  # fmt: skip
        r = pp.raw_residuals(full, False)[0].reshape(-1, 6)
        return np.linalg.norm(r[:, :3], axis=1), np.degrees(np.linalg.norm(r[:, 3:], axis=1))
    assert isinstance(ref, Problem)
    labels = ref.model.labels if isinstance(ref.model, DistanceStations) else ("",)
    missing = [lab for lab in data.station_labels if lab not in labels]
    if missing:
        raise DataError(f"{data.path}: station {missing[0]!r} validates but no part identifies "
                        "it, so its anchor is unknown")  # fmt: skip
    station = np.array([labels.index(data.station_labels[s]) for s in data.station],
                       dtype=np.intp)  # fmt: skip
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    predicted = ref.predict(full, data.q, station)
    return per_pose(ref, predicted - readings), None


# --- the result -------------------------------------------------------------------------------


@dataclass(frozen=True)
class PartFit:
    """How one identifying instrument's readings fit: residual RMS (mm) against its sigma."""

    name: str
    instrument: str
    n_rows: int
    adequacy: adq.Adequacy


@dataclass(frozen=True)
class CampaignResult:
    """Everything :func:`calibrate_campaign` found."""

    campaign: Campaign
    nominal: Robot
    calibrated: Robot
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None
    parameters: list[ParameterRow]
    correlations: list[tuple[str, str, float]]
    determination: list[Determination]
    implausible: list[Implausible]
    joints: list[JointUse]
    sentence: str | None
    fits: list[PartFit]
    validations: list[PartValidation]
    counts: dict[str, tuple[int, int]]
    options: CalibrationOptions
    verdict: Verdict
    warnings: list[str] = field(default_factory=list)


def _campaign_verdict(validations: list[PartValidation]) -> Verdict:
    """Helps when every part that validates helps (each by the sign test against its better
    baseline); ``p`` the largest, ``better`` the share of every validation row."""
    failed = [v for v in validations if not v.verdict.helps]
    n = sum(v.validation.after.size for v in validations)
    better = sum(v.verdict.better * v.validation.after.size for v in validations) / max(n, 1)
    p = max(v.verdict.p for v in validations)
    if failed:
        reason = "; ".join(f"part {v.name!r}: {v.verdict.reason}" for v in failed)
        return Verdict(False, reason, p, better)
    return Verdict(True, None, p, better)


def calibrate_campaign(
    robot: Robot,
    campaign: Campaign,
    options: CalibrationOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> CampaignResult:
    """Identify ``robot`` on every part's identify rows at once and validate on every part's
    validation rows.

    Parameters
    ----------
    robot : Robot
        The nominal model.
    campaign : Campaign
        From :func:`load_campaign`.
    options : CalibrationOptions, optional
        ``method``, ``prior``, ``tolerance``, ``extras`` (of :data:`CAMPAIGN_EXTRAS`),
        ``subset``, ``seed``, ``holdout`` and ``split`` (for parts split without row lists),
        ``drop_outliers`` and ``min_move_mm`` (the checks of each file) as in
        :func:`robcal.calibration.calibrate`; ``kfold``, ``--split column:`` and joint blocks are
        refused.

    Raises
    ------
    DataError, InputError
        One line naming the campaign file, the part, the file, the row or the column.
    """
    opts = options or CalibrationOptions()
    say = progress or (lambda stage: None)
    if opts.kfold > 1:
        raise InputError("--kfold does not apply to campaigns: each part says which rows validate")
    other = [e for e in opts.extras if e not in CAMPAIGN_EXTRAS]
    if other:
        raise InputError(f"--extras {','.join(other)}: not supported in campaigns yet (accepted: "
                         f"{', '.join(CAMPAIGN_EXTRAS)})")  # fmt: skip
    notes: list[str] = []
    say("reading the campaign's files")
    ordered, fitting, combined = _combined(robot, campaign, opts, notes)

    say("analysing identifiability")
    report = analyze(combined, subset=opts.subset)
    check_pose_count(combined.n_measurements, len(report.chosen), campaign.path)
    problem = combined.with_free(report.chosen)
    say("identifying")
    estimate, noise = identify(problem, opts, None if opts.prior == "none" else 1.0)
    say("fitting the baselines")
    baseline = _tool_baseline(problem)
    say("validating")
    validations = _validate_parts(robot, ordered, fitting, problem, baseline, estimate)

    say("assessing the result")
    records = problem.space.free_records
    found = determination(records, estimate.std)
    q_all = np.concatenate([getattr(g.problem, "q") for g in fitting])  # noqa: B009
    usage = joint_usage(q_all, robot)
    bad = implausible(records, estimate.delta, estimate.std)
    sentence = summary_sentence(usage, found, prior=opts.prior != "none",
                                moved=[x.name for x in bad])  # fmt: skip
    fits = _part_fits(fitting, problem, estimate)
    correlations = _correlations(estimate)
    calibrated = problem.split(estimate.full)[0]
    calibrated = replace(calibrated, name=f"{robot.name}_calibrated",
                         source=f"robcal calibrate ({opts.method}) of {robot.name} from campaign "
                         f"{campaign.path}")  # fmt: skip
    warnings = _campaign_warnings(notes, correlations, report, bad, sentence, fits, validations)
    counts = {p.name: (int(i.size), int(v.size)) for g in ordered
              for p, i, v in zip(g.parts, g.ident, g.val, strict=True)}  # fmt: skip
    return CampaignResult(
        campaign=campaign, nominal=robot, calibrated=calibrated, report=report,
        estimate=estimate, noise=noise, parameters=parameter_rows(problem, estimate, found),
        correlations=correlations, determination=found, implausible=bad, joints=usage,
        sentence=sentence, fits=fits, validations=validations, counts=counts, options=opts,
        verdict=_campaign_verdict(validations), warnings=warnings,
    )  # fmt: skip


def _combined(
    robot: Robot, campaign: Campaign, opts: CalibrationOptions, notes: list[str]
) -> tuple[list[_Group], list[_Group], CombinedProblem]:
    """Every part read and split, grouped by instrument; the groups that identify; and their
    problems combined (each weighted by its sigma) over the candidates."""
    groups: dict[str, _Group] = {}
    for part in campaign.parts:
        data = _read(part, robot, opts, notes)
        ident, val = _roles(part, data, opts, notes)
        g = groups.setdefault(part.instrument, _Group(part.instrument))
        g.parts.append(part)
        g.data.append(data)
        g.ident.append(ident)
        g.val.append(val)
    ordered = list(groups.values())
    names = _robot_names(robot, ordered, opts.extras)
    for g in ordered:
        _build(g, robot, names, opts)
    fitting = [g for g in ordered if g.problem is not None]
    if not fitting:
        raise DataError(f"{campaign.path}: no part identifies; give a part 'use: identify' or "
                        "'use: both'")  # fmt: skip
    parts = [g.problem for g in fitting if g.problem is not None]
    free = (*names, *(n for g in fitting for n in g.own))
    combined = CombinedProblem(parts, [None] * len(parts), free)
    if opts.tolerance:
        records = combined.space.records
        combined.space = ParameterSpace(with_tolerances(records, parse_tolerances(
            opts.tolerance, records)), combined.free)  # fmt: skip
    return ordered, fitting, combined


def _validate_parts(
    robot: Robot,
    ordered: list[_Group],
    fitting: list[_Group],
    problem: CombinedProblem,
    baseline: Estimate,
    estimate: Estimate,
) -> list[PartValidation]:
    """Every part's validation rows: the nominal robot with the instruments fitted, with the
    tool point too, and the calibrated model, judged by the sign test."""
    index = {id(g): k for k, g in enumerate(fitting)}
    validations = []
    for g in ordered:
        for part, data, val in zip(g.parts, g.data, g.val, strict=True):
            if not val.size:
                continue
            held = _select(data, val)
            errs = [_validation_errors(g, held, _own_vector(g, problem, index, f), robot)
                    for f in (problem.full(), baseline.full, estimate.full)]  # fmt: skip
            v = Validation(f"{val.size} validation rows of part {part.name!r}", held.rows,
                           errs[0][0], errs[2][0], errs[1][0])  # fmt: skip
            orient = None
            if errs[0][1] is not None:
                o = [e[1] for e in errs]
                orient = (error_stats(o[0]), error_stats(o[1]), error_stats(o[2]))  # type: ignore[arg-type]
            validations.append(PartValidation(part.name, part.instrument,
                                              ERROR_KIND[part.instrument], v,
                                              verdict(v, estimate), orient))  # fmt: skip
    return validations


def _part_fits(
    fitting: list[_Group], problem: CombinedProblem, estimate: Estimate
) -> list[PartFit]:
    """How well the fit explains each identifying group's readings, against its sigma."""
    fits = []
    for k, g in enumerate(fitting):
        part_problem = g.problem
        assert part_problem is not None
        r = part_problem.raw_residuals(problem.split_part(estimate.full, k), False)[0]
        if isinstance(part_problem, PoseProblem):
            r = r.reshape(-1, 6)[:, :3].reshape(-1)
        sigma = float(part_problem.reading_sigma[0])
        fits.append(PartFit(", ".join(p.name for p, i in zip(g.parts, g.ident, strict=True)
                                      if i.size), g.instrument, int(r.size),
                            adq.adequacy(r, sigma, ADEQUACY_LIMIT)))  # fmt: skip
    return fits


def _campaign_warnings(
    notes: list[str],
    correlations: list[tuple[str, str, float]],
    report: IdentifiabilityReport,
    bad: list[Implausible],
    sentence: str | None,
    fits: list[PartFit],
    validations: list[PartValidation],
) -> list[str]:
    """The sentences a user should read: notes, correlations, weak directions, implausible
    changes, what the data determine, unexplained readings, parts where the tool point alone
    did as well."""
    warnings = list(notes)
    if correlations:
        warnings.append(f"{len(correlations)} parameter pair(s) correlated beyond |rho| > 0.95: "
                        "their individual values are poorly determined")  # fmt: skip
    if report.weak:
        warnings.append(f"{len(report.weak)} direction(s) barely identifiable (see singular "
                        "values)")  # fmt: skip
    warnings += [f"implausible: {x.sentence}" for x in bad]
    if sentence:
        warnings.append(sentence)
    for f in fits:
        a = f.adequacy
        if not a.explained:
            warnings.append(f"the geometric model does not explain the {f.instrument} readings "
                            f"of {f.name}: residual RMS {a.residual_rms:.4g} mm is "
                            f"{a.ratio:.0f}x their stated accuracy ({a.sigma:g} mm)")  # fmt: skip
    for pv in validations:
        if pv.validation.stats_after.rms >= pv.validation.stats_tool.rms:
            warnings.append(f"part {pv.name!r}: calibration did not beat fitting the tool point "
                            f"alone ({pv.validation.stats_after.rms:.4g} mm against "
                            f"{pv.validation.stats_tool.rms:.4g} mm)")  # fmt: skip
    return warnings
