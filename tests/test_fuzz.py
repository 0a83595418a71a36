"""Fuzzing ``robcal calibrate`` with malformed inputs (issue 10, item 9).

Each example starts from a clean simulated draw-wire campaign (60 poses, the paper's errors) and
the clean ER20-C10 robot file, applies one to three mutations drawn by hypothesis, writes the
files by hand (so that a duplicated header really is duplicated) and runs ``robcal calibrate``
in-process. The mutations: cells replaced by junk (text, empty, nan, ``1,5``, ``1e400``, numbers
beyond any limit or reach) or by a distance off by 300 mm or more; units swapped (distances in
metres, joints in radians, or ``--length-unit m`` / ``--joint-unit rad`` on a clean file);
columns dropped, duplicated (the same header twice) or renamed (unknown names, one or all joints
to a known alias); rows shuffled; a byte order mark; CRLF line ends; an empty, header-only or
truncated file; and in the robot file a number replaced by text or ``1e9``, a unit label
swapped, a field dropped, a list shortened, or consistent conversions to m and rad.

An oracle that knows only the documented file formats (joint columns ``j1..`` or an alias,
``distance``, an optional ``station``; the robot file's fields and defaults) judges the mutated
inputs, independently of robcal's own checks:

- **clean**: the data mean the same (rows shuffled, a byte order mark, CRLF line ends, every
  joint renamed to a known alias, consistent unit conversions, a change to an ignored column):
  robcal must calibrate (exit 0) and the validation RMS must be below 0.05 mm (the noise is
  0.0115 mm);
- **neutral**: the data still mean the same but are odd (an ignored column named twice, the last
  line cut inside an ignored column): exit 0 (calibrated correctly) or exit 2;
- **bad**: anything else: exit 2 with exactly one line ``robcal: error: ...``, or exit 1 (the fit
  did not help); never exit 0, never a ``calibrated_robot.yaml``.

Whatever the class: no exception escapes and no traceback is printed.

CI runs 25 derandomized examples (well under a minute). The longer, random run::

    ROBCAL_FUZZ_EXAMPLES=500 pytest tests/test_fuzz.py -q
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import os
import random
import re
import shutil
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

from robcal.cli import app
from robcal.io import load_robot
from robcal.io.robot_file import robot_to_yaml

EXAMPLES = int(os.environ.get("ROBCAL_FUZZ_EXAMPLES", "25"))
#: The clean campaign's validation RMS is 0.017 mm; noise alone is 0.0115 mm.
RMS_LIMIT_MM = 0.05
N_POSES = 60
N_JOINTS = 6

runner = CliRunner()


# --- the clean inputs, made once ---------------------------------------------------------------
@dataclass(frozen=True)
class Base:
    header: tuple[str, ...]
    cells: tuple[tuple[str, ...], ...]  # columns, as written by `robcal simulate`
    robot: dict[str, Any]  # the clean robot file, parsed


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Base:
    folder = tmp_path_factory.mktemp("fuzz-base")
    res = runner.invoke(
        app, ["simulate", "--poses", str(N_POSES), "--errors", "paper", "--out", str(folder)]
    )
    assert res.exit_code == 0, res.output
    table = pd.read_csv(folder / "data.csv", dtype=str, keep_default_na=False)
    assert list(table.columns) == [*(f"j{k}" for k in range(1, 7)), "distance", "true_distance"]
    cells = tuple(tuple(table[c]) for c in table.columns)
    return Base(tuple(table.columns), cells, yaml.safe_load(robot_to_yaml(load_robot("er20_c10"))))


# --- the mutated case --------------------------------------------------------------------------
@dataclass
class Column:
    name: str
    role: str  # "j1".."j6", "distance" or "ignored": what the values are
    cells: list[str]
    dirty: list[bool]  # cell replaced by junk
    scale: int = 0  # distances: times divided by 1000; joints: times converted deg -> rad


@dataclass
class Case:
    columns: list[Column]
    robot: dict[str, Any]
    robot_file: bool = False  # pass the (possibly mutated) YAML instead of the built-in name
    length_flag: bool = False  # --length-unit m
    joint_flag: bool = False  # --joint-unit rad
    bom: bool = False
    crlf: bool = False
    truncate: int | None = None  # cut the last line (drawn position, mapped when writing)
    empty: bool = False
    header_only: bool = False
    cut: str = ""  # how the last line was cut when written: "", "used" or "ignored"
    sentinels: dict[str, str] = field(default_factory=dict)  # YAML text to put back literally

    @property
    def n_rows(self) -> int:
        return len(self.columns[0].cells) if self.columns else 0


def _case(base: Base) -> Case:
    roles = {f"j{k}": f"j{k}" for k in range(1, 7)} | {"distance": "distance"}
    cols = [
        Column(name, roles.get(name, "ignored"), list(cells), [False] * len(cells))
        for name, cells in zip(base.header, base.cells, strict=True)
    ]
    return Case(cols, copy.deepcopy(base.robot))


# Junk for a cell. Every number here is impossible in a joint column (beyond any limit, in deg or
# rad) and in a distance column (negative, or farther from the others than the tool can move).
JUNK = ["abc", "", " ", "nan", "NaN", "1,5", "--", "1e400", "inf", "1.2.3", "12abc", "1e6",
        "-1e6", "1e12", "-99999", "99999"]  # fmt: skip
#: A distance off by this much (mm) is a wrong reading: 30,000 times the noise or more.
SHIFTS_MM = [300.0, -300.0, 1000.0, -1000.0]
UNKNOWN_NAMES = ["J1x", "joint", "dist", "value", "", "Distance", "station", "Station"]
ALIASES = ["q{}", "joint_{}", "joint{}", "a{}", "J{}", "Q{}", "Joint_{}"]
JOINT_PATTERNS = [re.compile(p.format(r"([1-9][0-9]*)")) for p in ("j{}", "q{}", "joint_{}",
                  "joint{}", "a{}")]  # fmt: skip
ROBOT_TEXT = ["abc", "", "1,5", "--", "nan", "twelve", "1e400"]
LENGTH_FIELDS = [("mdh", "a"), ("mdh", "d"), ("base", "x"), ("base", "y"), ("base", "z"),
                 ("tool", "x"), ("tool", "y"), ("tool", "z")]  # fmt: skip
ANGLE_FIELDS = [("mdh", "alpha"), ("mdh", "theta"), ("limits", "min"), ("limits", "max"),
                ("base", "rx"), ("base", "ry"), ("base", "rz")]  # fmt: skip
LISTS = [("mdh", "alpha"), ("mdh", "a"), ("mdh", "theta"), ("mdh", "d"), ("limits", "min"),
         ("limits", "max"), ("joints",)]  # fmt: skip
DROPPABLE = [("name",), ("description",), ("source",), ("convention",), ("units",),
             ("units", "length"), ("units", "angle"), ("joints",), ("mdh",), ("mdh", "alpha"),
             ("mdh", "a"), ("mdh", "theta"), ("mdh", "d"), ("limits",), ("limits", "min"),
             ("limits", "max"), ("base",), ("tool",), ("base", "x"), ("tool", "z")]  # fmt: skip
NUMBERS = [(*f, i) for f in LISTS[:6] for i in range(N_JOINTS)] + [
    (frame, k) for frame, keys in (("base", ("x", "y", "z", "rx", "ry", "rz")), ("tool", "xyz"))
    for k in keys
]  # fmt: skip


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def _set(doc: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    """Set a leaf if its parents are still there (an earlier mutation may have dropped them)."""
    try:
        parent = _get(doc, path[:-1])
        present = path[-1] < len(parent) if isinstance(parent, list) else path[-1] in parent
    except (KeyError, IndexError, TypeError):
        return
    if present:
        parent[path[-1]] = value


def _number_text(value: float) -> str:
    return repr(float(value))


def apply(case: Case, m: tuple[Any, ...]) -> None:
    """Apply mutation ``m`` (a tuple: kind, parameters) to ``case``."""
    kind, *args = m
    cols = case.columns
    if kind == "junk" and cols:
        row, col, text = args
        c = cols[col % len(cols)]
        c.cells[row % case.n_rows], c.dirty[row % case.n_rows] = text, True
    elif kind == "junk_in":  # in the first column holding that role, if any
        row, role, text = args
        for c in (c for c in cols if c.role == role):
            c.cells[row], c.dirty[row] = text, True
            break
    elif kind == "shift":  # a plausible but wrong reading: the distance off by MM
        row, delta = args
        for c in (c for c in cols if c.role == "distance" and not c.dirty[row]):
            c.cells[row] = _number_text(float(c.cells[row]) + delta * 1e-3**c.scale)
            c.dirty[row] = True
            break
    elif kind in ("metres_declared", "radians_declared"):  # converted and declared: the same data
        apply(case, ("length_to_m",) if kind == "metres_declared" else ("joints_to_rad",))
        apply(case, ("flag_length_m",) if kind == "metres_declared" else ("flag_joint_rad",))
    elif kind in ("length_to_m", "joints_to_rad"):
        for c in cols:
            if (kind == "length_to_m") == (c.role == "distance") and c.role != "ignored":
                factor = 1e-3 if kind == "length_to_m" else math.pi / 180.0
                c.cells = [v if d else _number_text(float(v) * factor)
                           for v, d in zip(c.cells, c.dirty, strict=True)]  # fmt: skip
                c.scale += 1
    elif kind == "flag_length_m":
        case.length_flag = True
    elif kind == "flag_joint_rad":
        case.joint_flag = True
    elif kind == "drop" and len(cols) > 1:
        del cols[args[0] % len(cols)]
    elif kind == "duplicate" and cols:
        col, source = args
        named, values = cols[col % len(cols)], cols[(col if source is None else source) % len(cols)]
        dup = Column(named.name, values.role, list(values.cells), list(values.dirty), values.scale)
        cols.insert(col % len(cols) + 1, dup)
    elif kind == "rename" and cols:
        cols[args[0] % len(cols)].name = args[1]
    elif kind == "alias":
        for c in cols:
            if c.role != "ignored" and c.role.startswith("j"):
                c.name = args[0].format(c.role[1:])
    elif kind == "alias_one":
        joints = [c for c in cols if c.role.startswith("j")]
        if joints:
            c = joints[args[1] % len(joints)]
            c.name = args[0].format(c.role[1:])
    elif kind == "shuffle":
        order = list(range(case.n_rows))
        random.Random(args[0]).shuffle(order)
        for c in cols:
            c.cells, c.dirty = [c.cells[i] for i in order], [c.dirty[i] for i in order]
    elif kind == "bom":
        case.bom = True
    elif kind == "crlf":
        case.crlf = True
    elif kind == "truncate":
        case.truncate = args[0]
    elif kind == "empty":
        case.empty = True
    elif kind == "header_only":
        case.header_only = True
    elif kind.startswith("robot_"):
        case.robot_file = True
        _apply_robot(case, kind, args)


def _apply_robot(case: Case, kind: str, args: list[Any]) -> None:
    doc = case.robot
    if kind == "robot_text":
        _set(doc, NUMBERS[args[0] % len(NUMBERS)], args[1])
    elif kind == "robot_1e9":  # written as the literal 1e9 (YAML 1.1 reads it as text)
        token = f"__SENTINEL_{len(case.sentinels)}__"
        case.sentinels[token] = "1e9"
        _set(doc, NUMBERS[args[0] % len(NUMBERS)], token)
    elif kind == "robot_unit_label":  # the label only: the values stay as they are
        key = args[0]
        units = doc.get("units")
        if isinstance(units, dict) and key in units:
            swap = {"mm": "m", "m": "mm", "deg": "rad", "rad": "deg"}
            units[key] = swap.get(units[key], units[key])
    elif kind == "robot_convert":  # values and label: the same robot
        key = args[0]
        units = doc.get("units")
        if not (isinstance(units, dict) and units.get(key) in ("mm", "m", "deg", "rad")):
            return
        to_other = {"mm": 1e-3, "m": 1e3, "deg": math.pi / 180, "rad": 180 / math.pi}
        factor = to_other[units[key]]
        for path in LENGTH_FIELDS if key == "length" else ANGLE_FIELDS:
            try:
                value = _get(doc, path)
            except (KeyError, TypeError):
                continue
            if isinstance(value, list):
                _set(doc, path, [v * factor if _is_num(v) else v for v in value])
            elif _is_num(value):
                _set(doc, path, value * factor)
        units[key] = {"mm": "m", "m": "mm", "deg": "rad", "rad": "deg"}[units[key]]
    elif kind == "robot_drop":
        path = DROPPABLE[args[0] % len(DROPPABLE)]
        try:
            del _get(doc, path[:-1])[path[-1]]
        except (KeyError, TypeError):
            pass
    elif kind == "robot_shorten":
        try:
            value = _get(doc, LISTS[args[0] % len(LISTS)])
        except (KeyError, TypeError):
            return
        if isinstance(value, list) and value:
            value.pop()


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


# --- writing the files -------------------------------------------------------------------------
def _used_index(columns: list[Column]) -> int:
    """Index of the last column robcal reads (joints by any convention, distance, station)."""
    used = [i for i, c in enumerate(columns) if _looks_used(c.name)]
    return max(used) if used else 0


def _looks_used(name: str) -> bool:
    key = name.strip().lower()
    return key in ("distance", "station") or any(p.fullmatch(key) for p in JOINT_PATTERNS)


def write_csv(case: Case, path: Path) -> str:
    """Write the table by hand; return how the last line was cut ("", "used" or "ignored")."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([c.name for c in case.columns])
    if not case.header_only:
        writer.writerows(zip(*(c.cells for c in case.columns), strict=True))
    lines = buf.getvalue().split("\n")[:-1]
    cut = ""
    if case.truncate is not None and not case.header_only and len(lines) > 1:
        last = lines[-1]
        spans = _field_spans(last)
        used = _used_index(case.columns)
        start, end = spans[used] if used < len(spans) else (len(last), len(last))
        # a cut before the last field robcal reads (that field is then missing), or in the
        # ignored fields after it; never inside it (a shortened number is still a number)
        allowed = [*range(1, start), *range(end, len(last))]
        if allowed:
            at = allowed[case.truncate % len(allowed)]
            cut = "used" if at < start else "ignored"
            lines[-1] = last[:at]
    text = ("\r\n" if case.crlf else "\n").join(lines)
    if cut == "":
        text += "\r\n" if case.crlf else "\n"
    if case.empty:
        text = ""
    path.write_bytes((b"\xef\xbb\xbf" if case.bom else b"") + text.encode("utf-8"))
    return cut


def _field_spans(line: str) -> list[tuple[int, int]]:
    """(start, end) of each comma-separated field of ``line`` (quotes respected)."""
    spans, start, quoted = [], 0, False
    for i, ch in enumerate(line):
        if ch == '"':
            quoted = not quoted
        elif ch == "," and not quoted:
            spans.append((start, i))
            start = i + 1
    spans.append((start, len(line)))
    return spans


def write_robot(case: Case, path: Path) -> None:
    text = yaml.safe_dump(case.robot, sort_keys=False, default_flow_style=None)
    for token, literal in case.sentinels.items():
        text = text.replace(f"'{token}'", literal).replace(token, literal)
    path.write_text(text, encoding="utf-8")


# --- the oracle --------------------------------------------------------------------------------
def judge_table(case: Case, cut: str) -> tuple[str, list[str]]:
    """("clean" | "neutral" | "bad", reasons) for the table as written, from the documented
    format only."""
    if case.empty:
        return "bad", ["empty file"]
    if case.header_only:
        return "bad", ["header only"]
    bad: list[str] = []
    neutral: list[str] = []
    names = [c.name.strip() for c in case.columns]
    for name in sorted({n for n in names if n and names.count(n) > 1}):
        (bad if _looks_used(name) else neutral).append(f"column {name!r} named twice")
    # joints: one naming convention, joint k exactly once, holding joint k's values
    conventions: dict[int, dict[int, list[Column]]] = {}
    for c in case.columns:
        for p, pattern in enumerate(JOINT_PATTERNS):
            match = pattern.fullmatch(c.name.strip().lower())
            if match:
                conventions.setdefault(p, {}).setdefault(int(match.group(1)), []).append(c)
    if len(conventions) != 1:
        bad.append(f"{len(conventions)} joint naming conventions")
    else:
        found = next(iter(conventions.values()))
        if sorted(found) != list(range(1, N_JOINTS + 1)):
            bad.append(f"joint columns for joints {sorted(found)}")
        for k, cs in found.items():
            if len(cs) != 1 or cs[0].role != f"j{k}":
                bad.append(f"joint {k}: columns hold {[c.role for c in cs]}")
            elif any(cs[0].dirty):
                bad.append(f"junk in joint {k}")
            elif cs[0].scale != int(case.joint_flag):
                bad.append(f"joint {k}: {cs[0].scale} deg->rad, --joint-unit rad {case.joint_flag}")
    distance = [c for c in case.columns if c.name.strip() == "distance"]
    if len(distance) != 1 or distance[0].role != "distance":
        bad.append(f"columns named distance hold {[c.role for c in distance]}")
    elif any(distance[0].dirty):
        bad.append("junk in distance")
    elif distance[0].scale != int(case.length_flag):
        bad.append(f"distance: {distance[0].scale} mm->m, --length-unit m {case.length_flag}")
    if distance and any(n.lower() == "distance" and n != "distance" for n in names):
        neutral.append("a second column named like 'distance'")
    if any(n.lower() == "station" for n in names):
        bad.append("a column named like 'station' (not station labels)")
    if cut == "used":
        bad.append("last line cut before its last read field")
    elif cut == "ignored":
        neutral.append("last line cut in an ignored field")
    return ("bad", bad) if bad else ("neutral", neutral) if neutral else ("clean", [])


def robot_meaning(doc: Any) -> np.ndarray | None:
    """The robot file's values in mm and deg (the documented format: required name, units, mdh,
    limits; optional joints, base, tool, convention), or None if it is malformed."""

    def num(v: Any) -> float:
        if isinstance(v, str):
            return float(v)  # the format reads any text Python's float reads
        if not _is_num(v):
            raise TypeError(v)
        return float(v)

    def six(v: Any) -> list[float]:
        if not isinstance(v, list) or len(v) != N_JOINTS:
            raise TypeError(v)
        return [num(x) for x in v]

    try:
        str(doc["name"])
        if doc.get("convention", "mdh") != "mdh":
            return None
        mm = {"mm": 1.0, "m": 1000.0}[doc["units"]["length"]]
        deg = {"deg": 1.0, "rad": 180.0 / math.pi}[doc["units"]["angle"]]
        mdh, limits = doc["mdh"], doc["limits"]
        base, tool = doc.get("base") or {}, doc.get("tool") or {}
        joints = doc.get("joints") or [f"j{k}" for k in range(1, N_JOINTS + 1)]
        if not isinstance(joints, list) or len(joints) != N_JOINTS or "beta" in mdh:
            return None
        values = [
            *(deg * v for v in six(mdh["alpha"])), *(mm * v for v in six(mdh["a"])),
            *(deg * v for v in six(mdh["theta"])), *(mm * v for v in six(mdh["d"])),
            *(deg * v for v in six(limits["min"])), *(deg * v for v in six(limits["max"])),
            *(mm * num(base.get(k, 0.0)) for k in "xyz"),
            *(deg * num(base.get(k, 0.0)) for k in ("rx", "ry", "rz")),
            *(mm * num(tool.get(k, 0.0)) for k in "xyz"),
        ]  # fmt: skip
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return np.array(values)


def judge(case: Case, clean_robot: np.ndarray, cut: str) -> tuple[str, list[str]]:
    verdict, reasons = judge_table(case, cut)
    if case.robot_file:
        values = robot_meaning(case.robot)
        if values is None or not np.allclose(values, clean_robot, rtol=1e-9, atol=1e-9):
            return "bad", [*reasons, "robot file changed or malformed"]
    return verdict, reasons


_clean = robot_meaning(yaml.safe_load(robot_to_yaml(load_robot("er20_c10"))))
assert _clean is not None
CLEAN_ROBOT: np.ndarray = _clean


# --- the strategies ----------------------------------------------------------------------------
rows = st.integers(0, N_POSES - 1)
cols = st.integers(0, 11)  # modulo the current width
roles = st.sampled_from([*(f"j{k}" for k in range(1, N_JOINTS + 1)), "distance"])
numbers = st.integers(0, len(NUMBERS) - 1)
FLAGS = ["length_to_m", "joints_to_rad", "flag_length_m", "flag_joint_rad"]
benign = st.one_of(
    st.tuples(st.just("shuffle"), st.integers(0, 2**16)),
    st.tuples(st.just("bom")),
    st.tuples(st.just("crlf")),
    st.tuples(st.just("alias"), st.sampled_from(ALIASES)),
    st.tuples(st.sampled_from(["metres_declared", "radians_declared"])),
    st.tuples(st.just("robot_convert"), st.sampled_from(["length", "angle"])),
    st.tuples(st.just("robot_file")),
    st.tuples(st.just("junk_in"), rows, st.just("ignored"), st.sampled_from(JUNK)),
)
harmful_data = st.one_of(
    st.tuples(st.just("junk_in"), rows, roles, st.sampled_from(JUNK)),
    st.tuples(st.just("junk"), rows, cols, st.sampled_from(JUNK)),
    st.tuples(st.just("shift"), rows, st.sampled_from(SHIFTS_MM)),
    st.tuples(st.sampled_from(FLAGS)),
    st.tuples(st.sampled_from(["empty", "header_only"])),
    st.tuples(st.just("drop"), cols),
    st.tuples(st.just("duplicate"), cols, st.none() | cols),
    st.tuples(st.just("rename"), cols, st.sampled_from(UNKNOWN_NAMES)),
    st.tuples(st.just("alias_one"), st.sampled_from(ALIASES), st.integers(0, 5)),
    st.tuples(st.just("truncate"), st.integers(0, 200)),
)
harmful_robot = st.one_of(
    st.tuples(st.just("robot_text"), numbers, st.sampled_from(ROBOT_TEXT)),
    st.tuples(st.just("robot_1e9"), numbers),
    st.tuples(st.just("robot_unit_label"), st.sampled_from(["length", "angle"])),
    st.tuples(st.just("robot_drop"), st.integers(0, len(DROPPABLE) - 1)),
    st.tuples(st.just("robot_shorten"), st.integers(0, len(LISTS) - 1)),
)
# per mutation: about 2/5 benign, 2/5 a broken table, 1/5 a broken robot file
mutations = st.lists(
    st.one_of(benign, benign, harmful_data, harmful_data, harmful_robot), min_size=1, max_size=3
)


# --- running one example -----------------------------------------------------------------------
def run_case(case: Case, folder: Path) -> tuple[list[str], Result, list[str]]:
    """Write ``case`` into ``folder``, calibrate, return (args, result, written models)."""
    folder.mkdir(parents=True, exist_ok=True)
    data = folder / "data.csv"
    case.cut = write_csv(case, data)
    robot = "er20_c10"
    if case.robot_file:
        write_robot(case, folder / "robot.yaml")
        robot = str(folder / "robot.yaml")
    args = ["calibrate", "--robot", robot, "--data", str(data), "--out", str(folder / "out"),
            "--no-curve"]  # fmt: skip
    args += ["--length-unit", "m"] if case.length_flag else []
    args += ["--joint-unit", "rad"] if case.joint_flag else []
    res = runner.invoke(app, args)
    models = sorted(str(p.relative_to(folder)) for p in folder.rglob("calibrated_robot.yaml"))
    return args, res, models


def problems(verdict: str, res: Result, models: list[str], out: Path) -> list[str]:
    """What is wrong with robcal's answer to an input judged ``verdict``."""
    found: list[str] = []
    text = res.output
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        tb = "".join(traceback.format_exception(res.exception))
        found.append(f"unhandled exception: {res.exception!r}\n{tb}")
    if "Traceback" in text:
        found.append("a traceback in the output")
    if res.exit_code not in (0, 1, 2):
        found.append(f"exit code {res.exit_code}")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if res.exit_code == 2 and not (len(lines) == 1 and lines[0].startswith("robcal: error: ")):
        found.append(f"exit 2 without a one-line 'robcal: error: ' message ({len(lines)} lines)")
    if res.exit_code != 0 and models:
        found.append(f"exit {res.exit_code} but a model was written: {models}")
    if verdict == "bad" and res.exit_code == 0:
        found.append(f"exit 0 from bad input: a written model ({models})")
    if verdict == "clean" and res.exit_code != 0:
        found.append(f"clean input refused (exit {res.exit_code})")
    if verdict == "neutral" and res.exit_code == 1:
        found.append("input that means the same refused as a fit that did not help (exit 1)")
    if verdict in ("clean", "neutral") and res.exit_code == 0:
        if "out/calibrated_robot.yaml" not in models:
            found.append(f"exit 0 but no out/calibrated_robot.yaml ({models})")
        try:
            rms = json.loads((out / "result.json").read_text())["validation"]["after"]["rms"]
        except (OSError, KeyError, ValueError) as exc:
            found.append(f"exit 0 but no validation RMS in out/result.json ({exc!r})")
        else:
            if not rms < RMS_LIMIT_MM:
                found.append(f"validation RMS {rms:.4g} mm, expected < {RMS_LIMIT_MM} mm")
    return found


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize="ROBCAL_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    print_blob=True,
)
@given(mutations)
def test_calibrate_refuses_or_calibrates_correctly(
    base: Base, tmp_path_factory: pytest.TempPathFactory, muts: list[tuple[Any, ...]]
) -> None:
    case = _case(base)
    for m in muts:
        apply(case, m)
    folder = tmp_path_factory.mktemp("fuzz")
    args, res, models = run_case(case, folder)
    verdict, reasons = judge(case, CLEAN_ROBOT, case.cut)
    lines = res.output.splitlines()
    shown = lines if len(lines) <= 8 else [*lines[:3], "...", *lines[-4:]]
    note(f"mutations: {muts}\njudged {verdict}: {reasons}\nrobcal {' '.join(args[1:])}\n"
         f"exit {res.exit_code}:\n" + "\n".join(shown))  # fmt: skip
    found = problems(verdict, res, models, folder / "out")
    assert not found, "; ".join(found)
    shutil.rmtree(folder)  # a passing example's files (plots, report) are not kept
