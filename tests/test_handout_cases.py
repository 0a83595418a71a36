"""No model that the output itself calls implausible or harmful reaches a user without --force:
the cases a new user ran into, each simulated with a known truth, through the CLI.

- a tool point typed in metres (``--tool 0,0,0.15`` for a 150 mm tool);
- another robot's data (a UR5 file calibrated as a UR10);
- readings logged one sample after their joints on a trajectory (a latency).

Each ends with exit status 1, ``result.json`` and the report written, no
``calibrated_robot.*``, and a sentence naming the likely cause with the fix. The same data with
the right option hand the model out.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from helpers import rigid_rms
from robcal.cli import app
from robcal.io import load_robot
from robcal.kinematics import tool_points

runner = CliRunner()
ROBOT_FILES = Path(__file__).resolve().parents[1] / "src/robcal/robots"


def _text(output: str) -> str:
    return " ".join(output.split())


def _simulate(folder: Path, *args: str) -> Path:
    res = runner.invoke(app, ["simulate", "--out", str(folder), *args])
    assert res.exit_code == 0, res.output
    return folder / "data.csv"


def _calibrate(data: Path, out: Path, *args: str) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    res = runner.invoke(app, ["calibrate", "--data", str(data), "--out", str(out), "--no-curve",
                              *args])  # fmt: skip
    doc = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    return res.exit_code, _text(res.output), doc


def _refused(out: Path, code: int, text: str, doc: dict) -> None:  # type: ignore[type-arg]
    assert code == 1, text
    assert (out / "result.json").exists() and (out / "report.html").exists()
    assert not (out / "calibrated_robot.yaml").exists()
    assert not (out / "calibrated_robot.urdf").exists()
    assert doc["verdict"]["model_written_without_force"] is False
    assert "not written (--force writes it)" in text


@pytest.fixture(scope="module")
def tool_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("tool")
    text = (ROBOT_FILES / "er20_c10.yaml").read_text()
    lines = [("tool: {x: 0, y: 0, z: 150}" if ln.startswith("tool:") else ln)
             for ln in text.splitlines()]  # fmt: skip
    robot = folder / "er20_tool.yaml"
    robot.write_text("\n".join(lines) + "\n")
    return _simulate(folder / "sim", "--robot", str(robot), "--poses", "120", "--seed", "2")


@pytest.mark.slow
def test_a_tool_in_metres_is_refused_with_the_fix(tool_data: Path, tmp_path: Path) -> None:
    out = tmp_path / "metres"
    code, text, doc = _calibrate(tool_data, out, "--robot", "er20_c10", "--tool", "0,0,0.15")
    _refused(out, code, text, doc)
    assert "d[6]" in doc["implausible"]
    assert "rerun with --tool 0,0,150" in text
    assert any(c["kind"] == "unit" for c in doc["verdict"]["causes"])
    # The fix hands the model out.
    good = tmp_path / "mm"
    code, text, doc = _calibrate(tool_data, good, "--robot", "er20_c10", "--tool", "0,0,150")
    assert code == 0, text
    assert (good / "calibrated_robot.yaml").exists() and doc["implausible"] == []
    # --force writes the refused model, and still exits 1.
    forced = tmp_path / "forced"
    code, text, _ = _calibrate(tool_data, forced, "--robot", "er20_c10", "--tool", "0,0,0.15",
                               "--force")  # fmt: skip
    assert code == 1 and (forced / "calibrated_robot.yaml").exists()
    assert "written because of --force" in text


@pytest.mark.slow
def test_another_robots_data_are_refused_and_the_robot_named(tmp_path: Path) -> None:
    data = _simulate(tmp_path / "ur5", "--robot", "ur5", "--poses", "120", "--seed", "1")
    out = tmp_path / "as_ur10"
    code, text, doc = _calibrate(data, out, "--robot", "ur10")
    _refused(out, code, text, doc)
    assert "is this the right --robot?" in text and "built-in ur5" in text
    assert any(c["kind"] == "robot" for c in doc["verdict"]["causes"])
    right = tmp_path / "as_ur5"
    code, text, _ = _calibrate(data, right, "--robot", "ur5")
    assert code == 0 and (right / "calibrated_robot.yaml").exists(), text


def _late(data: Path, folder: Path) -> Path:
    """The same trajectory with every reading one row after its joints."""
    frame = pd.read_csv(data)
    late = frame.copy()
    late["distance"] = frame["distance"].shift(1)
    late = late.iloc[1:].drop(columns=["true_distance", "unmodelled_mm"], errors="ignore")
    path = folder / "late.csv"
    late.to_csv(path, index=False)
    return path


@pytest.mark.slow
def test_readings_one_sample_late_are_refused_and_the_latency_named(tmp_path: Path) -> None:
    data = _simulate(tmp_path / "path", "--path", "trajectory", "--poses", "600",
                     "--unmodelled", "0", "--errors", "paper")  # fmt: skip
    out = tmp_path / "late"
    code, text, doc = _calibrate(_late(data, tmp_path), out, "--robot", "er20_c10")
    _refused(out, code, text, doc)
    assert "a latency between the two streams" in text and "after their joints" in text
    assert any(c["kind"] == "latency" for c in doc["verdict"]["causes"])
    # On the same path without the shift nothing is said of a latency.
    clean = tmp_path / "clean"
    code, text, doc = _calibrate(data, clean, "--robot", "er20_c10")
    assert not any(c["kind"] == "latency" for c in doc["verdict"]["causes"]), text


@pytest.mark.slow
def test_a_written_model_is_no_farther_from_the_truth_than_the_nominal(
    tool_data: Path, tmp_path: Path
) -> None:
    """The other side of the rule: a model that is handed out is closer to the true robot
    (tool points over the joint limits, after a rigid alignment) than the nominal one."""
    out = tmp_path / "ok"
    code, text, _ = _calibrate(tool_data, out, "--robot", "er20_c10", "--tool", "0,0,150")
    assert code == 0, text
    truth = load_robot(tool_data.parent / "true_robot.yaml")
    nominal = load_robot(ROBOT_FILES / "er20_c10.yaml")
    nominal = replace(nominal, tool=np.array([0.0, 0.0, 150.0]))
    model = load_robot(out / "calibrated_robot.yaml")
    rng = np.random.default_rng(0)
    q = rng.uniform(nominal.q_min, nominal.q_max, (2000, nominal.n_joints))
    target = tool_points(truth, q)
    assert rigid_rms(tool_points(model, q), target) < 0.2 * rigid_rms(
        tool_points(nominal, q), target
    )


def _box(data: Path) -> tuple[np.ndarray, np.ndarray]:
    """The joint box (rad) of a simulated file's ``j1..j6`` columns (deg)."""
    q = np.radians(pd.read_csv(data)[[f"j{k}" for k in range(1, 7)]].to_numpy())
    return q.min(axis=0), q.max(axis=0)


@pytest.mark.slow
def test_a_fitted_latency_hands_out_no_model_farther_than_the_nominal(tmp_path: Path) -> None:
    """Readings one sample late with ``--extras latency``: the latency is fitted, and a model
    that is written must be no farther from the true robot than the nominal one, inside the
    campaign's joint box and over the joint limits (before the evidence scale of the
    tolerances, the written model was 1.205 mm off over the limits against the nominal 0.961)."""
    data = _simulate(tmp_path / "late", "--path", "trajectory", "--poses", "600",
                     "--unmodelled", "0", "--errors", "paper", "--latency", "1")  # fmt: skip
    out = tmp_path / "fit"
    code, text, doc = _calibrate(data, out, "--robot", "er20_c10", "--extras", "latency")
    if code == 1:
        _refused(out, code, text, doc)
        return
    assert code == 0, text
    truth = load_robot(data.parent / "true_robot.yaml")
    nominal = load_robot(ROBOT_FILES / "er20_c10.yaml")
    model = load_robot(out / "calibrated_robot.yaml")
    rng = np.random.default_rng(0)
    for lo, hi in (_box(data), (nominal.q_min, nominal.q_max)):
        q = rng.uniform(lo, hi, (2000, nominal.n_joints))
        target = tool_points(truth, q)
        assert rigid_rms(tool_points(model, q), target) <= rigid_rms(
            tool_points(nominal, q), target
        ), (lo, hi)
