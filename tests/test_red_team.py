"""The mistakes of issue 24's red-team table, each named in one line (or handled as a user would
expect): a European CSV, robot-file typos and radian limits, a relative draw-wire, a mimic joint,
a mirrored tracker frame, reversed joint columns, a robot that never moved, title rows, a date
column, targets in metres, bags robcal cannot read, and robcal's own truth columns.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.checks import check_dataset
from robcal.cli import app
from robcal.errors import DataError, RobotFileError
from robcal.io import load_robot, read_dataset
from robcal.io.dataset import ColumnMap, read_targets
from robcal.io.robot_file import parse_robot, robot_to_yaml
from robcal.io.urdf import robot_to_urdf
from robcal.kinematics import tool_points
from robcal.sanity import check_handedness, check_joint_order

runner = CliRunner()
JOINTS = [f"j{k}" for k in range(1, 7)]


def _one_line_error(code: int, output: str) -> str:
    assert code == 2, output
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robcal: error: "), output
    assert "Traceback" not in output
    return lines[0]


def _simulate(folder: Path, *extra: str) -> pd.DataFrame:
    res = runner.invoke(app, ["simulate", "--poses", "60", "--out", str(folder), *extra])
    assert res.exit_code == 0, res.output
    return pd.read_csv(folder / "data.csv")


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim")
    _simulate(folder)
    return folder


@pytest.fixture(scope="module")
def table(sim: Path) -> pd.DataFrame:
    return pd.read_csv(sim / "data.csv")


def _calibrate(path: Path, out: Path, *extra: str) -> tuple[int, str]:
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(path), "--out",
                              str(out), "--no-curve", *extra])  # fmt: skip
    return res.exit_code, res.output


# --- a European CSV ----------------------------------------------------------------------------


def test_a_semicolon_csv_with_decimal_commas_is_read(table: pd.DataFrame, tmp_path: Path) -> None:
    euro = tmp_path / "euro.csv"
    euro.write_text(table.to_csv(sep=";", decimal=",", index=False))
    plain = tmp_path / "plain.csv"
    table.to_csv(plain, index=False)
    a, b = read_dataset(euro, 6), read_dataset(plain, 6)
    assert a.columns.decimal == ","
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.distance, b.distance)
    # a decimal point anywhere in the numbers: not decimal commas, read as written
    mixed = table.to_csv(sep=";", decimal=",", index=False).replace("2,", "2.", 1)
    (tmp_path / "mixed.csv").write_text(mixed)
    with pytest.raises(DataError, match="is not a number"):
        read_dataset(tmp_path / "mixed.csv", 6)


def test_decimal_commas_elsewhere_name_the_option(table: pd.DataFrame, tmp_path: Path) -> None:
    text = table.to_csv(index=False, quoting=1).replace(".", ",")  # quoted "44,79" cells
    (tmp_path / "c.csv").write_text(text)
    with pytest.raises(DataError) as err:
        read_dataset(tmp_path / "c.csv", 6)
    assert "is not a number" in str(err.value) and "add --decimal ," in str(err.value)
    assert read_dataset(tmp_path / "c.csv", 6, ColumnMap(decimal=",")).n_poses == 60


# --- robot files ------------------------------------------------------------------------------


def _robot_text(**changes: object) -> str:
    import yaml

    doc = yaml.safe_load(robot_to_yaml(load_robot("er20_c10")))
    for key, value in changes.items():
        if value is None:
            doc.pop(key)
        else:
            doc[key] = value
    return yaml.safe_dump(doc, sort_keys=False)


@pytest.mark.parametrize(
    ("changes", "field", "meant"),
    [
        ({"tool": {"Z": 150}}, "tool.Z", "tool.z"),
        ({"tolerances": {"a": 1.0}}, "tolerances", "tolerance"),
        ({"limts": {"min": [0] * 6, "max": [1] * 6}}, "limts", "limits"),
        (
            {
                "mdh": {
                    "alpha": [0] * 6,
                    "a": [100] * 6,
                    "theta": [0] * 6,
                    "d": [100] * 6,
                    "bet": [0] * 6,
                }
            },
            "mdh.bet",
            "mdh.beta",
        ),
    ],
)
def test_unknown_robot_keys_are_refused_with_a_suggestion(
    changes: dict[str, object], field: str, meant: str, tmp_path: Path
) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text(_robot_text(**changes))
    res = runner.invoke(app, ["identifiability", "--robot", str(path), "--poses", "20"])
    line = _one_line_error(res.exit_code, res.output)
    assert f"field '{field}' is unknown; did you mean '{meant}'?" in line


def test_limits_in_radians_are_blamed_on_the_robot_file(tmp_path: Path) -> None:
    lim = {"min": [-0.5236, -0.8727, -0.7854, -1.7453, -1.5708, -6.2832],
           "max": [1.5708, 0.8727, 1.5708, 1.7453, 1.5708, 6.2832]}  # fmt: skip
    path = tmp_path / "robot.yaml"
    path.write_text(_robot_text(limits=lim))
    res = runner.invoke(app, ["identifiability", "--robot", str(path), "--poses", "20"])
    line = _one_line_error(res.exit_code, res.output)
    assert str(path) in line and "look like radians" in line and "units.angle: deg" in line
    # one limit beyond +-2 pi: the others are small angles in degrees, accepted
    lim["max"][5] = 6.4
    assert parse_robot(_robot_text(limits=lim), "r").n_joints == 6


# --- a relative draw-wire -----------------------------------------------------------------


@pytest.mark.slow
def test_negative_readings_need_an_identified_offset(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.copy()
    t["distance"] -= 2000.0  # zeroed near the middle of the campaign: some readings negative
    assert (t["distance"] < 0).any() and (t["distance"] > 0).any()
    path = tmp_path / "relative.csv"
    t.to_csv(path, index=False)
    robot = load_robot("er20_c10")
    data = read_dataset(path, 6)
    with pytest.raises(DataError, match="add --extras offset"):
        check_dataset(data, robot)
    check_dataset(data, robot, relative=True)
    code, out = _calibrate(path, tmp_path / "refused")
    assert "a distance must be greater than 0" in _one_line_error(code, out)
    code, out = _calibrate(path, tmp_path / "ok", "--extras", "offset")
    assert code == 0, out
    result = json.loads((tmp_path / "ok" / "result.json").read_text())
    text = json.dumps(result)
    assert "sensor.offset" in text


# --- a mimic joint ----------------------------------------------------------------------------


def test_a_mimic_joint_in_the_chain_is_refused(tmp_path: Path) -> None:
    urdf = robot_to_urdf(load_robot("er20_c10"))
    names = re.findall(r'<joint name="([^"]+)" type="revolute"', urdf)
    follower, leader = names[4], names[3]
    mimic = f'<mimic joint="{leader}" multiplier="-1" offset="0"/>'
    at = urdf.index(f'<joint name="{follower}" type="revolute">')
    end = urdf.index("</joint>", at)
    path = tmp_path / "mimic.urdf"
    path.write_text(urdf[:end] + mimic + urdf[end:])
    with pytest.raises(RobotFileError, match=f"mimics joint '{leader}'"):
        load_robot(path)
    res = runner.invoke(app, ["identifiability", "--robot", str(path), "--poses", "20"])
    line = _one_line_error(res.exit_code, res.output)
    assert f"joint '{follower}' of the chain mimics" in line and "multiplier -1" in line
    # without the mimic element the same file loads
    (tmp_path / "plain.urdf").write_text(urdf)
    assert load_robot(tmp_path / "plain.urdf").n_joints == 6


# --- tracker frame and joint order -----------------------------------------------------------


def _positions(table: pd.DataFrame, flip: bool) -> pd.DataFrame:
    robot = load_robot("er20_c10")
    p = tool_points(robot, np.radians(table[JOINTS].to_numpy()))
    if flip:
        p = p * np.array([1.0, -1.0, 1.0])
    p = p + np.array([1500.0, -300.0, 200.0])
    p += np.random.default_rng(1).normal(0.0, 0.02, p.shape)
    out = table[JOINTS].copy()
    out[["x", "y", "z"]] = p
    return out


def test_a_mirrored_tracker_frame_is_named(table: pd.DataFrame, tmp_path: Path) -> None:
    robot = load_robot("er20_c10")
    cmap = ColumnMap(position=("x", "y", "z"))
    _positions(table, flip=False).to_csv(tmp_path / "right.csv", index=False)
    check_handedness(read_dataset(tmp_path / "right.csv", 6, cmap), robot)  # a proper frame
    _positions(table, flip=True).to_csv(tmp_path / "mirror.csv", index=False)
    code, out = _calibrate(tmp_path / "mirror.csv", tmp_path / "o", "--position", "x,y,z")
    line = _one_line_error(code, out)
    assert "mirror image" in line and "left-handed" in line


def test_reversed_joint_columns_are_named(tmp_path: Path) -> None:
    t = _simulate(tmp_path / "ur5", "--robot", "ur5")
    robot = load_robot("ur5")
    check_joint_order(read_dataset(tmp_path / "ur5" / "data.csv", 6), robot)  # as written: fine
    back = t.rename(columns={f"j{k}": f"j{7 - k}" for k in range(1, 7)})
    back[[*JOINTS, "distance"]].to_csv(tmp_path / "back.csv", index=False)
    res = runner.invoke(app, ["calibrate", "--robot", "ur5", "--data", str(tmp_path / "back.csv"),
                              "--out", str(tmp_path / "o"), "--no-curve"])  # fmt: skip
    line = _one_line_error(res.exit_code, res.output)
    assert "the joint columns look reversed" in line and "--joints j6,j5,j4,j3,j2,j1" in line


def test_every_pose_identical(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.drop(columns=["true_distance"])
    for c in JOINTS:
        t[c] = t[c].iloc[0]
    t.to_csv(tmp_path / "same.csv", index=False)
    code, out = _calibrate(tmp_path / "same.csv", tmp_path / "o")
    assert "all 60 poses are identical" in _one_line_error(code, out)


# --- title rows, dtypes -------------------------------------------------------------------------


def _same_poses(table: pd.DataFrame) -> pd.DataFrame:
    t = table.drop(columns=["true_distance"])
    for c in JOINTS:
        t[c] = t[c].iloc[0]
    return t


def test_title_rows_above_the_header(table: pd.DataFrame, tmp_path: Path) -> None:
    csv = tmp_path / "title.csv"
    csv.write_text("Calibration run 12\nDate: 2026-05-01\n\n" + table.to_csv(index=False))
    xlsx = tmp_path / "title.xlsx"
    with pd.ExcelWriter(xlsx) as w:
        pd.DataFrame([["Calibration run 12"], ["operator: A"]]).to_excel(
            w, index=False, header=False)  # fmt: skip
        table.to_excel(w, index=False, startrow=3)
    for path in (csv, xlsx):
        with pytest.raises(DataError) as err:
            read_dataset(path, 6)
        assert "row 1 ('Calibration run 12') is not a header, row 4 is" in str(err.value)
        assert "add --header-row 4" in str(err.value)
        data = read_dataset(path, 6, ColumnMap(header_row=4))
        assert data.n_poses == 60 and list(data.rows[:2]) == [5, 6]
        np.testing.assert_allclose(data.distance, table["distance"])
    # through the CLI: read from row 4 on, so the next check (every pose identical) is reached
    same = tmp_path / "same.csv"
    same.write_text("Calibration run 12\n\n\n" + _same_poses(table).to_csv(index=False))
    code, out = _calibrate(same, tmp_path / "o", "--header-row", "4")
    assert "all 60 poses are identical" in _one_line_error(code, out)


def test_a_date_column_names_its_dtype(table: pd.DataFrame, tmp_path: Path) -> None:
    t = table.copy()
    t["j2"] = pd.to_datetime(t["j2"] * 1e9)
    t.to_parquet(tmp_path / "d.parquet")
    code, out = _calibrate(tmp_path / "d.parquet", tmp_path / "o")
    line = _one_line_error(code, out)
    assert "column 'j2': holds dates and times (dtype datetime64[ns]), not numbers" in line


# --- compensate targets in metres ---------------------------------------------------------------


def test_compensate_targets_in_metres(sim: Path, table: pd.DataFrame, tmp_path: Path) -> None:
    robot = load_robot("er20_c10")
    points = tool_points(robot, np.radians(table[JOINTS].to_numpy()[:5]))
    targets = tmp_path / "t.csv"
    pd.DataFrame(points / 1000.0, columns=["x", "y", "z"]).to_csv(targets, index=False)
    args = ["compensate", "--model", str(sim / "true_robot.yaml"), "--nominal", "er20_c10",
            "--targets", str(targets)]  # fmt: skip
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "a.csv")])
    line = _one_line_error(res.exit_code, res.output)
    assert "look like metres; add --length-unit m" in line
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "b.csv"), "--length-unit", "m"])
    # read as metres the targets are reachable: none refused as out of reach (a target near a
    # singular configuration or a limit may still be, exit 1)
    assert res.exit_code in (0, 1) and "5 tool positions:" in res.output, res.output
    assert "out of reach" not in res.output and (tmp_path / "b.csv").exists()
    np.testing.assert_allclose(read_targets(targets, 6, length_unit="m").positions, points)


# --- bags -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "content", "says"),
    [
        ("old.bag", b"#ROSBAG V2.0\nE\x00\x00\x00", "is a ROS 1 bag; robcal reads ROS 2 bags"),
        ("empty", None, "is an empty folder"),
        ("noise.db3", bytes(range(256)) * 8, "is not a bag"),
        ("notes.mcap", b"hello\n", "is not a bag"),
    ],
)
def test_bags_robcal_cannot_read(name: str, content: bytes | None, says: str,
                                 tmp_path: Path) -> None:  # fmt: skip
    pytest.importorskip("rosbags")
    path = tmp_path / name
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    res = runner.invoke(app, ["import-bag", str(path), "--joints", "/joint_states", "--measure",
                              "/wire", "--out", str(tmp_path / "o.csv")])  # fmt: skip
    line = _one_line_error(res.exit_code, res.output)
    assert says in line
    assert not (tmp_path / "o.csv").exists()


# --- robcal's own files -------------------------------------------------------------------------


def test_simulated_truth_columns_are_not_unused(sim: Path, table: pd.DataFrame,
                                                tmp_path: Path) -> None:  # fmt: skip
    data = read_dataset(sim / "data.csv", 6)
    assert data.ignored == () and "true_distance" in data.others
    t = table.copy()
    t["operator"] = "A"
    t.to_csv(tmp_path / "more.csv", index=False)
    assert read_dataset(tmp_path / "more.csv", 6).ignored == ("operator",)


def test_an_error_naming_a_colon_code_prints_it_as_typed(tmp_path: Path) -> None:
    """rich turns ``:x:`` into an emoji unless told not to: ``--extras harmonics:x`` must be
    echoed as the user typed it."""
    res = CliRunner().invoke(app, ["calibrate", "--robot", "er20_c10", "--data",
                                   str(tmp_path / "none.csv"), "--extras", "harmonics:x",
                                   "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2
    assert "--extras harmonics:x:" in res.output and "\u274c" not in res.output
