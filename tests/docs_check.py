"""Run the documentation's blocks and check the figures it states (used by ``tests/test_docs.py``).

The documentation is ``README.md`` and every markdown page under ``docs/`` (:func:`doc_pages`:
the README, then the pages in ``mkdocs.yml``'s nav order, then any other page).

- Every fenced ``bash``/``sh``/``console`` and ``python`` block is run, in page order, unless
  the line just before its fence is ``<!-- not run: REASON -->``.
- Shell blocks hold ``robcal`` commands only (``\\`` continues a line, ``#`` starts a comment).
  They run as ``python -m robcal.cli ...`` in one temporary folder per page and section (``##``
  heading), so a section's later commands see its earlier outputs; ``tests/data`` and
  ``examples`` are linked into that folder, so the pages name the shipped files as a user in a
  clone would, and a path under ``../shared/datasets`` is mapped to its shipped subset by
  :data:`SHARED_SUBSETS`. Every command must exit 0, but a block's last one must exit N
  after the line ``<!-- exits N: REASON -->`` (a model robcal refuses exits 1).
- Python blocks are executed in one namespace per page and section, in that section's folder.
- A block followed by a ``text`` or ``output`` block must print that text: words equal, and each
  number equal to what was printed when rounded to the decimals the page shows.
- Figures stated in prose are checked by :data:`CLAIMS`: a pattern of the pages' text (all pages
  joined; a space in a pattern matches any run of whitespace, line breaks included) with one
  group per figure, and a function computing each figure from what the blocks ran.
- A figure that differs between machines (chaotic in round-off) is written as ``0.03 ± 0.01``,
  its spread stated where the reader sees it, and checked as within it (in prose, tables and
  ``text`` blocks alike).
- ``python tests/docs_check.py [--no-full] [SECTION ...]`` runs the blocks (of those sections:
  a ``##`` heading, a page such as ``docs/tutorials/planning.md``, or both as
  ``PAGE [SECTION]``) and prints every stated figure beside the computed one at full precision,
  with the BLAS libraries that ran: the way to compare machines and BLAS kernels.

:func:`check_figures` is a pure function of the pages' text and the blocks' results, so a test
can change a stated figure and see that it is reported.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shlex
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
DOCS = REPO / "docs"
MKDOCS = REPO / "mkdocs.yml"
#: Folders of the repository linked into every section's folder (when they exist).
LINKED = ("tests/data", "examples")

RUN_LANGS = ("bash", "sh", "console", "python")
OUTPUT_LANGS = ("text", "output")
NOT_RUN = re.compile(r"^<!--\s*not run:\s*(?P<reason>.+?)\s*-->\s*$")
#: ``<!-- exits N: REASON -->`` before a shell block: its last command must exit with status N
#: (a model robcal refuses exits 1), the others 0.
EXITS = re.compile(r"^<!--\s*exits\s+(?P<code>\d+):\s*(?P<reason>.+?)\s*-->\s*$")
FENCE = re.compile(r"^```(?P<lang>[\w+-]*)\s*$")

#: Files of ``../shared/datasets`` the pages may name, and the shipped subset that stands in
#: for each (relative to the repository root).
SHARED_SUBSETS = {
    "Series_C/measurements_random_poses.csv": "tests/data/ur10/series_c_subset.csv",
    "Series_D/measurements_iso_cubes.csv": "tests/data/ur10/series_d_subset.csv",
    "3D_UR5_uncalibrated_grid_cleaned.csv": "tests/data/ur5/grid_subset.csv",
    "3D_UR5_uncalibrated_random_cleaned.csv": "tests/data/ur5/random.csv",
}


def _nav_files(entries: Any) -> list[str]:
    files: list[str] = []
    for entry in entries if isinstance(entries, list) else [entries]:
        if isinstance(entry, str):
            files.append(entry)
        elif isinstance(entry, dict):
            for value in entry.values():
                files += _nav_files(value)
    return files


def nav_pages() -> list[str]:
    """The pages of ``mkdocs.yml``'s nav, in nav order, relative to ``docs/``."""
    import yaml

    config = yaml.safe_load(MKDOCS.read_text(encoding="utf-8"))
    return [f for f in _nav_files(config.get("nav", [])) if not f.startswith(("http:", "https:"))]


def doc_pages() -> dict[str, str]:
    """``{path: text}`` of the documentation, in the order its blocks run: ``README.md``, the
    pages of the nav in nav order, then every other markdown page under ``docs/`` (sorted)."""
    names = ["README.md"] + [f"docs/{f}" for f in nav_pages()]
    names += sorted(str(p.relative_to(REPO)) for p in DOCS.rglob("*.md")
                    if str(p.relative_to(REPO)) not in names)  # fmt: skip
    return {n: (REPO / n).read_text(encoding="utf-8") for n in names if (REPO / n).is_file()}


def joined(pages: Mapping[str, str]) -> str:
    """The text of all pages, one after another: what :data:`CLAIMS` are searched in."""
    return "\n".join(pages.values())


@dataclass
class Block:
    """A fenced block of a page."""

    index: int
    lang: str
    text: str
    line: int  # of the opening fence, 1-based
    section: str
    skip: str | None = None  # the reason of a ``not run`` marker
    exits: int = 0  # the last command's exit status (an ``exits N`` marker)
    expected: str | None = None  # the text block that follows it
    page: str = "README.md"

    @property
    def runs(self) -> bool:
        return self.lang in RUN_LANGS

    @property
    def key(self) -> tuple[str, str]:
        """``(page, section)``: the folder and namespace it runs in."""
        return (self.page, self.section)

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line} [{self.section}]"


def parse_pages(pages: Mapping[str, str]) -> list[Block]:
    """Every fenced block of every page, in page order, numbered across pages."""
    blocks: list[Block] = []
    for page, text in pages.items():
        blocks += parse_blocks(text, page, start=len(blocks))
    return blocks


def parse_blocks(text: str, page: str = "README.md", start: int = 0) -> list[Block]:
    """Every fenced block of ``text``, with its section, marker and expected output."""
    lines = text.splitlines()
    blocks: list[Block] = []
    section = "(top)"
    previous_end = -1
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("## "):
            section = line[3:].strip()
        m = FENCE.match(line)
        if m is None:
            i += 1
            continue
        end = i + 1
        while end < len(lines) and lines[end].strip() != "```":
            end += 1
        marker = NOT_RUN.match(lines[i - 1].strip()) if i > 0 else None
        exits = EXITS.match(lines[i - 1].strip()) if i > 0 else None
        block = Block(
            index=start + len(blocks),
            lang=m["lang"],
            text="\n".join(lines[i + 1 : end]) + "\n",
            line=i + 1,
            section=section,
            skip=marker["reason"] if marker else None,
            exits=int(exits["code"]) if exits else 0,
            page=page,
        )
        if block.lang in OUTPUT_LANGS:
            previous = blocks[-1] if blocks else None
            between = lines[previous_end + 1 : i] if previous else []
            if previous and previous.runs and all(not s.strip() or s.strip() == "prints"
                                                  for s in between):  # fmt: skip
                previous.expected = block.text
        blocks.append(block)
        previous_end = end
        i = end + 1
    return blocks


def shell_commands(text: str) -> list[list[str]]:
    """The commands of a shell block: continuation lines joined, comments and prompts dropped."""
    joined = re.sub(r"\\\n", " ", text)
    commands = []
    for line in joined.splitlines():
        line = line.strip()
        if line.startswith("$ "):
            line = line[2:]
        words = shlex.split(line, comments=True)
        if words:
            commands.append(words)
    return commands


@dataclass
class BlockResult:
    block: Block
    output: str = ""
    error: str | None = None  # why the block failed
    skipped: str | None = None


Key = tuple[str, str]  # (page, section)


@dataclass
class Run:
    """What running the pages' blocks gave, by ``(page, section)``."""

    results: list[BlockResult]
    folders: dict[Key, Path]
    namespaces: dict[Key, dict[str, Any]]
    cache: dict[str, Any] = field(default_factory=dict)

    def folder(self, key: Key) -> Path:
        return self.folders[key]

    def namespace(self, key: Key) -> dict[str, Any]:
        return self.namespaces[key]

    def json(self, key: Key, path: str) -> Any:
        name = f"{key}/{path}"
        if name not in self.cache:
            self.cache[name] = json.loads((self.folder(key) / path).read_text())
        return self.cache[name]


def _map_path(word: str) -> str:
    if "../shared/datasets/" not in word:
        return word
    tail = word.split("../shared/datasets/", 1)[1]
    for name, subset in SHARED_SUBSETS.items():
        if tail.endswith(name):
            return str(REPO / subset)
    raise AssertionError(f"{word}: no shipped subset stands in for it (see SHARED_SUBSETS)")


def _env(columns: int) -> dict[str, str]:
    import robcal

    src = str(Path(robcal.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env["COLUMNS"] = str(columns)
    env.pop("ROBCAL_NO_STATUS", None)
    return env


def _run_shell(block: Block, cwd: Path, env: dict[str, str]) -> BlockResult:
    out = []
    commands = shell_commands(block.text)
    for k, words in enumerate(commands):
        if words[0] != "robcal":
            why = "is not a robcal command; mark the block <!-- not run: REASON -->"
            return BlockResult(block, error=f"{block.where}: {words[0]!r} {why}")
        args = [_map_path(w) for w in words[1:]]
        proc = subprocess.run(
            [sys.executable, "-m", "robcal.cli", *args], cwd=cwd, env=env,
            capture_output=True, text=True, timeout=900,
        )  # fmt: skip
        out.append(proc.stdout)
        wanted = block.exits if k == len(commands) - 1 else 0
        if proc.returncode != wanted:
            return BlockResult(block, "".join(out), error=f"{block.where}: `{' '.join(words)}` "
                               f"exited {proc.returncode}, not {wanted}: "
                               f"{proc.stderr[-2000:]}")  # fmt: skip
    return BlockResult(block, "".join(out))


def _run_python(block: Block, cwd: Path, namespace: dict[str, Any]) -> BlockResult:
    buffer = io.StringIO()
    here = Path.cwd()
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(buffer):
            exec(compile(block.text, block.where, "exec"), namespace)
    except Exception as exc:  # a failing block is reported, with what it printed
        return BlockResult(block, buffer.getvalue(), error=f"{block.where}: {exc!r}")
    finally:
        os.chdir(here)
    return BlockResult(block, buffer.getvalue())


def _selected(block: Block, only: Sequence[str] | None) -> bool:
    if not only:
        return True
    return any(n in (block.section, block.page, f"{block.page} [{block.section}]") for n in only)


def _section_folder(root: Path, number: int) -> Path:
    folder = root / f"section{number:02d}"
    folder.mkdir(parents=True)
    for linked in LINKED:
        if (REPO / linked).is_dir():
            (folder / linked).parent.mkdir(parents=True, exist_ok=True)
            (folder / linked).symlink_to(REPO / linked)
    return folder


def run_pages(pages: Mapping[str, str], root: Path, columns: int = 80,
              only: Sequence[str] | None = None) -> Run:  # fmt: skip
    """Run every block of ``pages`` (see the module docstring; only the sections named in
    ``only``, when given) in folders under ``root``."""
    env = _env(columns)
    results: list[BlockResult] = []
    folders: dict[Key, Path] = {}
    namespaces: dict[Key, dict[str, Any]] = {}
    for block in parse_pages(pages):
        if not block.runs or not _selected(block, only):
            continue
        if block.skip is not None:
            results.append(BlockResult(block, skipped=block.skip))
            continue
        if block.key not in folders:
            folders[block.key] = _section_folder(root, len(folders))
            namespaces[block.key] = {"__name__": "__docs__"}
        cwd = folders[block.key]
        if block.lang == "python":
            results.append(_run_python(block, cwd, namespaces[block.key]))
        else:
            results.append(_run_shell(block, cwd, env))
    return Run(results, folders, namespaces)


NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
TOKEN = re.compile(NUMBER.pattern + r"|[^\W\d_]+|\S")


def decimals(shown: str) -> int:
    """Decimals of a number as printed (``"0.0134"`` -> 4, ``"39"`` -> 0)."""
    mantissa = re.split("[eE]", shown)[0]
    return len(mantissa.split(".")[1]) if "." in mantissa else 0


#: A figure stated with its tolerance, ``0.030 ± 0.004``: what varies between machines (a
#: result chaotic in round-off) is stated so in the docs, never with a hidden tolerance.
PLUS_MINUS = re.compile(rf"(?P<centre>{NUMBER.pattern})\s*±\s*(?P<tol>{NUMBER.pattern})")


def same_figure(shown: str, value: float) -> bool:
    """Whether ``value`` rounds to the figure ``shown`` at the decimals it is shown with, or,
    for a figure shown as ``centre ± tol``, lies within ``tol`` of ``centre``."""
    m = PLUS_MINUS.fullmatch(shown.strip())
    if m is not None:
        return abs(value - float(m["centre"])) <= float(m["tol"])
    if re.search("[eE]", shown):
        return f"{value:.{decimals(shown)}e}" == f"{float(shown):.{decimals(shown)}e}"
    d = decimals(shown)
    return f"{abs(value):.{d}f}" == f"{abs(float(shown)):.{d}f}" and (
        float(shown) == 0 or (value < 0) == (float(shown) < 0) or round(value, d) == 0
    )


def output_tokens(text: str) -> list[str]:
    """The tokens of an output block, a figure stated with its spread (``1e-16 ± 1e-14``) as
    one token: it stands for the one number printed there."""
    tokens = TOKEN.findall(text)
    merged: list[str] = []
    k = 0
    while k < len(tokens):
        if (k + 2 < len(tokens) and tokens[k + 1] == "±" and NUMBER.fullmatch(tokens[k])
                and NUMBER.fullmatch(tokens[k + 2])):  # fmt: skip
            merged.append(f"{tokens[k]} ± {tokens[k + 2]}")
            k += 3
        else:
            merged.append(tokens[k])
            k += 1
    return merged


def _is_figure(token: str) -> bool:
    return NUMBER.fullmatch(token) is not None or PLUS_MINUS.fullmatch(token) is not None


def compare_output(expected: str, actual: str) -> list[str]:
    """Differences between an output block and what was printed, token by token."""
    want, got = output_tokens(expected), TOKEN.findall(actual)
    problems = []
    for k, (w, g) in enumerate(zip(want, got, strict=False)):
        if _is_figure(w):
            if not NUMBER.fullmatch(g) or not same_figure(w, float(g)):
                problems.append(f"token {k}: the page shows {w}, the block printed {g}")
        elif w != g:
            problems.append(f"token {k}: the page shows {w!r}, the block printed {g!r}")
        if len(problems) >= 5:
            break
    if len(want) != len(got):
        problems.append(f"the page shows {len(want)} tokens, the block printed {len(got)}")
    return problems


Value = float | int | str


@dataclass(frozen=True)
class Claim:
    """A figure the pages state in prose: ``pattern`` (a regex with one group per figure; a
    space matches any run of whitespace, so the prose may wrap anywhere) and ``compute(run)``,
    the figures as the blocks give them. A number is compared at the decimals the page prints;
    a string must start with the page's text."""

    what: str
    pattern: str
    compute: Callable[[Run], Sequence[Value]]
    #: A file the figures need beyond the blocks (the full data sets of ``../shared``); a claim
    #: whose file is absent is not checked, and :func:`unavailable` lists it.
    needs: Path | None = None

    @property
    def regex(self) -> str:
        """``pattern`` with each run of spaces (escaped or not) matching any whitespace."""
        return re.sub(r"(?:\\ | )+", r"\\s+", self.pattern)


#: The sections whose blocks the claims compute from.
PYTHON_API = ("docs/reference/python-api.md", "A first script")
DRAW_WIRE = ("docs/tutorials/draw-wire.md", "Calibrate, then compensate")
TRACKER = ("docs/tutorials/tracker.md", "A tracker file from the command line")


def _study(run: Run) -> Any:
    """The demo's study: the ``result`` of the Python API block (``run_seed_study(robot,
    seed=0)``, which is what ``robcal demo`` runs with its defaults)."""
    return run.namespace(PYTHON_API)["result"]


def _demo_row(key: str) -> Callable[[Run], Sequence[Value]]:
    def compute(run: Run) -> Sequence[Value]:
        m = _study(run).methods[key]
        v = m.validation_measured
        return (v.max, v.mean, v.rms, m.validation_true.rms)

    return compute


def _paper_row(key: str) -> Callable[[Run], Sequence[Value]]:
    def compute(run: Run) -> Sequence[Value]:
        from robcal.study import SEED_TABLE3

        return tuple(SEED_TABLE3[key][k] for k in ("max", "mean", "rms"))

    return compute


_F = r"([\d.]+(?: ± [\d.]+)?)"  # a table cell: a figure, or a figure ± its stated spread
_DEMO_ROWS = {
    "before (nominal)": "before",
    "LS, one linearized step": "ls",
    "LM": "lm",
    "robust LM": "lm_robust",
    "EKF": "ekf",
    "RPF alone": "rpf",
    "EKF+RPF": "ekf+rpf",
}
_PAPER_ROWS = {"LS": "ls", "EKF": "ekf", "EKF+RPF": "ekf+rpf"}


def _ur10(run: Run) -> dict[str, Any]:
    return run.json(TRACKER, "ur10/result.json")  # type: ignore[no-any-return]


def _ur10_tool_z(run: Run) -> Sequence[Value]:
    tool = next(p for p in _ur10(run)["parameters"] if p["name"] == "tool.z")
    return (tool["nominal"] + tool["error"],)


_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _plots_written(run: Run) -> Sequence[Value]:
    folder = run.folder(DRAW_WIRE) / "calibration"
    return (_WORDS[len(list(folder.glob("*.png")))],)


CLAIMS: tuple[Claim, ...] = (
    Claim("calibrate: the plots it writes", r"`verdict`\), (\w+) plots", _plots_written),
    Claim("demo: rank and candidates", r"rank (\d+) of the (\d+) candidates",
          lambda r: (_study(r).report.rank, len(_study(r).report.candidates))),
    Claim("demo: eliminated", r"why each of the (\d+) others is out",
          lambda r: (len(_study(r).report.eliminated),)),
    Claim("demo: an eliminated parameter's reason", r'\*"(d\[3\] cannot be separated[^"]*)"\*',
          lambda r: tuple(e.reason for e in _study(r).report.eliminated
                          if e.name == "d[3]")),
    Claim("demo: noise std", r"\(standard deviation\s+([\d.]+) mm\)",
          lambda r: (_study(r).scenario.noise.std,)),
    Claim("demo: noise floor", r"reach the noise floor\s+\(([\d.]+) mm\)",
          lambda r: (_study(r).scenario.noise.std,)),
    *(Claim(f"demo table: {label}", rf"\n\| {re.escape(label)} \| {_F} \| {_F} \| {_F} \| {_F} \|",
            _demo_row(key)) for label, key in _DEMO_ROWS.items()),
    *(Claim(f"demo table: paper {label}",
            rf"\n\| \*paper: {re.escape(label)}\* \| {_F} \| {_F} \| {_F} \|", _paper_row(key))
      for label, key in _PAPER_ROWS.items()),
    Claim("UR10 subset: poses", r"held-out 20% of those (\d+) poses",
          lambda r: (_ur10(r)["n_poses"],)),
    Claim("UR10 subset: nominal", r"poses, ([\d.]+) mm RMS position error for the nominal robot",
          lambda r: (_ur10(r)["validation"]["before"]["rms"],)),
    Claim("UR10 subset: tool fitted", r"only the tracker fitted, ([\d.]+) mm with the tool point",
          lambda r: (_ur10(r)["validation"]["before_tool"]["rms"],)),
    Claim("UR10 subset: tool length", r"it sits about (\d+) mm along\s+the flange", _ur10_tool_z),
    Claim("UR10 subset: calibrated", r"tool length\), and ([\d.]+) mm calibrated",
          lambda r: (_ur10(r)["validation"]["after"]["rms"],)),
    Claim("UR10 subset: reductions",
          r"\*\*(\d+)% less than the tool-fitted baseline\*\* \((\d+)% less than the first\)",
          lambda r: (100 * _ur10(r)["validation"]["rms_reduction"],
                     100 * _ur10(r)["validation"]["rms_reduction_nominal"])),
    Claim("UR10 subset: residual ratio", r"The residual is (\d+)x a\s+tracker's ([\d.]+) mm",
          lambda r: (_ur10(r)["adequacy"]["ratio"], _ur10(r)["adequacy"]["sigma"])),
)  # fmt: skip


#: The full data sets: ``../shared/datasets`` beside the repository, or ``ROBCAL_SHARED_DATASETS``.
SHARED = Path(os.environ.get("ROBCAL_SHARED_DATASETS", REPO.parent / "shared" / "datasets"))
UR5_FULL = SHARED / "ur5_wam_laser_tracker" / "UR5"
UR10_FULL = SHARED / "ur10_laser_tracker" / "Series_C" / "measurements_random_poses.csv"


def _ur5_full(run: Run) -> dict[str, float]:
    """The UR5 paragraph of the draw-wire tutorial, computed as ``tests/test_real_ur5.py`` does
    on the full set."""
    if "ur5" in run.cache:
        return run.cache["ur5"]  # type: ignore[no-any-return]
    import tempfile

    import numpy as np

    from helpers import ur5_distance_table
    from robcal.calibration import CalibrationOptions, calibrate, start_model
    from robcal.io import ColumnMap, load_robot, read_dataset
    from robcal.kinematics import tool_points

    robot = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    with tempfile.TemporaryDirectory() as tmp:
        grid, random = ur5_distance_table(str(UR5_FULL / "3D_UR5_uncalibrated_grid_cleaned.csv"),
                                          str(UR5_FULL / "3D_UR5_uncalibrated_random_cleaned.csv"),
                                          tmp)  # fmt: skip
        cmap = ColumnMap(tcp=("x_t", "y_t", "z_t"))
        data = read_dataset(grid, 6, cmap)
        rnd = read_dataset(random, 6, cmap)
    res = calibrate(robot, data, CalibrationOptions(holdout=1.0 - 200 / data.n_poses, seed=0))
    fit_data = data.select(np.isin(data.rows, res.calibration_rows))
    before = start_model(robot, fit_data, False).predict(tool_points(robot, rnd.q))
    after = res.model.predict(tool_points(res.calibrated, rnd.q))
    v = res.validation
    run.cache["ur5"] = {
        "held": float(v.rows.size), "before": v.stats_before.rms, "tool": v.stats_tool.rms,
        "after": v.stats_after.rms, "reduction": 100 * v.reduction,
        "random_before": float(np.sqrt(np.mean((before - rnd.distance) ** 2))),
        "random_after": float(np.sqrt(np.mean((after - rnd.distance) ** 2))),
    }  # fmt: skip
    return run.cache["ur5"]  # type: ignore[no-any-return]


def _ur10_full(run: Run) -> dict[str, float]:
    """The UR10 example's command on the full Series C file (the Python API, same options)."""
    if "ur10" in run.cache:
        return run.cache["ur10"]  # type: ignore[no-any-return]
    from robcal.calibration import CalibrationOptions, calibrate
    from robcal.io import ColumnMap, load_robot, read_dataset

    joints = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")  # fmt: skip
    cmap = ColumnMap(joints=joints, joint_unit="rad", decimal=",",
                     position=("measurement_x", "measurement_y", "measurement_z"))  # fmt: skip
    data = read_dataset(UR10_FULL, 6, cmap)
    res = calibrate(load_robot("ur10").with_tool([0.0, 0.0, 109.0]), data,
                    CalibrationOptions(curve=False))  # fmt: skip
    v = res.validation
    run.cache["ur10"] = {"n": float(data.n_poses), "before": v.stats_before.rms,
                         "tool": v.stats_tool.rms, "after": v.stats_after.rms,
                         "reduction": 100 * v.reduction}  # fmt: skip
    return run.cache["ur10"]  # type: ignore[no-any-return]


FULL_CLAIMS: tuple[Claim, ...] = (
    Claim("UR5 full set: held-out grid",
          r"RMS distance error on the (\d+) held-out grid poses\s+falls from ([\d.]+) mm "
          r"\(anchor fitted\) and ([\d.]+) mm \(anchor and tool point fitted\) to ([\d.]+) mm:"
          r"\s+(\d+)% less",
          lambda r: tuple(_ur5_full(r)[k] for k in ("held", "before", "tool", "after",
                                                    "reduction")),
          needs=UR5_FULL / "3D_UR5_uncalibrated_grid_cleaned.csv"),
    Claim("UR5 full set: random poses", r"on the 20 random poses from ([\d.]+) to ([\d.]+) mm",
          lambda r: (_ur5_full(r)["random_before"], _ur5_full(r)["random_after"]),
          needs=UR5_FULL / "3D_UR5_uncalibrated_random_cleaned.csv"),
    Claim("UR10 full file", r"On the\s+full file of (\d+) poses \(in `../shared/datasets`\) the "
          r"same command gives ([\d.]+), ([\d.]+) and ([\d.]+) mm\s+\((\d+)% less",
          lambda r: tuple(_ur10_full(r)[k] for k in ("n", "before", "tool", "after",
                                                     "reduction")),
          needs=UR10_FULL),
)  # fmt: skip


def unavailable(claims: Sequence[Claim]) -> list[str]:
    """The claims whose data are absent, with the file each needs."""
    return [f"{c.what} (needs {c.needs})" for c in claims
            if c.needs is not None and not c.needs.is_file()]  # fmt: skip


def check_claim(claim: Claim, text: str, run: Run) -> list[str]:
    """Differences between the figures ``text`` states for ``claim`` and the computed ones."""
    m = re.search(claim.regex, text)
    if m is None:
        return [f"{claim.what}: the docs no longer state it (pattern {claim.pattern!r}); "
                "update CLAIMS in tests/docs_check.py"]  # fmt: skip
    values = claim.compute(run)
    if len(values) != len(m.groups()):
        return [f"{claim.what}: {len(m.groups())} figure(s) stated, {len(values)} computed"]
    problems = []
    for shown, value in zip(m.groups(), values, strict=True):
        if isinstance(value, str):  # text wrapped in the page: compare words
            shown = " ".join(shown.split())
            ok = " ".join(value.split()).startswith(shown)
        else:
            ok = same_figure(shown, value)
        if not ok:
            problems.append(f"{claim.what}: the docs state {shown}, the blocks give "
                            f"{value if isinstance(value, str) else f'{value:.6g}'}")  # fmt: skip
    return problems


def check_figures(
    pages: Mapping[str, str], run: Run, claims: Sequence[Claim] = CLAIMS
) -> list[str]:
    """Every stated figure of ``pages`` that what ``run`` printed or computed contradicts:
    output blocks (token by token) and prose claims (in the pages' joined text)."""
    problems = []
    printed = {r.block.index: r for r in run.results}
    text = joined(pages)
    for block in parse_pages(pages):
        result = printed.get(block.index)
        if block.expected is None or result is None or result.skipped or result.error:
            continue
        problems += [f"{block.where}: {p}" for p in compare_output(block.expected, result.output)]
    for claim in claims:
        if claim.needs is None or claim.needs.is_file():
            problems += check_claim(claim, text, run)
    return problems


def stated_figures(pages: Mapping[str, str], run: Run,
                   claims: Sequence[Claim]) -> list[tuple[str, str, str]]:  # fmt: skip
    """``(claim, stated, computed)`` for every figure of ``claims`` and every number of the
    output blocks, the computed ones at full precision: to see how figures move between
    machines (``python tests/docs_check.py``)."""
    text = joined(pages)
    rows = []
    for result in run.results:
        block = result.block
        if block.expected is None or result.skipped or result.error:
            continue
        want, got = output_tokens(block.expected), TOKEN.findall(result.output)
        rows += [(block.where, w, g) for w, g in zip(want, got, strict=False)
                 if _is_figure(w)]  # fmt: skip
    for claim in claims:
        m = re.search(claim.regex, text)
        if m is None or (claim.needs is not None and not claim.needs.is_file()):
            continue
        try:
            values = claim.compute(run)
        except KeyError:  # the section whose blocks give it was not run
            continue
        rows += [(claim.what, s, v if isinstance(v, str) else repr(float(v)))
                 for s, v in zip(m.groups(), values, strict=True)]  # fmt: skip
    return rows


def main(argv: Sequence[str]) -> None:
    """Run the pages' blocks (or those of the sections named in ``argv``) and print every
    stated figure beside its computed value, with the BLAS libraries that ran (one JSON
    object per line); ``--no-full`` leaves out the figures of the full data sets."""
    import tempfile

    import numpy  # noqa: F401  (loads the BLAS that threadpool_info reports)
    from threadpoolctl import threadpool_info

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    pages = doc_pages()
    claims = CLAIMS if "--no-full" in argv else CLAIMS + FULL_CLAIMS
    names = [a for a in argv if a != "--no-full"]
    with tempfile.TemporaryDirectory() as tmp:
        run = run_pages(pages, Path(tmp), only=names)
        blas = [{k: d.get(k) for k in ("filepath", "version", "architecture", "num_threads")}
                for d in threadpool_info() if d.get("user_api") == "blas"]  # fmt: skip
        print(json.dumps({"blas": blas}))
        for what, shown, value in stated_figures(pages, run, claims):
            print(json.dumps({"what": what, "stated": shown, "computed": value}))


if __name__ == "__main__":
    main(sys.argv[1:])
