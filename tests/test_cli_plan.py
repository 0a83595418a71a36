"""``robcal plan``: the files it writes, the round trip through simulate and calibrate, the
audit of a measured campaign, and its one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner, Result

from robcal.cli import app
from robcal.io import load_robot
from robcal.io.dataset import read_dataset
from robcal.kinematics import tool_points

runner = CliRunner()

#: Small pools keep the commands quick.
FEW = ["--candidates", "1000"]
JOINTS = [f"j{j}" for j in range(1, 7)]


def _plan(out: Path, *args: str) -> Result:
    return runner.invoke(app, ["plan", "--out", str(out), *FEW, *args])


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One plan of 30 poses with its curve (the only run here that draws the curve)."""
    out = tmp_path_factory.mktemp("plan") / "p"
    res = _plan(out, "--poses", "30", "--seed", "1")
    assert res.exit_code == 0, res.output
    return out


def _one_line_error(res: Result, *fragments: str) -> None:
    assert res.exit_code == 2, res.output
    err = res.stderr
    assert err.startswith("robcal: error: ") and err.count("\n") == 1, err
    for f in fragments:
        assert f in err, err


@pytest.mark.slow
def test_plan_writes_poses_plan_and_plots(plan_dir: Path) -> None:
    assert sorted(p.name for p in plan_dir.iterdir()) == sorted(
        ["poses.csv", "plan.json", "rms_vs_poses.png", "plan_3d.png"]
    )
    for png in ("rms_vs_poses.png", "plan_3d.png"):
        assert (plan_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    poses = pd.read_csv(plan_dir / "poses.csv")
    assert list(poses.columns) == ["pose", *JOINTS, "station", "x_mm", "y_mm", "z_mm",
                                   "cable_mm"]  # fmt: skip
    assert poses["pose"].tolist() == list(range(1, 31))
    assert set(poses["station"]) == {"A"}
    doc = json.loads((plan_dir / "plan.json").read_text())
    anchor = np.array(doc["anchors_mm"]["A"])
    # joints in deg: the tool points and cable lengths follow from them with the nominal robot
    robot = load_robot("er20_c10")
    q = np.radians(poses[JOINTS].to_numpy())
    assert np.all(q >= robot.q_min - 1e-9) and np.all(q <= robot.q_max + 1e-9)
    assert np.degrees(np.ptp(q, axis=0)).max() > 20  # degrees, not radians
    pts = tool_points(robot, q)
    np.testing.assert_allclose(poses[["x_mm", "y_mm", "z_mm"]].to_numpy(), pts, atol=1e-3)
    np.testing.assert_allclose(poses["cable_mm"], np.linalg.norm(pts - anchor, axis=1), atol=1e-3)
    assert doc["n_poses"] == 30 and doc["instrument"] == "drawwire"
    planned = doc["planned"]["predicted_validation_rms_mm"]
    random = doc["random"]["predicted_validation_rms_mm"]
    assert 0 < planned < random
    assert [c["n_poses"] for c in doc["curve"]][:3] == [10, 15, 20]
    for c in doc["curve"]:
        assert set(c) == {"n_poses", "planned_rms_mm", "random_rms_mm"}
        assert c["planned_rms_mm"] <= c["random_rms_mm"] * 1.05
    assert len(doc["identified"]) == 19
    assert doc["criterion"] == "D" and doc["sigma_mm"] == pytest.approx(0.01)


@pytest.mark.slow
def test_plan_round_trip_through_simulate_and_calibrate(plan_dir: Path, tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(plan_dir / "poses.csv"),
                              "--errors", "paper", "--out", str(sim), "--seed", "2"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"anchors from {plan_dir / 'plan.json'}" in res.stdout
    data = pd.read_csv(sim / "data.csv")
    poses = pd.read_csv(plan_dir / "poses.csv")
    np.testing.assert_allclose(data[JOINTS].to_numpy(), poses[JOINTS].to_numpy(), atol=1e-9)
    truth = json.loads((sim / "truth.json").read_text())
    plan = json.loads((plan_dir / "plan.json").read_text())
    assert truth["stations"]["A"]["anchor"] == pytest.approx(plan["anchors_mm"]["A"])
    cal = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(sim / "data.csv"),
                              "--out", str(tmp_path / "cal"), "--no-curve"])  # fmt: skip
    assert cal.exit_code in (0, 1), cal.output  # it read the file (2 would be a refusal)
    assert (tmp_path / "cal" / "result.json").exists()


def test_poses_file_with_a_distance_column_is_a_dataset(plan_dir: Path, tmp_path: Path) -> None:
    poses = pd.read_csv(plan_dir / "poses.csv")
    poses["distance"] = poses["cable_mm"] + 0.01
    path = tmp_path / "measured.csv"
    poses.to_csv(path, index=False)
    data = read_dataset(path, 6)
    np.testing.assert_allclose(data.q, np.radians(poses[JOINTS].to_numpy()), rtol=0, atol=1e-15)
    np.testing.assert_allclose(data.distance, poses["distance"].to_numpy())
    assert data.station_labels == ("A",) and np.all(data.station == 0)
    assert set(data.ignored) >= {"pose", "x_mm", "y_mm", "z_mm", "cable_mm"}
    assert data.kind == "distance"


@pytest.mark.slow
def test_no_curve_writes_no_curve_plot_and_force_replaces(plan_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "p"
    shutil.copytree(plan_dir, out)
    before = (out / "poses.csv").read_text()
    _one_line_error(_plan(out, "--poses", "12", "--no-curve"), "already holds earlier robcal",
                    "--force")  # fmt: skip
    assert (out / "poses.csv").read_text() == before  # refused before writing anything
    res = _plan(out, "--poses", "12", "--no-curve", "--force")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["plan.json", "plan_3d.png", "poses.csv"]
    assert len(pd.read_csv(out / "poses.csv")) == 12
    doc = json.loads((out / "plan.json").read_text())
    assert doc["n_poses"] == 12 and doc["curve"] == []


@pytest.mark.slow
def test_plan_with_stations_cable_and_joint_box(tmp_path: Path) -> None:
    out = tmp_path / "p"
    res = _plan(out, "--poses", "16", "--no-curve", "--stations", "2", "--cable", "1200,2300",
                "--joint-box", "1:-30:90,4:-60:60")  # fmt: skip
    assert res.exit_code == 0, res.output
    poses = pd.read_csv(out / "poses.csv")
    assert set(poses["station"]) == {"A", "B"}
    assert poses["cable_mm"].between(1200, 2300).all()
    assert poses["j1"].between(-30, 90).all() and poses["j4"].between(-60, 60).all()
    doc = json.loads((out / "plan.json").read_text())
    assert set(doc["anchors_mm"]) == {"A", "B"}
    assert doc["constraints"]["cable_mm"] == [1200.0, 2300.0]


@pytest.mark.slow
def test_audit_of_a_simulated_campaign(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses", "25", "--errors", "paper", "--out", str(sim),
                              "--seed", "4"])  # fmt: skip
    assert res.exit_code == 0, res.output
    out = tmp_path / "p"
    res = _plan(out, "--audit", str(sim / "data.csv"), "--poses", "6", "--no-curve")
    assert res.exit_code == 0, res.output
    assert "audited campaign: 25 poses" in res.stdout
    doc = json.loads((out / "plan.json").read_text())
    audit = doc["audit"]
    assert audit["file"] == str(sim / "data.csv")
    assert audit["n_measured"] == 25 and audit["extra_poses"] == 6
    assert audit["measured"]["n_poses"] == 25 and doc["planned"]["n_poses"] == 31
    after = doc["planned"]["predicted_validation_rms_mm"]
    assert after < audit["measured"]["predicted_validation_rms_mm"]
    assert len(pd.read_csv(out / "poses.csv")) == 6


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--criterion", "X"], ["--criterion must be one of D, E, O1, I", "'X'"]),
        (["--instrument", "laser"], ["--instrument must be one of drawwire, tracker"]),
        (["--anchor", "1500,800,300", "--anchor-region", "0,2000,0,2000,0,1000"],
         ["--anchor", "--anchor-region", "not both"]),
        (["--instrument", "tracker", "--cable", "1000,2000"], ["--cable applies to"]),
        (["--instrument", "tracker", "--anchor-region", "0,2000,0,2000,0,1000"],
         ["--anchor-region applies to --instrument drawwire only"]),
        (["--joint-box", "1:-30"], ["--joint-box", "joint:low:high"]),
        (["--joint-box", "4:10:-10"], ["--joint-box", "must be below"]),
        (["--joint-box", "9:0:10"], ["--joint-box", "joint 9"]),
        (["--cable", "2000"], ["--cable must be two numbers"]),
        (["--poses", "0"], ["--poses must be at least 1"]),
        (["--candidates", "10"], ["--candidates must be at least 100"]),
    ],
)  # fmt: skip
def test_plan_errors_exit_2_with_one_line(
    tmp_path: Path, args: list[str], fragments: list[str]
) -> None:
    out = tmp_path / "p"
    res = runner.invoke(app, ["plan", "--out", str(out), "--candidates", "300", "--no-curve",
                              *args])  # fmt: skip
    _one_line_error(res, *fragments)
    assert not out.exists()  # nothing written
