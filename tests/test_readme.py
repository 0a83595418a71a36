"""The README cannot drift: its blocks run and the figures it states are what they print.

How the blocks run and how figures are compared: ``tests/readme_check.py``. The blocks run once
per test session (about 90 s: the Python API block runs the demo's study, the shell blocks plan,
simulate and calibrate on small campaigns and on the shipped UR10 subset); each runnable block
is one test here, so a block marked ``<!-- not run: REASON -->`` shows in pytest's skip summary
(``-rs``) with its reason.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from readme_check import (
    CLAIMS,
    FULL_CLAIMS,
    README,
    Run,
    check_figures,
    compare_output,
    parse_blocks,
    run_readme,
    same_figure,
    unavailable,
)

TEXT = README.read_text(encoding="utf-8")
BLOCKS = [b for b in parse_blocks(TEXT) if b.runs]
#: Blocks the README may leave unrun, by section: skipping must stay rare. Besides the quick
#: start (it installs and runs this suite): a cluster started in the background (a real
#: scheduler and worker run in tests/test_fanout.py) and a bag recorded on a robot (the test
#: writes its own bag and round-trips it in tests/test_bag.py).
MAY_SKIP = {"Quick start", "`robcal study`", "ROS 2 bags"}


@pytest.fixture(scope="module")
def readme_run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    return run_readme(TEXT, tmp_path_factory.mktemp("readme"))


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[b.where for b in BLOCKS])
@pytest.mark.slow  # the README's blocks, run once (readme_run)
def test_readme_block_runs(index: int, readme_run: Run) -> None:
    block = BLOCKS[index]
    result = next(r for r in readme_run.results if r.block.index == block.index)
    if result.skipped:
        assert block.section in MAY_SKIP, f"{block.where} is not run: {result.skipped}"
        pytest.skip(f"{block.where}: not run: {result.skipped}")
    assert result.error is None, result.error


@pytest.mark.slow  # the README's blocks, run once (readme_run)
def test_readme_figures_are_what_the_blocks_give(readme_run: Run) -> None:
    problems = check_figures(TEXT, readme_run)
    assert not problems, "\n".join(problems)


@pytest.mark.slow  # the README's blocks, run once (readme_run)
def test_readme_figures_on_the_full_data_sets(readme_run: Run) -> None:
    """The figures the README states for the full UR5 and UR10 sets (``../shared/datasets``),
    where those are present; otherwise this skips and names them."""
    missing = unavailable(FULL_CLAIMS)
    if missing:
        pytest.skip("full data sets absent, not checked: " + "; ".join(missing))
    problems = check_figures(TEXT, readme_run, FULL_CLAIMS)
    assert not problems, "\n".join(problems)


@pytest.mark.slow  # the README's blocks, run once (readme_run)
def test_readme_output_fits_80_columns(readme_run: Run) -> None:
    """The shell blocks ran with COLUMNS=80 (plan, simulate, calibrate): every line they
    printed fits, tables included, and no table cell was cut with an ellipsis."""
    wide = [f"{r.block.where}: {line}" for r in readme_run.results if r.block.lang != "python"
            for line in r.output.splitlines() if len(line) > 80 or "…" in line]  # fmt: skip
    assert not wide, "\n".join(wide)


def test_readme_checks_the_python_block_output() -> None:
    python = [b for b in BLOCKS if b.lang == "python"]
    assert python and all(b.expected for b in python), "every Python block states its output"


def _changed(pattern: str, group: int = 1) -> tuple[str, str, str]:
    """The README with the figure of ``pattern``'s group changed in its last decimal."""
    m = re.search(pattern, TEXT)
    assert m is not None, pattern
    shown = m.group(group)
    last = shown[-1]
    new = shown[:-1] + ("1" if last != "1" else "2")
    return TEXT[: m.start(group)] + new + TEXT[m.end(group) :], shown, new


@pytest.mark.slow
@pytest.mark.parametrize(
    "pattern",
    [
        r"\n\| LM \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|",  # the demo table
        r"rank (\d+) of the",  # a prose figure
        r"\(1, 3, (\d+)\) \d+\n",  # the Python block's printed shape
        r"and ([\d.]+) mm calibrated",  # the UR10 example
        r"LM validation RMS ([\d.]+) mm\n```",  # a printed RMS
    ],
)
def test_a_changed_figure_is_reported(pattern: str, readme_run: Run) -> None:
    text, shown, new = _changed(pattern)
    problems = check_figures(text, readme_run)
    assert any(new in p for p in problems), (shown, new, problems)
    assert len(problems) == 1, problems


def test_figure_comparison_at_the_printed_precision() -> None:
    assert same_figure("0.102", 0.10249) and not same_figure("0.102", 0.1026)
    assert same_figure("49", 49.4) and not same_figure("49", 48.4)
    assert same_figure("-0.50", -0.4999) and not same_figure("0.50", -0.5)
    assert same_figure("1e-4", 1.04e-4) and not same_figure("1e-4", 2e-4)
    assert compare_output("(1, 3, 39) rank 19", "(1, 3, 39) rank 19\n") == []
    assert compare_output("(1, 3, 33)", "(1, 3, 39)") != []
    assert compare_output("RMS 0.0134 mm", "RMS 0.01344 mm") == []
    assert compare_output("RMS 0.0134 mm", "RMS 0.01354 mm") != []
    # A figure stated with its spread: within it, whatever the decimals.
    assert same_figure("0.03 ± 0.01", 0.0232) and same_figure("0.03 ± 0.01", 0.0399)
    assert not same_figure("0.03 ± 0.01", 0.0401) and not same_figure("0.03 ± 0.01", 0.0199)
    assert same_figure("0.006 ± 0.002", 0.0054) and not same_figure("0.006 ± 0.002", 0.0081)


@pytest.mark.slow  # the README's blocks, run once (readme_run)
def test_a_figure_outside_its_stated_spread_is_reported(readme_run: Run) -> None:
    """A table cell stated as ``x ± t`` is checked: moved outside its spread, it is reported."""
    m = re.search(r"\n\| EKF\+RPF \| ([\d.]+) ± ([\d.]+) \|", TEXT)
    assert m is not None, "the hybrid's max is stated with its spread"
    far = float(m.group(1)) + 3 * float(m.group(2))
    text = TEXT[: m.start(1)] + f"{far:g}" + TEXT[m.end(1) :]
    problems = check_figures(text, readme_run)
    assert len(problems) == 1 and "EKF+RPF" in problems[0], problems


def test_every_claim_is_stated_once() -> None:
    for claim in CLAIMS + FULL_CLAIMS:
        assert len(re.findall(claim.pattern, TEXT)) == 1, claim.what


def test_named_api_exists() -> None:
    """Every ``robcal.module.name`` the README names can be imported (a name documented in the
    wrong module fails here)."""
    import importlib

    missing = []
    for dotted in sorted(set(re.findall(r"`(robcal(?:\.\w+)+)", TEXT))):
        parts = dotted.split(".")
        for k in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ModuleNotFoundError:
                continue
            try:
                for attr in parts[k:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                missing.append(dotted)
            break
        else:
            missing.append(dotted)
    assert not missing, missing


def test_readme_paths_exist() -> None:
    """Repository files the README names exist (``src/...``, ``tests/...``, ``benchmarks/...``)."""
    root = README.parent
    named = set(re.findall(r"`((?:src|tests|benchmarks|docs)/[\w./-]+)`", TEXT))
    missing = sorted(p for p in named if not (root / p).exists())
    assert not missing, missing


def test_not_run_marker_parses(tmp_path: Path) -> None:
    text = "## A\n\n<!-- not run: too slow -->\n```bash\nrobcal demo\n```\n"
    (block,) = parse_blocks(text)
    assert block.skip == "too slow" and block.section == "A"
