"""Position calibration on real laser-tracker data: UR5 (base frame) and UR10 (tracker frame).

Full files from ../shared/datasets when present (else that case skips with a reason), and the
licensed subsets in tests/data either way. These exercise the position model end to end on data
nobody here wrote; the CLI path for position files is not built yet (issue 5).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.estimators import levenberg_marquardt
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import Position, fit_instrument
from robcal.problems import Problem
from robcal.robot import Robot, mdh_names

HERE = Path(__file__).parent
SHARED = HERE.parent.parent / "shared" / "datasets"
UR10_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
               "wrist_2_joint", "wrist_3_joint"]  # fmt: skip


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} not found: the full sets live in ../shared/datasets")
    return path


def _calibrate(robot: Robot, q: np.ndarray, measured: np.ndarray) -> tuple[Robot, Position]:
    """Tracker pose from a rigid fit of the nominal model, then LM over the identifiable subset of
    MDH, tool and tracker parameters."""
    start = fit_instrument(tool_points(robot, q), measured)
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(robot, start, q, measured, free)
    chosen = problem.with_free(analyze(problem).chosen)
    robot_fit, model = chosen.split(levenberg_marquardt(chosen).full)
    assert isinstance(model, Position)
    return robot_fit, model


def _tool_only(robot: Robot, q: np.ndarray, measured: np.ndarray) -> tuple[Robot, Position]:
    """The baseline a practitioner accepts: the nominal robot with the tracker pose and the tool
    point fitted (a TCP calibration), no link parameter changed."""
    start = fit_instrument(tool_points(robot, q), measured)
    free = ("tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(robot, start, q, measured, free)
    robot_fit, model = problem.split(levenberg_marquardt(problem).full)
    assert isinstance(model, Position)
    return robot_fit, model


def _errors(robot: Robot, model: Position, q: np.ndarray, measured: np.ndarray) -> np.ndarray:
    return np.asarray(
        np.linalg.norm(model.predict(tool_points(robot, q)).reshape(-1, 3) - measured, axis=1)
    )


def _ur5(path: Path) -> tuple[np.ndarray, np.ndarray]:
    t = pd.read_csv(path)
    q = np.radians(t[[f"joint_{k}" for k in range(1, 7)]].to_numpy())
    return q, t[["x_t", "y_t", "z_t"]].to_numpy() - t[["x_dif", "y_dif", "z_dif"]].to_numpy()


@pytest.mark.parametrize("which", ["subset", "full"])
def test_ur5_position_calibration(which: str) -> None:
    if which == "full":
        folder = SHARED / "ur5_wam_laser_tracker" / "UR5"
        grid = _need(folder / "3D_UR5_uncalibrated_grid_cleaned.csv")
        random = folder / "3D_UR5_uncalibrated_random_cleaned.csv"
    else:
        grid, random = HERE / "data/ur5/grid_subset.csv", HERE / "data/ur5/random.csv"
    q, m = _ur5(grid)
    qr, mr = _ur5(random)
    cal = np.arange(q.shape[0])[:: max(1, q.shape[0] // 200)][:200]
    held = np.setdiff1d(np.arange(q.shape[0]), cal)
    robot = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    fitted, model = _calibrate(robot, q[cal], m[cal])
    before = _errors(robot, Position(), qr, mr).mean()
    tcp_robot, tcp_model = _tool_only(robot, q[cal], m[cal])
    tool = _errors(tcp_robot, tcp_model, qr, mr).mean()
    after = _errors(fitted, model, qr, mr).mean()
    held_after = _errors(fitted, model, q[held], m[held]).mean()
    print(
        f"UR5 {which}: random poses mean {before:.3f} (tool point and tracker fitted {tool:.3f})"
        f" -> {after:.4f} mm; held-out grid "
        f"{_errors(robot, Position(), q[held], m[held]).mean():.3f} -> {held_after:.4f} mm"
    )
    assert before > 2.0 and after <= 0.12, (which, before, after)
    assert after < 0.25 * tool, (which, tool, after)  # measured 0.21 (subset and full)
    assert held_after <= 0.15
    assert max(abs(v) for v in fitted.to_vector() - robot.to_vector()) < 50.0  # no blow-up


def _ur10(path: Path) -> tuple[np.ndarray, np.ndarray]:
    t = pd.read_csv(path, sep=";", decimal=",")
    return (t[UR10_JOINTS].to_numpy(float),
            t[["measurement_x", "measurement_y", "measurement_z"]].to_numpy(float))  # fmt: skip


@pytest.mark.parametrize("which", ["subset", "full"])
def test_ur10_series_c_and_d(which: str) -> None:
    if which == "full":
        c_path = _need(SHARED / "ur10_laser_tracker/Series_C/measurements_random_poses.csv")
        d_path = SHARED / "ur10_laser_tracker/Series_D/measurements_iso_cubes.csv"
    else:
        c_path, d_path = (
            HERE / "data/ur10/series_c_subset.csv",
            HERE / "data/ur10/series_d_subset.csv",
        )
    q, m = _ur10(c_path)
    assert np.isfinite(q).all() and np.isfinite(m).all()  # the decimal commas were read
    order = np.random.default_rng(0).permutation(q.shape[0])
    held, cal = np.sort(order[: q.shape[0] // 5]), np.sort(order[q.shape[0] // 5 :])
    robot = load_robot("ur10").with_tool([0.0, 0.0, 109.0])
    rigid = fit_instrument(tool_points(robot, q[cal]), m[cal])  # "before": nominal + rigid fit
    fitted, model = _calibrate(robot, q[cal], m[cal])
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    before = rms(_errors(robot, rigid, q[held], m[held]))
    tool = rms(_errors(*_tool_only(robot, q[cal], m[cal]), q[held], m[held]))
    after = rms(_errors(fitted, model, q[held], m[held]))
    assert 4.0 < before < 7.0  # the data set's README: about 5.7 mm after a rigid fit
    assert 1 - after / before >= 0.85, (which, before, after)
    # Most of that is the tool length: against the tool-fitted baseline about half.
    assert tool < 0.25 * before and 0.40 <= 1 - after / tool, (which, tool, after)
    # Series D was recorded in another tracker set-up: re-register both models by a rigid fit
    # (which also soaks up part of any model error, so it flatters "before" as well).
    qd, md = _ur10(d_path)
    d_before = rms(_errors(robot, fit_instrument(tool_points(robot, qd), md), qd, md))
    d_after = rms(_errors(fitted, fit_instrument(tool_points(fitted, qd), md), qd, md))
    print(
        f"UR10 {which}: series C held-out RMS {before:.3f} (tool point fitted {tool:.3f}) -> "
        f"{after:.3f} mm ({100 * (1 - after / tool):.1f}% less than the tool-fitted); "
        "series D, each model rigidly re-registered, "
        f"{d_before:.3f} -> {d_after:.3f} mm"
    )
    assert d_after < d_before, (d_before, d_after)


@pytest.mark.slow
def test_cli_calibrates_from_a_tracker_file_with_decimal_commas(tmp_path: Path) -> None:
    """The UR10 file as recorded (';' between fields, decimal commas), through robcal calibrate."""
    from typer.testing import CliRunner

    from robcal.cli import app

    args = ["calibrate", "--robot", "ur10", "--tool", "0,0,109",
            "--data", str(HERE / "data/ur10/series_c_subset.csv"), "--joints",
            ",".join(UR10_JOINTS), "--joint-unit", "rad",
            "--position", "measurement_x,measurement_y,measurement_z", "--decimal", ",",
            "--out", str(tmp_path)]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    import json

    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["measurements"] == "position"
    # Against the nominal robot with only the tracker fitted 5.5 -> 0.47 mm; most of that is
    # the tool length (about 93 mm along the flange, not 109): against the nominal robot with
    # the tool point fitted too (1.0 mm) calibration removes about half.
    v = doc["validation"]
    assert v["rms_reduction_nominal"] >= 0.85
    assert v["rms_reduction_against"] == "nominal_tool"
    assert v["before_tool"]["rms"] < 0.25 * v["before"]["rms"]
    assert 0.40 <= v["rms_reduction"] < v["rms_reduction_nominal"]
    assert doc["baselines"]["nominal_tool"] == v["before_tool"]
    assert doc["implausible"] == [], doc["implausible_details"]
    assert "inst.rz" in doc["identifiability"]["chosen"]
    assert "Validation position error" in res.stdout
    # Every row in the unit it states: the tracker's angles in deg like the robot's.
    rows = {p["name"]: p for p in doc["parameters"]}
    assert rows["inst.rz"]["unit"] == "deg" and rows["alpha[1]"]["unit"] == "deg"
    assert rows["inst.x"]["unit"] == "mm" and rows["a[2]"]["unit"] == "mm"
    nominal = load_robot("ur10")
    assert rows["alpha[1]"]["nominal"] == pytest.approx(np.degrees(nominal.alpha[1]))
    # The tracker sees the base frame through its own pose, and the text says so.
    reasons = " ".join(e["reason"] for e in doc["identifiability"]["eliminated"])
    assert "laser tracker" in reasons and "distances" not in reasons
