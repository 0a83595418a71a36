"""A new user's ordinary mistakes end in a clear refusal, not a confident, wrong model.

Each test is a row of the issue's table: metres read as mm (and the reverse), joints in the
other angle unit, one absurd reading or position, a model compensated against the wrong robot.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.io import load_robot, read_dataset
from robcal.sanity import SLACK_MM, impossible_readings

runner = CliRunner()
HERE = Path(__file__).parent
UR10_JOINTS = ("shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,wrist_2_joint,"
               "wrist_3_joint")  # fmt: skip


@pytest.fixture(scope="module")
def table(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    folder = tmp_path_factory.mktemp("sim")
    res = runner.invoke(app, ["simulate", "--poses", "120", "--errors", "paper", "--out",
                              str(folder)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return pd.read_csv(folder / "data.csv")


def _calibrate(path: Path, out: Path, *extra: str) -> tuple[int, str]:
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(path), "--out",
                              str(out), "--no-curve", *extra])  # fmt: skip
    return res.exit_code, res.output


def _one_line_error(code: int, output: str) -> str:
    assert code == 2, output
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robcal: error: "), output
    assert "Traceback" not in output
    return lines[0]


def _write(table: pd.DataFrame, path: Path) -> Path:
    table.to_csv(path, index=False)
    return path


@pytest.mark.slow
def test_metres_read_as_mm(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.copy()
    t["distance"] /= 1000.0
    code, out = _calibrate(_write(t, tmp_path / "m.csv"), tmp_path / "out")
    line = _one_line_error(code, out)
    assert "length unit looks wrong" in line and "--length-unit m" in line
    assert not (tmp_path / "out").exists()
    # Declared, the same file calibrates.
    code, out = _calibrate(tmp_path / "m.csv", tmp_path / "ok", "--length-unit", "m")
    assert code == 0, out


def test_mm_read_as_metres(table: pd.DataFrame, tmp_path: Path) -> None:
    code, out = _calibrate(_write(table, tmp_path / "mm.csv"), tmp_path / "out", "--length-unit",
                           "m")  # fmt: skip
    line = _one_line_error(code, out)
    assert "cannot vary more than the point moves" in line and "--length-unit mm" in line


@pytest.mark.slow
def test_radians_read_as_degrees_and_the_reverse(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.copy()
    joints = [f"j{k}" for k in range(1, 7)]
    t[joints] = np.radians(t[joints])
    code, out = _calibrate(_write(t, tmp_path / "rad.csv"), tmp_path / "out")
    line = _one_line_error(code, out)
    assert "they look like radians" in line and "--joint-unit rad" in line
    code, out = _calibrate(tmp_path / "rad.csv", tmp_path / "ok", "--joint-unit", "rad")
    assert code == 0, out
    code, out = _calibrate(_write(table, tmp_path / "deg.csv"), tmp_path / "out", "--joint-unit",
                           "rad")  # fmt: skip
    line = _one_line_error(code, out)
    assert "more than a full turn" in line and "--joint-unit deg" in line


@pytest.mark.slow
def test_one_absurd_reading_is_named_before_any_fit(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.copy()
    t.loc[7, "distance"] = 1e12  # file row 9
    path = _write(t, tmp_path / "wild.csv")
    line = _one_line_error(*_calibrate(path, tmp_path / "out"))
    assert "row 9" in line and "1e+12 mm" in line and "--drop-outliers" in line
    code, out = _calibrate(path, tmp_path / "kept", "--drop-outliers")
    assert code == 0, out
    doc = json.loads((tmp_path / "kept" / "result.json").read_text())
    assert 9 in doc["dropped_rows"]
    assert doc["validation"]["after"]["rms"] < 0.03  # the start was not thrown off
    assert "1 impossible reading(s) left out" in " ".join(out.split())


def test_the_bound_holds_for_a_true_campaign_with_an_offset(
    table: pd.DataFrame, tmp_path: Path
) -> None:
    """The bound is a physical one: a genuine file with a large sensor offset has no
    impossible reading, and a reading just beyond the tool cloud's diameter is one."""
    robot = load_robot("er20_c10")
    t = table.copy()
    t["distance"] += 700.0
    path = tmp_path / "offset.csv"
    data = read_dataset(_write(t, path), 6)
    assert impossible_readings(data, robot).size == 0
    from robcal.kinematics import tool_points

    points = tool_points(robot, data.q)
    radius = float(np.max(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    # (100 mm more than the bound: moving one reading shifts the median by up to a gap)
    t.loc[3, "distance"] = float(np.median(t["distance"])) + 2 * radius + SLACK_MM + 100.0
    data = read_dataset(_write(t, path), 6)
    assert list(impossible_readings(data, robot)) == [3]


def test_tracker_positions_in_metres(tmp_path: Path) -> None:
    args = ["calibrate", "--robot", "ur10", "--tool", "0,0,109", "--data",
            str(HERE / "data/ur10/series_c_subset.csv"), "--joints", UR10_JOINTS,
            "--joint-unit", "rad", "--position", "measurement_x,measurement_y,measurement_z",
            "--decimal", ",", "--out", str(tmp_path / "o"), "--no-curve",
            "--length-unit", "m"]  # fmt: skip
    res = runner.invoke(app, args)
    line = _one_line_error(res.exit_code, res.output)
    assert "a tracker's frame is rigid" in line and "--length-unit mm" in line


def test_compensate_refuses_a_model_of_another_robot(tmp_path: Path) -> None:
    from robcal.io.robot_file import robot_to_yaml

    model = tmp_path / "ur5_calibrated.yaml"
    ur5 = load_robot("ur5")
    model.write_text(robot_to_yaml(ur5))
    targets = tmp_path / "t.csv"
    targets.write_text("j1,j2,j3,j4,j5,j6\n0,-60,40,10,30,0\n")
    args = ["compensate", "--model", str(model), "--targets", str(targets), "--out",
            str(tmp_path / "c.csv")]  # fmt: skip
    res = runner.invoke(app, [*args, "--nominal", "kr5"])
    line = _one_line_error(res.exit_code, res.output)
    assert "was not calibrated from this robot" in line and "kr5" in line
    assert not (tmp_path / "c.csv").exists()
    # Same limits, another geometry: a link 300 mm off is named.
    from dataclasses import replace

    other = replace(ur5, d=ur5.d + np.array([0.0, 0.0, 0.0, 300.0, 0.0, 0.0]))
    model.write_text(robot_to_yaml(other))
    res = runner.invoke(app, [*args, "--nominal", "ur5"])
    line = _one_line_error(res.exit_code, res.output)
    assert "d[4] = 409.15 mm" in line and "109.15 mm" in line
    # The model itself, or one within a calibration's change, is accepted.
    model.write_text(robot_to_yaml(replace(ur5, d=ur5.d + 0.8)))
    res = runner.invoke(app, [*args, "--nominal", "ur5"])
    assert res.exit_code == 0, res.output


@pytest.mark.slow
def test_a_fit_that_does_not_help_is_not_a_success(table: pd.DataFrame, tmp_path: Path) -> None:
    """--method rpf alone on a normal file (the issue: 0.589 -> 0.815 mm, "-38% less", exit 0):
    now the table and the summary say so, exit 1, and no model without --force."""
    path = _write(table, tmp_path / "d.csv")
    code, out = _calibrate(path, tmp_path / "rpf", "--method", "rpf")
    text = " ".join(out.split())
    assert code == 1, text
    assert "the fit did not help" in text and "--force writes it" in text
    assert "does not beat the better baseline" in text  # the table's caption
    assert not (tmp_path / "rpf" / "calibrated_robot.yaml").exists()
    doc = json.loads((tmp_path / "rpf" / "result.json").read_text())
    assert doc["verdict"]["helps"] is False and doc["verdict"]["reason"]
    code, out = _calibrate(path, tmp_path / "forced", "--method", "rpf", "--force")
    assert code == 1 and (tmp_path / "forced" / "calibrated_robot.yaml").exists()
    assert "written because of --force" in " ".join(out.split())
    # LM on the same file helps, clearly.
    code, out = _calibrate(path, tmp_path / "lm")
    doc = json.loads((tmp_path / "lm" / "result.json").read_text())
    assert code == 0 and doc["verdict"]["helps"] and doc["verdict"]["sign_test_p"] < 0.05


def test_verdict_needs_more_than_noise() -> None:
    """The sign test: a model closer on about half the poses does not help; one closer on
    nearly all does, however spread the baseline's errors; a non-converged estimate never
    does; twelve poses all closer are enough, four are not."""
    from dataclasses import replace

    from robcal.calibration import Validation, verdict
    from robcal.estimators.base import Estimate

    rng = np.random.default_rng(0)
    base = rng.normal(0, 1.0, 200)
    est = Estimate("lm", (), np.zeros(0), np.zeros(0), np.zeros((0, 0)), np.zeros(0), 1, 0.0,
                   True, "ok")  # fmt: skip
    rows = np.arange(200)
    close = Validation("v", rows, base, base * 0.99 + rng.normal(0, 0.3, 200), base)
    assert not verdict(close, est).helps
    clear = Validation("v", rows, base, base * 0.3, base * 1.1)
    assert verdict(clear, est).helps
    lost = verdict(clear, replace(est, converged=False, message="cap"))
    assert not lost.helps and lost.reason == "the estimator did not converge (cap)"
    # A fit at the noise floor against heavy-tailed baseline errors (the case a test on
    # squared errors refused): every pose closer.
    heavy = np.array([0.02, 0.03, 0.05, 0.04, 0.06, 0.02, 0.03, 0.04, 0.05, 0.03, 0.02, 1.3])
    tiny = np.full(12, 0.015)
    twelve = verdict(Validation("v", np.arange(12), heavy * 10, tiny, heavy * 10), est)
    assert twelve.helps and twelve.better == 1.0 and twelve.p == pytest.approx(0.5**12)
    four = verdict(Validation("v", np.arange(4), heavy[:4] * 10, tiny[:4], heavy[:4] * 10), est)
    assert not four.helps and "too few to show it, --kfold 5" in (four.reason or "")


@pytest.mark.parametrize("k", ["1", "-2"])
def test_kfold_one_is_refused_not_a_silent_hold_out(
    table: pd.DataFrame, tmp_path: Path, k: str
) -> None:
    code, out = _calibrate(_write(table, tmp_path / "d.csv"), tmp_path / "o", "--kfold", k)
    line = _one_line_error(code, out)
    assert f"--kfold must be 0 (a hold-out) or at least 2 folds, got {k}" in line


@pytest.mark.slow
def test_one_gross_error_among_good_readings_stops_the_run(
    table: pd.DataFrame, tmp_path: Path
) -> None:
    """A distance 300 mm off (possible for the robot, so not caught before the fit): a robust
    fit puts it thousands of sigma away; least squares would spread it, so the run stops
    naming the row, and --drop-outliers or --method lm_robust gets a good model."""
    t = table.copy()
    t.loc[4, "distance"] += 300.0  # file row 6
    path = _write(t, tmp_path / "shift.csv")
    line = _one_line_error(*_calibrate(path, tmp_path / "o"))
    assert "row 6: a gross error" in line and "--drop-outliers" in line
    # In a validation fold it would make any model look alike: every pose is screened.
    from robcal.calibration import CalibrationOptions, split_poses
    from robcal.splits import parse_split

    data = read_dataset(path, 6)
    folds, _ = split_poses(data, CalibrationOptions(), parse_split("random"))
    held = int(folds[0][0])
    t2 = table.copy()
    t2.loc[held, "distance"] -= 300.0
    line = _one_line_error(*_calibrate(_write(t2, tmp_path / "held.csv"), tmp_path / "h"))
    assert f"row {held + 2}: a gross error" in line
    for extra in (["--drop-outliers"], ["--method", "lm_robust"]):
        code, out = _calibrate(path, tmp_path / extra[-1], *extra)
        doc = json.loads((tmp_path / extra[-1] / "result.json").read_text())
        assert code == 0 and doc["validation"]["after"]["rms"] < 0.05, (extra, out)


def test_a_key_twice_in_a_robot_file_or_column_map_is_an_error(tmp_path: Path) -> None:
    """YAML keeps the last of two equal keys silently; robcal names the key and its line."""
    from robcal.errors import DataError, RobotFileError
    from robcal.io.dataset import load_column_map
    from robcal.io.robot_file import parse_robot, robot_to_yaml

    text = robot_to_yaml(load_robot("er20_c10"))
    twice = text.replace("tool: ", "tool: {x: 0, y: 0, z: 5}\ntool: ", 1)
    with pytest.raises(RobotFileError, match=r"key 'tool' appears twice .*\(line \d+\); keep one"):
        parse_robot(twice, "r.yaml")
    parse_robot(text, "r.yaml")  # once is fine
    cmap = tmp_path / "map.yaml"
    cmap.write_text("columns: {distance: wire, distance: wire2}\n")
    with pytest.raises(DataError, match="key 'distance' appears twice"):
        load_column_map(cmap)


def test_blank_lines_keep_the_row_numbers_and_header_spaces_are_ignored(
    table: pd.DataFrame, tmp_path: Path
) -> None:
    """A blank line counts in a spreadsheet's row numbers, so an error after it names the row
    the user sees; a header cell "distance " is the distance column."""
    lines = _write(table, tmp_path / "d.csv").read_text().splitlines()
    lines.insert(5, "")  # a blank line 6: the pose of file line 7 is row 7
    cells = lines[10].split(",")
    cells[1] = "oops"  # file line 11
    lines[10] = ",".join(cells)
    path = tmp_path / "blank.csv"
    path.write_text("\n".join(lines) + "\n")
    line = _one_line_error(*_calibrate(path, tmp_path / "o"))
    assert "row 11, column 'j2': 'oops' is not a number" in line
    data = read_dataset(tmp_path / "d.csv", 6)
    lines = (tmp_path / "d.csv").read_text().splitlines()
    lines.insert(3, "   ")
    lines[0] = lines[0].replace("distance", "distance ")
    (tmp_path / "spaced.csv").write_text("\n".join(lines) + "\n")
    spaced = read_dataset(tmp_path / "spaced.csv", 6)
    np.testing.assert_array_equal(spaced.distance, data.distance)
    assert list(spaced.rows[:4]) == [2, 3, 5, 6]  # row 4 was blank
