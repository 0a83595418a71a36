"""Reading a campaign: the campaign file, each part's file, its checks and its rows' roles.

The format (campaign files: several measurement files of one robot, each with its instrument):

A campaign file is YAML (safe, a key written twice refused; paths relative to the file)::

    parts:
      - name: grid                      # optional; default the file's stem
        instrument: tracker-position    # drawwire | tracker-position | tracker-pose | ballbar
                                        # | plane | fixed-point
        file: grid.csv                  # .csv, .xlsx or .parquet
        columns: {joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6],
                  position: [x_t, y_t, z_t], subtract: [x_dif, y_dif, z_dif]}
        units: {joints: deg, length: mm}
        sigma: 0.02                     # stated accuracy of one reading, mm (1 sigma)
        use: identify                   # identify | validate | both (default both)
        rows: "2-1001/5"                # optional: only these rows are used
        segments: auto                  # optional: runs, auto or "71,141" (draw-wire, tracker)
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
``pose_joints`` its joint columns). A ``plane`` or ``fixed-point`` part
(:mod:`robcal.io.contact_file`) reads ``joints`` and ``label`` (default ``plane`` / ``point``),
``units: {joints: ...}``, and ``radius: MM`` (the probe ball, planes) or ``distances: {A-B: MM}``
(known distances between sockets).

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
other parts (a ballbar needs nothing fitted). A ``plane`` or ``fixed-point`` part that only
validates is a placement of its own instead: its planes or sockets are re-identified under each
model's robot (:func:`robcal.pipeline.contact.refit_errors`). A tracker-position and a
tracker-pose part in one campaign would be two tracker set-ups with the same parameter names:
refused.

:func:`calibrate_campaign` builds one problem per instrument (:class:`~robcal.problems.Problem`
for draw-wire stations and tracker positions, :class:`~robcal.problems.PoseProblem`,
:class:`~robcal.problems.PairProblem`), combines them weighted by each one's stated sigma
(:class:`~robcal.problems.CombinedProblem`), analyses identifiability, fits (MAP by default, as
:func:`robcal.calibration.calibrate`) and validates every part with validation rows against the
same two baselines and by the same sign test. No printing.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from robcal import instruments
from robcal.errors import DataError, InputError
from robcal.io import yaml_text
from robcal.io.contact_file import (
    ContactColumns,
    ContactDataset,
    contact_columns_from_doc,
    parse_distances,
    read_contact_file,
)
from robcal.io.dataset import (
    ColumnMap,
    Dataset,
    column_map_from_doc,
    known_keys,
    read_dataset,
)
from robcal.io.pair_file import PairColumns, PairDataset, read_pair_file
from robcal.io.pose_file import PoseColumns, PoseDataset, pose_columns_from_doc, read_pose_file
from robcal.pipeline.contact import CONTACT, check_contact_file
from robcal.pipeline.options import CalibrationOptions
from robcal.pipeline.prepare import prepare
from robcal.robot import Robot
from robcal.sanity import check_joint_units, check_pair_lengths
from robcal.splits import parse_split, split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


#: The instruments a campaign part may name (the registry's names; aliases are read as these).
INSTRUMENTS = instruments.names()
#: Top-level keys of a campaign file, and the keys of one part.
CAMPAIGN_KEYS = ("parts", "description")
PART_KEYS = ("name", "instrument", "file", "columns", "units", "sigma", "decimal", "sheet",
             "orientation", "poses", "use", "rows", "identify_rows", "validate_rows", "radius",
             "distances", "temperature_c", "segments")  # fmt: skip
#: The instruments whose parts may be split into runs (``segments``): a re-zeroed draw-wire
#: sensor, a moved tracker.
SEGMENTED = ("drawwire", "tracker-position")
#: The description of the campaign :func:`contact_file_part` makes of one ``--data`` file.
ONE_FILE = "one --data file"
USES = ("identify", "validate", "both")
PAIR_COLUMN_KEYS = ("a_joints", "b_joints", "length", "a_pose", "b_pose", "pose_joints")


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
    columns : ColumnMap, PoseColumns, PairColumns or ContactColumns
    sigma : float
        Stated accuracy of one reading (mm; of one position coordinate for a 6D part).
    use : {"identify", "validate", "both"}
    rows, identify_rows, validate_rows : tuple of int, optional
        File row numbers (header = row 1).
    subtract : tuple of 3 str, optional
        Columns subtracted from a tracker part's position columns.
    temperature_c : float, optional
        The arm's temperature (deg C) while the part was measured, for ``--extras thermal``
        (draw-wire, tracker-position and ballbar parts without a ``temperature_c`` column).
    segments : str, optional
        The part's runs (:mod:`robcal.segments`): ``"auto"`` or file rows (header = row 1)
        where a new run starts, ``"71,141"``; None: as ``--segments`` says.
    """

    name: str
    instrument: str
    file: Path
    columns: ColumnMap | PoseColumns | PairColumns | ContactColumns
    sigma: float
    use: str = "both"
    rows: tuple[int, ...] | None = None
    identify_rows: tuple[int, ...] | None = None
    validate_rows: tuple[int, ...] | None = None
    subtract: tuple[str, str, str] | None = None
    temperature_c: float | None = None
    segments: str | None = None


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
            known_keys(doc, CAMPAIGN_KEYS, where, "")
        raise DataError(f"{where}: expected a mapping with 'parts', a list of measurement files "
                        "(each with 'instrument' and 'file')")  # fmt: skip
    known_keys(doc, CAMPAIGN_KEYS, where, "")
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
    known_keys(entry, PART_KEYS, where, prefix)
    for key in ("instrument", "file"):
        if not entry.get(key):
            raise DataError(f"{where}: field '{prefix}{key}' is missing")
    try:
        instrument = instruments.get(str(entry["instrument"]), f"field '{prefix}instrument'").name
    except InputError as exc:
        raise DataError(f"{where}: {exc}") from None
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
                                        "orientation", "radius", "distances")
           if key in entry}  # fmt: skip
    columns, sigma, subtract = _columns(instrument, sub, entry, where, prefix, folder)
    return Part(name, instrument, file, columns, sigma, use, rows["rows"], rows["identify_rows"],
                rows["validate_rows"], subtract, _temperature(entry, instrument, at),
                _segments(entry, instrument, at))  # fmt: skip


def _segments(entry: dict[str, Any], instrument: str, at: str) -> str | None:
    """A part's ``segments`` key: ``auto`` or file rows where a new run starts (checked as
    ``--segments`` is), for draw-wire and tracker-position parts."""
    from robcal.segments import parse_segments

    value = entry.get("segments")
    if value is None:
        return None
    if instrument not in SEGMENTED:
        raise DataError(f"{at}: segments splits a {' or '.join(SEGMENTED)} part into runs, not "
                        f"a {instrument} part (a ballbar re-seated between runs is not fitted "
                        "run by run yet); drop the key")  # fmt: skip
    plain = isinstance(value, int | str) and not isinstance(value, bool)
    text = str(value).strip() if plain else ""
    try:
        if not text:
            raise InputError(
                f"{value!r} is not 'auto' or rows; expected 'auto' or a comma list "
                "of file rows (header = row 1) where a new run starts, e.g. 71,141"
            )
        parse_segments(text)
    except InputError as exc:
        raise DataError(f"{at}: segments: {str(exc).removeprefix('--segments: ')}") from None
    return text


def _temperature(entry: dict[str, Any], instrument: str, at: str) -> float | None:
    """A part's ``temperature_c`` key (deg C): draw-wire and tracker-position parts only."""
    if entry.get("temperature_c") is None:
        return None
    if instrument not in ("drawwire", "tracker-position", "tracker-pose", "ballbar"):
        raise DataError(f"{at}: temperature_c is read for drawwire, tracker-position, "
                        "tracker-pose and ballbar parts")  # fmt: skip
    try:
        value = float(entry["temperature_c"])
    except (TypeError, ValueError):
        value = float("nan")
    if not (np.isfinite(value) and -50.0 <= value <= 100.0):
        raise DataError(f"{at}: temperature_c must be a temperature in deg C (-50 to 100), got "
                        f"{entry['temperature_c']!r}")  # fmt: skip
    return value


def _columns(
    instrument: str,
    sub: dict[str, Any],
    entry: dict[str, Any],
    where: str,
    prefix: str,
    folder: Path,
) -> tuple[ColumnMap | PoseColumns | PairColumns | ContactColumns, float,
           tuple[str, str, str] | None]:  # fmt: skip
    """A part's column map, its stated sigma and its subtracted columns."""
    for key, owner in (("radius", "plane"), ("distances", "fixed-point")):
        if key in sub and instrument != owner:
            raise DataError(f"{where}: field '{prefix}{key}' is for {owner} parts")
    if instrument in CONTACT:
        cc = contact_columns_from_doc(instrument, sub, where, prefix)
        return cc, instruments.default_sigma(instrument) if cc.sigma is None else cc.sigma, None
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
    sigma = instruments.default_sigma(instrument) if cmap.sigma is None else float(cmap.sigma)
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
        known_keys(section, known, where, f"{prefix}{name}.")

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
    return pc, instruments.default_sigma("ballbar") if pc.sigma is None else float(pc.sigma), None


# --- reading a part ------------------------------------------------------------------------


Data = Dataset | PairDataset | PoseDataset | ContactDataset


def n_rows(data: Data) -> int:
    return data.n_pairs if isinstance(data, PairDataset) else data.n_poses


def select_rows(data: Data, keep: IntArray) -> Data:
    """Rows ``keep`` (indices) of any part's data."""
    if isinstance(data, Dataset | PairDataset | ContactDataset):
        return data.select(keep)
    temps = None if data.temperature_c is None else data.temperature_c[keep]
    return replace(data, q=data.q[keep], positions=data.positions[keep],
                   rotations=data.rotations[keep], rows=data.rows[keep],
                   temperature_c=temps)  # fmt: skip


def row_indices(data: Data, rows: Sequence[int], what: str) -> IntArray:
    """Indices of the file rows ``rows`` in ``data``; a row it lacks is an error."""
    have = {int(r): i for i, r in enumerate(data.rows)}
    missing = [r for r in rows if r not in have]
    if missing:
        span = f"rows {int(data.rows.min())}-{int(data.rows.max())}" if data.rows.size else "none"
        raise DataError(f"{data.path}: {what} names row {missing[0]}, which holds no data "
                        f"({len(missing)} such row(s); the file's data rows: {span})")  # fmt: skip
    return np.array([have[r] for r in rows], dtype=np.intp)


def subtracted(data: Dataset, columns: tuple[str, str, str]) -> Dataset:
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


def check_temperatures(
    parts: Sequence[tuple[str, Data]], opts: CalibrationOptions, where: str, notes: list[str]
) -> None:
    """With ``--extras thermal``: the parts' temperatures (``(name, data)`` each) together
    change by at least :data:`robcal.problems.thermal.MIN_SPAN_C`; parts that carry none are
    named (their arm is taken at the reference temperature)."""
    from robcal.problems.thermal import TEMPERATURE, check_span

    if "thermal" not in {e.partition(":")[0] for e in opts.extras}:
        return

    def temperatures(d: Data) -> FloatArray | None:
        if isinstance(d, PairDataset) and d.temperature_c is not None:
            return d.temperature_c[np.unique(d.pairs)]
        if isinstance(d, PoseDataset):
            return d.temperature_c
        return d.derived.get(TEMPERATURE) if isinstance(d, Dataset) else None

    seen = [t for _, d in parts if (t := temperatures(d)) is not None]
    check_span(np.concatenate(seen) if seen else np.zeros(0), where)
    bare = [name for name, d in parts if temperatures(d) is None]
    if bare:
        notes.append(f"--extras thermal: part(s) {', '.join(bare)} carry no temperature (contact "
                     "files are not read for one): their arm is taken at the reference "
                     "temperature")  # fmt: skip


def pair_temperatures(pairs: Sequence[PairDataset | PoseDataset]) -> dict[str, FloatArray]:
    """The pose data of ballbar or 6D pose files' poses, concatenated: each pose's temperature
    (deg C) for ``--extras thermal``; empty unless every file has them."""
    from robcal.problems.thermal import TEMPERATURE

    temps = [d.temperature_c for d in pairs]
    if not temps or any(t is None for t in temps):
        return {}
    return {TEMPERATURE: np.concatenate([t for t in temps if t is not None])}


def at_temperature(data: Dataset, value: float, name: str) -> Dataset:
    """``data`` with every row at ``value`` deg C (a part's ``temperature_c`` key), as if the
    file had that column; a file that has one too is refused."""
    from robcal.problems.thermal import TEMPERATURE

    if TEMPERATURE in data.others:
        raise DataError(f"part {name!r}: {data.path} has a {TEMPERATURE} column and the part a "
                        f"{TEMPERATURE} key; drop one")  # fmt: skip
    cells = np.full(data.n_poses, repr(value))
    return replace(data, others={**data.others, TEMPERATURE: cells})


def check_limits(q: FloatArray, rows: IntArray, robot: Robot, where: str) -> None:
    """Refuse a joint value outside the robot's limits (``rows``: each configuration's row)."""
    bad = np.argwhere((q < robot.q_min - 1e-12) | (q > robot.q_max + 1e-12))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise DataError(f"{where} row {int(rows[i])}: joint {j + 1} at "
                        f"{np.degrees(q[i, j]):g} deg is outside its limits "
                        f"[{np.degrees(robot.q_min[j]):g}, {np.degrees(robot.q_max[j]):g}] deg "
                        f"of robot {robot.name}")  # fmt: skip


def read_part(part: Part, robot: Robot, options: CalibrationOptions, notes: list[str]) -> Data:
    """The part's file, its ``rows:`` kept, checked as ``calibrate`` checks one file."""
    n = robot.n_joints
    data: Data
    if part.instrument == "ballbar":
        assert isinstance(part.columns, PairColumns)
        data = read_pair_file(part.file, n, part.columns)
        if part.temperature_c is not None:
            if data.temperature_c is not None:
                raise DataError(f"part {part.name!r}: {data.path} has a temperature_c column and "
                                "the part a temperature_c key; drop one")  # fmt: skip
            data = replace(data, temperature_c=np.full(data.q.shape[0], part.temperature_c))
    elif part.instrument == "tracker-pose":
        assert isinstance(part.columns, PoseColumns)
        data = read_pose_file(part.file, n, part.columns)
        if part.temperature_c is not None:
            if data.temperature_c is not None:
                raise DataError(f"part {part.name!r}: {data.path} has a temperature_c column and "
                                "the part a temperature_c key; drop one")  # fmt: skip
            data = replace(data, temperature_c=np.full(data.q.shape[0], part.temperature_c))
    elif part.instrument in CONTACT:
        assert isinstance(part.columns, ContactColumns)
        data = read_contact_file(part.file, n, replace(part.columns, sigma=part.sigma))
    else:
        assert isinstance(part.columns, ColumnMap)
        data = read_dataset(part.file, n, replace(part.columns, sigma=part.sigma))
        if part.subtract:
            data = subtracted(data, part.subtract)
        if part.temperature_c is not None:
            data = at_temperature(data, part.temperature_c, part.name)
    if part.rows is not None:
        keep = row_indices(data, part.rows, "rows:")
        left = n_rows(data) - keep.size
        if left:
            notes.append(f"part {part.name!r}: {left} row(s) of {part.file.name} not used "
                         "(outside the part's rows: key)")  # fmt: skip
        data = select_rows(data, keep)
    if isinstance(data, Dataset):
        data, _, _ = prepare(data, robot, options, notes, whole=False)
        if data.ignored:
            notes.append(f"part {part.name!r}: columns not used: {', '.join(data.ignored)}")
    elif isinstance(data, PairDataset):
        used = np.zeros(data.q.shape[0], dtype=bool)
        row_of = np.zeros(data.q.shape[0], dtype=np.intp)
        for side in (1, 0):  # a pose used by several pairs is named by its first pair's row
            row_of[data.pairs[::-1, side]] = data.rows[::-1]
            used[data.pairs[:, side]] = True
        check_limits(data.q[used], row_of[used], robot, data.path)
        check_pair_lengths(data, robot)
    else:
        if isinstance(data, ContactDataset):
            check_joint_units(data, robot)  # before the limits, whose message would mislead
        check_limits(data.q, data.rows, robot, data.path)
        if isinstance(data, ContactDataset):
            check_contact_file(robot, data, part.sigma)
        if isinstance(data, ContactDataset) and data.ignored:
            notes.append(f"part {part.name!r}: columns not used: {', '.join(data.ignored)}")
    return data


def roles(
    part: Part, data: Data, options: CalibrationOptions, notes: list[str]
) -> tuple[IntArray, IntArray, list[IntArray] | None]:
    """Indices of the part's identify and validate rows, and its k folds when a part split as
    ``calibrate`` splits one file is cross-validated (``options.kfold > 1``: it then identifies
    on every row and each fold is validated by a fit without it)."""
    n = n_rows(data)
    every = np.arange(n, dtype=np.intp)
    none = np.zeros(0, dtype=np.intp)
    if part.use == "identify":
        return every, none, None
    if part.use == "validate":
        return none, every, None
    ident = (None if part.identify_rows is None else
             row_indices(data, part.identify_rows, "identify_rows:"))  # fmt: skip
    val = (None if part.validate_rows is None else
           row_indices(data, part.validate_rows, "validate_rows:"))  # fmt: skip
    if ident is None and val is None:
        spec = parse_split(options.split)
        groups = None
        if spec.kind == "column" and spec.column:
            if not isinstance(data, Dataset):
                raise InputError(f"--split {options.split}: part {part.name!r} ({part.instrument}) "
                                 "has no such column to split by; split it with identify_rows or "
                                 "validate_rows")  # fmt: skip
            groups = data.groups(spec.column)
        folds, fit = split(n, spec, options.holdout, options.kfold, options.seed, groups,
                           data.path)  # fmt: skip
        if options.kfold > 1:
            return every, every, folds
        return fit, folds[0], None
    if ident is not None and val is not None:
        both = np.intersect1d(ident, val)
        if both.size:
            raise DataError(f"{data.path}: row {int(data.rows[both[0]])} is in both identify_rows "
                            "and validate_rows")  # fmt: skip
        left = n - ident.size - val.size
        if left:
            notes.append(f"part {part.name!r}: {left} row(s) in neither identify_rows nor "
                         "validate_rows, not used")  # fmt: skip
        return np.sort(ident), np.sort(val), None
    if ident is not None:
        return np.sort(ident), np.setdiff1d(every, ident), None
    assert val is not None
    return np.setdiff1d(every, val), np.sort(val), None


def contact_file_part(
    path: Path,
    instrument: str | None,
    columns: dict[str, Any],
    foreign: Sequence[str] = (),
) -> Part:
    """One contact file (``calibrate --instrument plane|fixed-point --data FILE``) as the one
    part of a campaign, split as ``calibrate`` splits a file.

    ``columns`` holds :class:`~robcal.io.contact_file.ContactColumns`' fields as given (None:
    the default); ``foreign`` names the options given that describe a file of readings
    (``--distance``, ``--position``, ...), refused.

    Raises
    ------
    InputError
        No ``--instrument``, one that is not a contact instrument, or an option that does not
        apply.
    """
    if instrument is None:
        raise InputError("--label, --distances and --probe-radius describe a contact file: "
                         "add --instrument plane or --instrument fixed-point")  # fmt: skip
    name = instruments.get(instrument, "--instrument").name
    if name not in CONTACT:
        raise InputError(f"--instrument {name}: a draw-wire or tracker file is told by its "
                         "columns (--position for a tracker) without --instrument; a ballbar or "
                         "6D file goes in a campaign file (--campaign); --instrument takes "
                         f"{' or '.join(CONTACT)}")  # fmt: skip
    if foreign:
        raise InputError(f"{', '.join(foreign)}: for a file of readings (its columns, its "
                         f"outliers, its close poses); a {name} file holds joints and a label "
                         "column (--label)")  # fmt: skip
    given = {k: v for k, v in columns.items() if v is not None}
    distances = given.pop("distances", None)
    if distances is not None:
        if name != "fixed-point":
            raise InputError("--distances: known distances are between sockets "
                             "(--instrument fixed-point)")  # fmt: skip
        given["distances"] = parse_distances(distances, "--distances")
    if given.get("radius") and name != "plane":
        raise InputError("--probe-radius: a probe radius applies to --instrument plane")
    cc = ContactColumns(name, **given)
    sigma = instruments.default_sigma(name) if cc.sigma is None else cc.sigma
    return Part(path.stem, name, path, cc, sigma)
