"""A plan's poses file: read without readings, and simulated at exactly those poses."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.errors import DataError, InputError
from robcal.io import load_robot
from robcal.io.dataset import read_plan_anchors, read_poses
from robcal.kinematics import tool_points
from robcal.robot import Robot
from robcal.simulation import (
    SEED_ERRORS,
    NoiseModel,
    random_errors,
    simulate_at_poses,
    simulate_stations,
    station_anchors,
)

runner = CliRunner()

#: Planned poses (deg), as a planner would write them; rows alternate over stations B, A, B, A, C.
Q_DEG = np.array([
    [10.0, -20.0, 5.0, 0.0, 30.0, 0.0],
    [20.5, -10.25, 0.0, 10.0, 40.0, 5.0],
    [-5.0, 0.0, 10.125, -10.0, 20.0, 90.0],
    [35.123456, 12.654321, -30.5, 45.0, -60.0, -120.75],
    [0.0, 25.0, 40.0, -80.0, 70.0, 300.0],
])  # fmt: skip
STATIONS = ["B", "A", "B", "A", "C"]
ANCHORS = {"A": [1500.0, 800.0, 300.0], "B": [1400.0, -900.0, 250.0], "C": [-200.0, 1700.0, 0.0]}


def _poses_file(path: Path, stations: list[str] | None = STATIONS, **extra: object) -> Path:
    frame = pd.DataFrame({"pose": np.arange(1, len(Q_DEG) + 1)})
    for j in range(Q_DEG.shape[1]):
        frame[f"j{j + 1}"] = Q_DEG[:, j]
    if stations is not None:
        frame["station"] = stations
    for name, values in extra.items():
        frame[name] = values
    if path.suffix == ".parquet":
        frame.to_parquet(path, index=False)
    else:
        frame.to_csv(path, index=False)
    return path


def _plan(folder: Path, anchors: dict[str, list[float]] = ANCHORS) -> Path:
    plan = folder / "plan.json"
    plan.write_text(json.dumps({"instrument": "drawwire", "anchors_mm": anchors, "poses": 5}))
    return plan


# --- read_poses ----------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_read_poses_round_trip(tmp_path: Path, suffix: str) -> None:
    path = _poses_file(tmp_path / f"poses{suffix}", x_mm=np.ones(5), y_mm=np.zeros(5))
    got = read_poses(path, 6)
    np.testing.assert_allclose(got.q, np.radians(Q_DEG), rtol=0, atol=1e-15)
    assert got.station_labels == ("A", "B", "C")
    assert [got.station_labels[k] for k in got.station] == STATIONS
    assert got.rows.tolist() == [2, 3, 4, 5, 6]
    assert got.n_poses == 5
    assert got.ignored == ("pose", "x_mm", "y_mm")
    assert got.path == str(path)


def test_read_poses_without_station_column_is_one_station(tmp_path: Path) -> None:
    got = read_poses(_poses_file(tmp_path / "poses.csv", stations=None), 6)
    assert got.station_labels == ("",) and got.station.tolist() == [0] * 5


def test_read_poses_ignores_a_distance_column(tmp_path: Path) -> None:
    # A distance column half filled in (measuring in progress): not read, not an error.
    readings = ["1200.5", "", "n/a", "wire broke", "1333"]
    path = _poses_file(tmp_path / "poses.csv", distance=readings)
    got = read_poses(path, 6)
    plain = read_poses(_poses_file(tmp_path / "plain.csv"), 6)
    np.testing.assert_array_equal(got.q, plain.q)
    np.testing.assert_array_equal(got.station, plain.station)
    assert "distance" in got.ignored


def test_read_poses_in_radians_with_a_column_map(tmp_path: Path) -> None:
    from robcal.io import ColumnMap

    path = tmp_path / "rad.csv"
    frame = pd.DataFrame({f"A{j + 1}": np.radians(Q_DEG[:, j]) for j in range(6)})
    frame["where"] = STATIONS
    frame.to_csv(path, index=False, float_format="%.17g")
    got = read_poses(path, 6, ColumnMap(joint_unit="rad", station="where"))
    np.testing.assert_allclose(got.q, np.radians(Q_DEG), rtol=0, atol=1e-15)
    assert got.station_labels == ("A", "B", "C")


def test_read_poses_missing_joint_column_names_it(tmp_path: Path) -> None:
    path = _poses_file(tmp_path / "poses.csv")
    frame = pd.read_csv(path).drop(columns=["j3"])
    frame.to_csv(path, index=False)
    with pytest.raises(DataError, match=rf"^{re.escape(str(path))}: no column for joint 3 "):
        read_poses(path, 6)
    with pytest.raises(DataError, match=r"found 6 joint columns .* but the robot has 7 joints"):
        read_poses(_poses_file(tmp_path / "six.csv"), 7)


def test_read_poses_non_number_names_row_and_column(tmp_path: Path) -> None:
    path = _poses_file(tmp_path / "poses.csv")
    lines = path.read_text().splitlines()
    cells = lines[3].split(",")  # row 4 of the file: the third pose
    cells[3] = "abc"  # column j3 (after pose, j1, j2)
    lines[3] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    where = re.escape(str(path))
    with pytest.raises(DataError, match=rf"^{where} row 4, column 'j3': 'abc' is not a number; "):
        read_poses(path, 6)
    cells[3] = ""
    lines[3] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=rf"^{where} row 4, column 'j3': missing value; expected"):
        read_poses(path, 6)


def test_read_poses_empty_file_and_header_only(tmp_path: Path) -> None:
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(DataError, match=rf"^{re.escape(str(empty))}: the file is empty$"):
        read_poses(empty, 6)
    header = tmp_path / "header.csv"
    header.write_text("j1,j2,j3,j4,j5,j6,station\n")
    with pytest.raises(DataError, match=rf"^{re.escape(str(header))}: the table has no rows"):
        read_poses(header, 6)


def test_read_poses_missing_station_label(tmp_path: Path) -> None:
    path = _poses_file(tmp_path / "poses.csv", stations=["A", "B", "", "A", "B"])
    with pytest.raises(DataError, match=r"row 4, column 'station': missing station label"):
        read_poses(path, 6)


def test_read_plan_anchors_checks_its_fields(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    assert read_plan_anchors(plan) == {k: tuple(v) for k, v in ANCHORS.items()}
    plan.write_text(json.dumps({"instrument": "drawwire"}))
    assert read_plan_anchors(plan) is None
    plan.write_text(json.dumps({"anchors_mm": {"A": [1.0, 2.0]}}))
    with pytest.raises(DataError, match=r"field 'anchors_mm.A' must be three numbers"):
        read_plan_anchors(plan)
    plan.write_text(json.dumps({"instrument": "tracker", "anchors_mm": {"A": [1, 2, 3]}}))
    with pytest.raises(DataError, match=r"field 'instrument' is 'tracker'"):
        read_plan_anchors(plan)
    plan.write_text('{"anchors_mm": {"A": [1, 2, 3], "A": [4, 5, 6]}}')
    with pytest.raises(DataError, match=r"key 'A' appears twice"):
        read_plan_anchors(plan)


# --- simulate_at_poses ---------------------------------------------------------------------


def test_simulate_at_poses_reads_what_simulate_stations_reads(er20: Robot) -> None:
    rng = np.random.default_rng(4)
    errs = random_errors(er20, rng)
    drawn = simulate_stations(er20, errs, 30, rng, n_stations=3, offsets=(0.5, 0.5, 0.5))
    again = simulate_at_poses(
        er20, errs, drawn.q, drawn.station, station_anchors(er20, 3), np.random.default_rng(0),
        noise=NoiseModel("uniform", 0.0), offsets=(0.5, 0.5, 0.5),
    )  # fmt: skip
    np.testing.assert_array_equal(again.true, drawn.true)
    np.testing.assert_array_equal(again.measured, drawn.true)
    assert again.labels == drawn.labels == ("A", "B", "C")
    assert [s.anchor for s in again.sensors] == [s.anchor for s in drawn.sensors]


def test_simulate_at_poses_refuses_a_station_without_anchor(er20: Robot) -> None:
    q = np.radians(Q_DEG)
    with pytest.raises(InputError, match=r"station indices must lie in 0..1"):
        simulate_at_poses(er20, {}, q, np.array([0, 1, 2, 0, 1]), [(1, 2, 3), (4, 5, 6)],
                          np.random.default_rng(0))  # fmt: skip


# --- robcal simulate --poses-file ----------------------------------------------------------


def test_simulate_poses_file_reads_at_exactly_those_poses(tmp_path: Path, er20: Robot) -> None:
    plan_dir = tmp_path / "plan"
    plan_dir.mkdir()
    poses = _poses_file(plan_dir / "poses.csv", x_mm=np.zeros(5))
    plan = _plan(plan_dir)
    out = tmp_path / "sim"
    noise = 0.05
    args = ["simulate", "--poses-file", str(poses), "--errors", "paper", "--noise", str(noise)]
    result = runner.invoke(app, [*args, "--seed", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"anchors from {plan}" in result.stdout
    assert "5 poses from" in result.stdout and "3 station(s)" in result.stdout

    data = pd.read_csv(out / "data.csv")
    written = data[[f"j{j}" for j in range(1, 7)]].to_numpy()
    np.testing.assert_allclose(written, Q_DEG, rtol=0, atol=1e-9)
    assert data["station"].tolist() == STATIONS

    truth = json.loads((out / "truth.json").read_text())
    assert {k: v["anchor"] for k, v in truth["stations"].items()} == ANCHORS
    assert truth["path"]["kind"] == "poses_file" and truth["path"]["poses"] == 5

    true_robot = load_robot(out / "true_robot.yaml")
    anchors = np.array([ANCHORS[s] for s in STATIONS])
    for robot in (true_robot, er20.with_errors(SEED_ERRORS)):
        expected = np.linalg.norm(tool_points(robot, np.radians(Q_DEG)) - anchors, axis=1)
        gap = np.abs(data["distance"].to_numpy() - expected)
        assert gap.max() <= noise + 1e-6
    nominal = np.linalg.norm(tool_points(er20, np.radians(Q_DEG)) - anchors, axis=1)
    assert np.abs(data["true_distance"].to_numpy() - nominal).max() > 0.1  # the errors count


def test_simulate_poses_file_one_station_with_anchor_option(tmp_path: Path) -> None:
    poses = _poses_file(tmp_path / "poses.csv", stations=None)
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(poses), "--anchor", "1200,-300,50",
                              "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "anchors from" not in res.stdout
    truth = json.loads((out / "truth.json").read_text())
    assert truth["stations"] == {"A": {"anchor": [1200.0, -300.0, 50.0], "offset": 0.0,
                                       "scale": 0.0, "quad": 0.0, "radius": 0.0,
                                       "pulley_axis": [0.0, 0.0, 1.0]}}  # fmt: skip
    assert "station" not in pd.read_csv(out / "data.csv").columns


def test_simulate_poses_file_without_plan_places_stations_by_default(
    tmp_path: Path, er20: Robot
) -> None:
    poses = _poses_file(tmp_path / "poses.csv")
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(poses), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "anchors: the default placement" in res.stdout
    truth = json.loads((out / "truth.json").read_text())
    placed = dict(zip("ABC", station_anchors(er20, 3), strict=True))
    assert {k: tuple(v["anchor"]) for k, v in truth["stations"].items()} == placed


def test_simulate_poses_file_station_unknown_to_the_plan(tmp_path: Path) -> None:
    poses = _poses_file(tmp_path / "poses.csv")
    plan = _plan(tmp_path, {"A": ANCHORS["A"], "B": ANCHORS["B"]})
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(poses), "--out", str(out)])
    assert res.exit_code == 2
    assert res.stderr == (
        f"robcal: error: {poses} row 6, column 'station': station 'C' has no anchor in {plan} "
        "(anchors_mm has A, B)\n"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--path", "trajectory"], "--poses-file sets the poses; drop --path trajectory"),
        (["--poses", "20"], "--poses-file sets the poses; drop --poses"),
        (["--anchor", "1,2,3"], "--anchor places one station, but"),
        (["--stations", "2"], "has 3 station(s); --poses-file sets the stations"),
    ],
)
def test_simulate_poses_file_refuses_options_that_contradict_it(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    poses = _poses_file(tmp_path / "poses.csv")
    out = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(poses), *extra, "--out", str(out)])
    assert res.exit_code == 2
    assert res.stderr.startswith("robcal: error: ") and message in res.stderr, res.stderr
    assert res.stderr.count("\n") == 1
    assert not out.exists()


def test_simulate_anchor_without_poses_file_is_refused(tmp_path: Path) -> None:
    res = runner.invoke(app, ["simulate", "--anchor", "1,2,3", "--out", str(tmp_path / "s")])
    assert res.exit_code == 2 and "--anchor applies to --poses-file only" in res.stderr


def test_read_poses_with_decimal_commas_and_its_messages_name_the_file(tmp_path: Path) -> None:
    """A ';' poses file with decimal commas reads as the measurement files do; the messages of
    a bad value (in the map's unit), a missing named station column and a missing label name
    the file."""
    from robcal.io import ColumnMap

    path = tmp_path / "comma.csv"
    path.write_text("j1;j2;j3;j4;j5;j6;station\n10,5;1;2;3;4;5;A\n-3,25;1;2;3;4;5;B\n")
    got = read_poses(path, 6)
    np.testing.assert_allclose(np.degrees(got.q[:, 0]), [10.5, -3.25], rtol=1e-14)
    assert got.station_labels == ("A", "B") and got.ignored == ()
    bad = tmp_path / "bad.csv"
    bad.write_text("j1,j2,j3,j4,j5,j6,station\n10,1,2,3,abc,5,A\n")
    with pytest.raises(DataError) as err:
        read_poses(bad, 6, ColumnMap(joint_unit="rad"))
    assert (
        str(err.value)
        == f"{bad} row 2, column 'j5': 'abc' is not a number; expected a number in rad"
    )
    with pytest.raises(DataError) as err:
        read_poses(bad, 6, ColumnMap(station="where"))
    assert str(err.value).startswith(f"{bad}: missing column(s) where; the file has j1, ")
    unlabelled = tmp_path / "unlabelled.csv"
    unlabelled.write_text("j1,j2,j3,j4,j5,j6,station\n10,1,2,3,4,5,\n")
    with pytest.raises(DataError) as err:
        read_poses(unlabelled, 6)
    assert str(err.value) == f"{unlabelled} row 2, column 'station': missing station label"


def test_read_plan_anchors_messages_name_the_plan(tmp_path: Path) -> None:
    plan = tmp_path / "plan.json"
    with pytest.raises(DataError) as err:
        read_plan_anchors(plan)
    assert str(err.value) == f"{plan}: cannot read the plan (No such file or directory)"
    plan.write_text('{"anchors_mm":\n {"A": [1, 2, 3],}}')
    with pytest.raises(DataError) as err:
        read_plan_anchors(plan)
    msg = str(err.value)
    assert msg.startswith(f"{plan}: not a JSON file (") and "\n" not in msg and "line 2" in msg
    plan.write_text("[1, 2]")
    with pytest.raises(DataError) as err:
        read_plan_anchors(plan)
    assert str(err.value) == f"{plan}: expected a JSON object with 'anchors_mm' and 'instrument'"
    plan.write_text(json.dumps({"instrument": "tracker"}))
    with pytest.raises(DataError) as err:
        read_plan_anchors(plan)
    assert str(err.value) == (
        f"{plan}: field 'instrument' is 'tracker'; draw-wire stations and their anchors belong "
        "to a 'drawwire' plan"
    )
    for anchors in ({}, [[1, 2, 3]]):
        plan.write_text(json.dumps({"anchors_mm": anchors}))
        with pytest.raises(DataError) as err:
            read_plan_anchors(plan)
        assert str(err.value) == (
            f"{plan}: field 'anchors_mm' must map each station label to its anchor [x, y, z] in "
            f"mm, got {anchors!r}"
        )
    plan.write_text(json.dumps({"anchors_mm": {"A": [1, True, 3]}}))
    with pytest.raises(DataError, match=r"field 'anchors_mm.A' must be three numbers"):
        read_plan_anchors(plan)  # true is no number of mm
    plan.write_text(json.dumps({"anchors_mm": {" A ": [1, 2.5, 3]}}))
    assert read_plan_anchors(plan) == {"A": (1.0, 2.5, 3.0)}
