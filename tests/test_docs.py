"""The documentation cannot drift: the blocks of the README and of every page under ``docs/``
run, and the figures they state are what they print.

How the blocks run and how figures are compared: ``tests/docs_check.py``. The blocks run once
per test session (a few minutes: the Python API guide's block runs the demo's study, the shell
blocks plan, simulate and calibrate on small campaigns and on the shipped UR5 and UR10 subsets);
each runnable block is one test here, so a block marked ``<!-- not run: REASON -->`` shows in
pytest's skip summary (``-rs``) with its reason. Also: the README stays short, and the site's nav
and the pages under ``docs/`` agree.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from docs_check import (
    CLAIMS,
    DOCS,
    FULL_CLAIMS,
    README,
    Run,
    check_figures,
    compare_output,
    doc_pages,
    joined,
    nav_pages,
    output_tokens,
    parse_blocks,
    parse_pages,
    run_pages,
    same_figure,
    unavailable,
)

PAGES = doc_pages()
TEXT = joined(PAGES)
BLOCKS = [b for b in parse_pages(PAGES) if b.runs]
#: Blocks the docs may leave unrun, by (page, section): skipping must stay rare. Besides the
#: quick start (it installs and runs this suite): a cluster started in the background (a real
#: scheduler and worker run in tests/test_fanout.py), a bag recorded on a robot (the test
#: writes its own bag and round-trips it in tests/test_bag.py) and mutmut's runs (an hour).
MAY_SKIP = {
    ("README.md", "Quick start"),
    ("docs/getting-started.md", "Install"),  # installs packages
    ("docs/getting-started.md", "The paper's study: `robcal demo`"),  # long; tests/test_cli.py
    ("docs/tutorials/paper-study.md", "`robcal study`"),
    ("docs/tutorials/ros2-bags.md", "Import a bag and calibrate"),
    ("docs/mutation.md", "Command and budget"),
    ("docs/mutation.md", "Scores"),
}
README_MAX_LINES = 250


@pytest.fixture(scope="module")
def docs_run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    return run_pages(PAGES, tmp_path_factory.mktemp("docs"))


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[b.where for b in BLOCKS])
@pytest.mark.slow  # the docs' blocks, run once (docs_run)
def test_docs_block_runs(index: int, docs_run: Run) -> None:
    block = BLOCKS[index]
    result = next(r for r in docs_run.results if r.block.index == block.index)
    if result.skipped:
        assert block.key in MAY_SKIP, f"{block.where} is not run: {result.skipped}"
        pytest.skip(f"{block.where}: not run: {result.skipped}")
    assert result.error is None, result.error


@pytest.mark.slow  # the docs' blocks, run once (docs_run)
def test_docs_figures_are_what_the_blocks_give(docs_run: Run) -> None:
    problems = check_figures(PAGES, docs_run)
    assert not problems, "\n".join(problems)


@pytest.mark.slow  # the docs' blocks, run once (docs_run)
def test_docs_figures_on_the_full_data_sets(docs_run: Run) -> None:
    """The figures the docs state for the full UR5 and UR10 sets (``../shared/datasets``),
    where those are present; otherwise this skips and names them."""
    missing = unavailable(FULL_CLAIMS)
    if missing:
        pytest.skip("full data sets absent, not checked: " + "; ".join(missing))
    problems = check_figures(PAGES, docs_run, FULL_CLAIMS)
    assert not problems, "\n".join(problems)


@pytest.mark.slow  # the docs' blocks, run once (docs_run)
def test_docs_output_fits_80_columns(docs_run: Run) -> None:
    """The shell blocks ran with COLUMNS=80 (plan, simulate, calibrate): every line they
    printed fits, tables included, and no table cell was cut with an ellipsis."""
    wide = [f"{r.block.where}: {line}" for r in docs_run.results if r.block.lang != "python"
            for line in r.output.splitlines() if len(line) > 80 or "…" in line]  # fmt: skip
    assert not wide, "\n".join(wide)


def test_docs_check_the_python_block_output() -> None:
    python = [b for b in BLOCKS if b.lang == "python"]
    assert python and all(b.expected for b in python), "every Python block states its output"


def _changed(pattern: str, group: int = 1) -> tuple[dict[str, str], str, str]:
    """The pages with the figure of ``pattern``'s group (its first match, in page order)
    changed in its last decimal."""
    for page, text in PAGES.items():
        m = re.search(pattern, text)
        if m is None:
            continue
        shown = m.group(group)
        new = shown[:-1] + ("1" if shown[-1] != "1" else "2")
        return {**PAGES, page: text[: m.start(group)] + new + text[m.end(group) :]}, shown, new
    raise AssertionError(pattern)


@pytest.mark.slow
@pytest.mark.parametrize(
    "pattern",
    [
        r"\n\| LM \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|",  # the demo table
        r"rank (\d+) of the",  # a prose figure
        r"\(1, 3, (\d+)\) \d+\n",  # the Python block's printed shape
        r"tool length\), and ([\d.]+) mm calibrated",  # the UR10 example
        r"LM validation RMS ([\d.]+) mm\n```",  # a printed RMS
        r"│ calibrated +│ +[\d.]+ │ ([\d.]+) │",  # the README's example output
        r"condition number of the subset \(column-scaled\): ([\d.]+)",  # another line of it
    ],
)
def test_a_changed_figure_is_reported(pattern: str, docs_run: Run) -> None:
    pages, shown, new = _changed(pattern)
    problems = check_figures(pages, docs_run)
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


@pytest.mark.slow  # the docs' blocks, run once (docs_run)
def test_a_figure_outside_its_stated_spread_is_reported(docs_run: Run) -> None:
    """A table cell stated as ``x ± t`` is checked: moved outside its spread, it is reported."""
    page = "docs/tutorials/paper-study.md"
    m = re.search(r"\n\| EKF\+RPF \| ([\d.]+) ± ([\d.]+) \|", PAGES[page])
    assert m is not None, "the hybrid's max is stated with its spread"
    far = float(m.group(1)) + 3 * float(m.group(2))
    text = PAGES[page][: m.start(1)] + f"{far:g}" + PAGES[page][m.end(1) :]
    problems = check_figures({**PAGES, page: text}, docs_run)
    assert len(problems) == 1 and "EKF+RPF" in problems[0], problems


def test_every_claim_is_stated_once() -> None:
    for claim in CLAIMS + FULL_CLAIMS:
        assert len(re.findall(claim.regex, TEXT)) == 1, claim.what


def test_named_api_exists() -> None:
    """Every ``robcal.module.name`` the docs name can be imported (a name documented in the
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


def test_docs_paths_exist() -> None:
    """Repository files the docs name exist (``src/...``, ``tests/...``, ``benchmarks/...``)."""
    root = README.parent
    named = set(re.findall(r"`((?:src|tests|benchmarks|docs)/[\w./-]+)`", TEXT))
    missing = sorted(p for p in named if not (root / p).exists())
    assert not missing, missing


def test_not_run_marker_parses(tmp_path: Path) -> None:
    text = "## A\n\n<!-- not run: too slow -->\n```bash\nrobcal demo\n```\n"
    (block,) = parse_blocks(text)
    assert block.skip == "too slow" and block.section == "A"


@pytest.mark.slow  # runs robcal twice
def test_an_exits_marker_wants_that_status_of_the_last_command(tmp_path: Path) -> None:
    """``<!-- exits 2: ... -->``: the block passes only when its last command exits 2."""
    bad = "robcal calibrate --robot er20_c10 --data missing.csv --out o"
    page = f"## A\n\n<!-- exits 2: no such file -->\n```bash\nrobcal robots\n{bad}\n```\n"
    ok, plain = (
        run_pages({"p.md": text}, tmp_path / name).results[0]
        for name, text in (
            ("ok", page),
            ("plain", page.replace("<!-- exits 2: no such file -->", "")),
        )
    )
    assert ok.error is None, ok.error
    assert plain.error is not None and "exited 2, not 0" in plain.error
    (first,) = parse_blocks(page.replace(bad, "robcal robots"))
    assert (
        run_pages({"p.md": page.replace(bad, "robcal robots")}, tmp_path / "zero").results[0].error
        is not None
        and first.exits == 2
    )


def test_a_spread_in_an_output_block() -> None:
    """A figure of a ``text`` block stated with its spread stands for one printed number."""
    assert output_tokens("dropped 1e-16 ± 1e-14 (x)") == ["dropped", "1e-16 ± 1e-14", "(", "x", ")"]
    assert compare_output("dropped 1e-16 ± 1e-14 (x)", "dropped 1.06e-16 (x)") == []
    assert compare_output("dropped 1e-16 ± 1e-14 (x)", "dropped 3e-14 (x)") != []


def test_blocks_are_numbered_across_pages() -> None:
    page = "## S\n\n```bash\nrobcal robots\n```\n"
    pages = {"a.md": page, "b.md": page}
    a, b = parse_pages(pages)
    assert (a.index, b.index) == (0, 1) and a.key != b.key
    assert b.where == "b.md:3 [S]"


def test_readme_is_short() -> None:
    lines = README.read_text(encoding="utf-8").count("\n")
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines; at most {README_MAX_LINES}"


def test_nav_pages_exist() -> None:
    missing = [f for f in nav_pages() if not (DOCS / f).is_file()]
    assert not missing, f"mkdocs.yml's nav names pages that do not exist: {missing}"


def test_every_page_is_in_the_nav() -> None:
    nav = set(nav_pages())
    pages = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    orphans = [p for p in pages if p not in nav]
    assert not orphans, f"pages under docs/ that mkdocs.yml's nav leaves out: {orphans}"
