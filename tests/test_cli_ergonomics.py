"""Terminal ergonomics: --version, tables within COLUMNS, help texts, target numbering, and the
one-line status before numba's first compile."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import robcal
from robcal import cli
from robcal.cli import demo, ui
from robcal.io import load_robot, write_dataset

SRC = str(Path(robcal.__file__).resolve().parent.parent)
BOX = set("┏┃┡│└┗┛━─╇┩┓┳┻┼")


def _robcal(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    environ = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    environ.update(env)
    return subprocess.run([sys.executable, "-m", "robcal.cli", *args], cwd=cwd, env=environ,
                          capture_output=True, text=True, timeout=600)  # fmt: skip


def table_lines(text: str) -> list[str]:
    """The lines of ``text`` that belong to a rich table (drawn with box characters)."""
    return [line for line in text.splitlines() if BOX & set(line)]


def assert_tables_fit(text: str, width: int = 80) -> None:
    lines = table_lines(text)
    assert lines, "no table printed"
    wide = [line for line in lines if len(line) > width]
    assert not wide, "\n".join(wide)
    assert not any("…" in line for line in lines), "a cell was cut with an ellipsis"


@pytest.mark.slow
def test_version_names_the_dependencies(tmp_path: Path) -> None:
    res = _robcal(["--version"], tmp_path)
    assert res.returncode == 0, res.stderr
    line = res.stdout.strip()
    assert line.startswith(f"robcal {robcal.__version__}") or line.startswith("robcal ")
    for dep in ("numpy", "scipy", "numba"):
        assert dep in line
    assert len(res.stdout.splitlines()) == 1


@pytest.mark.slow
def test_columns_is_honoured_when_piped(tmp_path: Path) -> None:
    """Every line of identifiability's output fits COLUMNS, the reasons wrapped with a hanging
    indent."""
    for columns in (60, 80):
        res = _robcal(["identifiability", "--poses", "30"], tmp_path, COLUMNS=str(columns))
        assert res.returncode == 0, res.stderr
        lines = res.stdout.splitlines()
        assert max(len(x) for x in lines) <= columns, max(lines, key=len)
        # a reason's continuation lines are indented under its text, not at column 0
        assert any(x.startswith("      ") and x.strip() for x in lines)
    res = _robcal(["identifiability", "--poses", "30"], tmp_path)  # piped, no COLUMNS: 110
    assert max(len(x) for x in res.stdout.splitlines()) > 80


@pytest.mark.slow
def test_robots_fit_80_columns(tmp_path: Path) -> None:
    res = _robcal(["robots"], tmp_path, COLUMNS="80")
    assert res.returncode == 0, res.stderr
    assert_tables_fit(res.stdout)
    assert max(len(x) for x in res.stdout.splitlines()) <= 80


def test_demo_tables_fit_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    from robcal.study import run_seed_study

    res = run_seed_study(load_robot("er20_c10"), seed=0, methods=("ls", "lm"))
    monkeypatch.setattr(ui.out, "width", 80)
    with ui.out.capture() as captured:
        demo.print_study(res)
    text = captured.get()
    assert_tables_fit(text)
    assert max(len(x) for x in text.splitlines()) <= 80
    assert "0.0134" in text  # LM's validation RMS, whole


@pytest.mark.slow
def test_help_names_urdf_wherever_a_robot_is_taken() -> None:
    runner = CliRunner()
    for command in ("calibrate", "identifiability", "simulate", "plan"):
        res = runner.invoke(cli.app, [command, "--help"], env={"COLUMNS": "200"})
        assert res.exit_code == 0
        assert "URDF" in res.output, command
    res = runner.invoke(cli.app, ["compensate", "--help"], env={"COLUMNS": "200"})
    assert "URDF" in res.output


def test_compensate_numbers_targets_as_the_file_numbers_rows(tmp_path: Path) -> None:
    """A refused target is named by its row in the targets file (header = row 1), as
    ``calibrate`` names rows, and compensated.csv carries that row number."""
    import pandas as pd

    er20 = load_robot("er20_c10")
    model = tmp_path / "model.yaml"
    from robcal.io import robot_to_yaml

    model.write_text(robot_to_yaml(er20.with_tool([0.0, 0.0, 0.1]), "test"), encoding="utf-8")
    q = np.radians(np.array([[10.0, 5, 10, 0, 30, 0], [20, 0, 20, 0, 0, 0], [0, 0, 5, 0, 40, 0]]))
    targets = tmp_path / "programs.csv"
    write_dataset(targets, q, np.ones(3))  # the second program is singular (wrist straight)
    out = tmp_path / "compensated.csv"
    args = ["compensate", "--model", str(model), "--nominal", "er20_c10",
            "--targets", str(targets), "--out", str(out)]  # fmt: skip
    res = CliRunner().invoke(cli.app, args)
    table = pd.read_csv(out)
    assert list(table["row"]) == [2, 3, 4]
    refused = table[~table["ok"]]
    assert list(refused["row"]) == [3], res.output
    assert refused["reason"].iloc[0].startswith("target 3: ")
    assert "refused: target 3: " in res.output


@pytest.mark.slow
def test_first_compile_is_announced_once(tmp_path: Path) -> None:
    """With an empty numba cache the run says it compiles, on stderr only; then it is quiet."""
    cache = tmp_path / "numba-cache"
    args = ["identifiability", "--poses", "20", "--json"]
    first = _robcal(args, tmp_path, NUMBA_CACHE_DIR=str(cache))
    assert first.returncode == 0, first.stderr
    assert "compiling robcal's kernels (first run only" in first.stderr
    assert first.stdout.startswith("{") and "compiling" not in first.stdout
    assert len(first.stderr.strip().splitlines()) == 1
    second = _robcal(args, tmp_path, NUMBA_CACHE_DIR=str(cache))
    assert second.returncode == 0 and "compiling" not in second.stderr
    robots = _robcal(["robots"], tmp_path, NUMBA_CACHE_DIR=str(tmp_path / "other"))
    assert "compiling" not in robots.stderr


@pytest.mark.slow
def test_station_labels_a_b_print_whole(tmp_path: Path) -> None:
    """Stations labelled A, B, a, b: rich markup would read ``[a]`` and ``[b]`` as styles and
    print ``anchor.x`` for both; every anchor is named in full, and no two alike."""
    import pandas as pd

    sim = tmp_path / "sim"
    res = CliRunner().invoke(cli.app, ["simulate", "--stations", "4", "--poses", "80",
                                       "--out", str(sim)])  # fmt: skip
    assert res.exit_code == 0, res.output
    table = pd.read_csv(sim / "data.csv")
    assert sorted(set(table["station"])) == ["A", "B", "C", "D"]
    table["station"] = table["station"].map({"A": "A", "B": "B", "C": "a", "D": "b"})
    data = tmp_path / "labelled.csv"
    table.to_csv(data, index=False)
    args = ["calibrate", "--robot", "er20_c10", "--data", str(data), "--no-curve",
            "--out", str(tmp_path / "cal")]  # fmt: skip
    res = CliRunner().invoke(cli.app, args)
    assert res.exit_code in (0, 1), res.output
    subset = res.stdout.split("identified subset", 1)[1].split("condition number", 1)[0]
    named = [n.strip() for n in subset.split(":", 1)[1].split(",") if "anchor" in n]
    assert {"anchor[A].x", "anchor[B].x", "anchor[a].x", "anchor[b].x"} <= set(named)
    assert len(named) == len(set(named))
    assert "anchor.x" not in res.stdout
    rows = [x for x in res.stdout.splitlines() if "anchor[a].z" in x or "anchor[b].z" in x]
    assert len(rows) >= 2  # the parameter table names both


def test_calibrate_and_batch_share_their_calibration_options() -> None:
    """The options declared once (robcal.cli.options) read the same in both commands: name,
    flags, default and help."""
    import typer.main

    from robcal.cli.options import CalibrateArgs

    group = typer.main.get_command(cli.app)
    ctx = typer.Context(group)
    shared = {f.name for f in dataclasses.fields(CalibrateArgs)}

    def options(name: str) -> dict[str, tuple[object, ...]]:
        command = group.get_command(ctx, name)  # type: ignore[attr-defined]
        return {p.name: (tuple(p.opts), p.default, getattr(p, "help", None))
                for p in command.params if p.name in shared}  # fmt: skip

    calibrate, batch = options("calibrate"), options("batch")
    assert set(calibrate) == shared
    assert calibrate == batch
