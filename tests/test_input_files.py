"""Input files as real users get them wrong (issue 10): every named column must be found, headers
and sheets must be unambiguous, CSV quirks, and robot files whose numbers or units are off.

Each test is one row of the issue's lists; the CLI checks assert exit status 2 and one line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from helpers import TWO_JOINT_YAML
from robcal.cli import app
from robcal.errors import DataError, RobotFileError
from robcal.io import ColumnMap, builtin_names, load_robot, parse_robot, read_dataset
from robcal.io.dataset import load_column_map, read_targets, write_dataset
from robcal.robot import Robot
from robcal.simulation import random_errors, simulate_stations

runner = CliRunner()
HEADER = "j1,j2,j3,j4,j5,j6"
POSE = "10,-15,20,-25,30,-35"


def _csv(tmp_path: Path, header: str, rows: list[str], name: str = "d.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def _campaign(er20: Robot, path: Path, n: int = 40, stations: int = 1, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    sim = simulate_stations(er20, random_errors(er20, rng), n, rng, n_stations=stations)
    labels = [sim.labels[k] for k in sim.station] if stations > 1 else None
    return write_dataset(path, sim.q, sim.measured, labels)


def _one_line_error(args: list[str]) -> str:
    """Run the CLI; assert exit 2 and a single ``robcal: error:`` line; return that line."""
    res = runner.invoke(app, args)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert len(lines) == 1 and lines[0].startswith("robcal: error: "), res.output
    return lines[0]


def _calibrate(path: Path, *extra: str) -> str:
    return _one_line_error(["calibrate", "--robot", "er20_c10", "--data", str(path),
                            "--out", str(path.parent / "out"), *extra])  # fmt: skip


# --- every option that names a column must find it ---------------------------------------------
def test_station_option_that_names_no_column_is_an_error(tmp_path: Path, er20: Robot) -> None:
    """``--station Station`` on a file whose column is ``station``: was silently ignored (two
    stations fitted as one anchor)."""
    path = _campaign(er20, tmp_path / "two.csv", stations=2)
    line = _calibrate(path, "--station", "Station")
    assert "missing column(s) Station" in line and "did you mean 'station'?" in line
    assert "j1, j2, j3, j4, j5, j6, distance, station" in line  # the file's columns
    with pytest.raises(DataError, match="missing column"):
        read_dataset(path, 6, ColumnMap(station="Station"))


def test_station_named_by_a_column_map_must_exist(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance", [f"{POSE},100"])
    cmap = tmp_path / "map.yaml"
    cmap.write_text("columns: {station: sensor}\n")
    line = _calibrate(path, "--config", str(cmap))
    assert "missing column(s) sensor" in line
    # named explicitly, even as the default name, it must be there
    cmap.write_text("columns: {station: station}\n")
    assert "missing column(s) station" in _calibrate(path, "--config", str(cmap))
    assert "missing column(s) station" in _calibrate(path, "--station", "station")
    # not named: the default station column stays optional
    assert read_dataset(path, 6).station_labels == ("",)


def test_default_station_differing_in_case_is_not_ignored(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,Station", [f"{POSE},100,A", f"{POSE},200,B"])
    with pytest.raises(DataError, match=r"no column 'station', but 'Station' looks like one; "
                                        r"name it with --station 'Station'"):  # fmt: skip
        read_dataset(path, 6)
    data = read_dataset(path, 6, ColumnMap(station="Station"))
    assert data.station_labels == ("A", "B")


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--distance", "Distance", "missing column(s) Distance; the file has j1"),
        ("--joints", "A1,A2,A3,A4,A5,A6", "missing column(s) A1, A2, A3, A4, A5, A6"),
        ("--tcp", "TCP_X,tcp_y,tcp_z", "missing column(s) TCP_X"),
        ("--position", "px,py,pz", "missing column(s) px, py, pz"),
    ],
)
def test_every_column_option_must_find_its_column(
    tmp_path: Path, option: str, value: str, message: str
) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,tcp_x,tcp_y,tcp_z", [f"{POSE},100,1,2,3"])
    line = _calibrate(path, option, value)
    assert message in line
    if option == "--tcp":
        assert "did you mean 'tcp_x'?" in line


def test_column_map_entries_must_find_their_columns(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},wire", [f"{POSE},100"])
    cmap = tmp_path / "map.yaml"
    cmap.write_text("columns: {distance: Wire}\n")
    assert "missing column(s) Wire; the file has" in _calibrate(path, "--config", str(cmap))
    assert "did you mean 'wire'?" in _calibrate(path, "--config", str(cmap))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("column: {distance: wire}\n", "field 'column' is unknown; did you mean 'columns'?"),
        ("columns: {distanse: wire}\n", "did you mean 'columns.distance'?"),
        ("units: {joint: rad}\n", "field 'units.joint' is unknown; did you mean 'units.joints'?"),
        ("units: rad\n", "field 'units' must be a mapping of joints, length"),
    ],
)
def test_column_map_typos_are_not_silently_defaults(
    tmp_path: Path, text: str, message: str
) -> None:
    """``units: {joint: rad}`` would otherwise read the joints as degrees."""
    path = tmp_path / "map.yaml"
    path.write_text(text)
    with pytest.raises(DataError, match=re.escape(message)):
        load_column_map(path)


def test_missing_joint_column_is_named(tmp_path: Path) -> None:
    """j1, j2, j3, j5, j6: was "found 3 joint columns (j1, j2, j3)"."""
    path = _csv(tmp_path, "j1,j2,j3,j5,j6,distance", ["1,2,3,5,6,100"])
    line = _calibrate(path)
    assert "no column for joint 4 (looked for j4, q4, joint_4, joint4, a4" in line
    assert "found j1, j2, j3, j5, j6" in line
    five = _csv(tmp_path, "j1,j2,j3,j4,j5,distance", ["1,2,3,4,5,100"], name="five.csv")
    with pytest.raises(DataError, match=r"found 5 joint columns \(j1, j2, j3, j4, j5\) but the "
                                        r"robot has 6 joints; no column for joint 6"):  # fmt: skip
        read_dataset(five, 6)


def test_missing_joint_column_of_a_targets_file_is_named(tmp_path: Path) -> None:
    """Positions plus j2..j6: the joints are neither dropped nor miscounted."""
    path = _csv(tmp_path, "x,y,z,j2,j3,j4,j5,j6", ["1,2,3,2,3,4,5,6"], name="t.csv")
    with pytest.raises(DataError, match=r"no column for joint 1 \(looked for j1, q1"):
        read_targets(path, 6)


def test_two_joint_naming_conventions_are_ambiguous(tmp_path: Path) -> None:
    q = ",".join(f"q{k}" for k in range(1, 7))
    path = _csv(tmp_path, f"{HEADER},{q},distance", [f"{POSE},{POSE},100"])
    line = _calibrate(path)
    assert "joint columns of two naming conventions: (j1, j2, j3, j4, j5, j6) and " in line
    assert "(q1, q2, q3, q4, q5, q6)" in line and "--joints" in line
    # naming them settles it
    data = read_dataset(path, 6, ColumnMap(joints=tuple(q.split(","))))
    np.testing.assert_allclose(np.degrees(data.q[0]), [10, -15, 20, -25, 30, -35])
    both = _csv(tmp_path, "j1,J1,j2,j3,j4,j5,j6,distance", [f"1,{POSE},100"], name="jj.csv")
    with pytest.raises(DataError, match="columns 'j1' and 'J1' both name joint 1"):
        read_dataset(both, 6)


@pytest.mark.parametrize("suffix", [".csv", ".xlsx"])
def test_duplicated_header_is_named(tmp_path: Path, suffix: str) -> None:
    """Two ``distance`` columns: pandas renames the second ``distance.1`` and the first was used
    silently."""
    frame = pd.DataFrame([[10, -15, 20, -25, 30, -35, 100.0, 101.0]])
    frame.columns = [*HEADER.split(","), "distance", "distance"]
    path = tmp_path / f"dup{suffix}"
    if suffix == ".csv":
        frame.to_csv(path, index=False)
    else:
        frame.to_excel(path, index=False)
    line = _calibrate(path)
    assert "column 'distance' appears 2 times in the header (row 1, columns G, H)" in line
    # a genuine 'distance.1' is no duplicate
    ok = _csv(tmp_path, f"{HEADER},distance,distance.1", [f"{POSE},100,101"], name="ok.csv")
    assert read_dataset(ok, 6).ignored == ("distance.1",)


# --- CSV quirks ------------------------------------------------------------------------------
def test_utf8_bom_csv_reads(tmp_path: Path, er20: Robot) -> None:
    """Excel's "CSV UTF-8" starts with a byte order mark: was "missing column(s) j1"."""
    plain = _campaign(er20, tmp_path / "plain.csv")
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    data, ref = read_dataset(bom, 6), read_dataset(plain, 6)
    assert data.columns.joints == ("j1", "j2", "j3", "j4", "j5", "j6")
    np.testing.assert_array_equal(data.q, ref.q)
    np.testing.assert_array_equal(data.distance, ref.distance)


@pytest.mark.parametrize("content", [b"", b"\n", b"  \n\t\n", b"\xef\xbb\xbf"])
def test_empty_csv_says_it_is_empty(tmp_path: Path, content: bytes) -> None:
    """Was pandas' "Could not determine delimiter"."""
    path = tmp_path / "empty.csv"
    path.write_bytes(content)
    line = _calibrate(path)
    assert line.endswith("empty.csv: the file is empty") and "delimiter" not in line


def test_header_only_csv_says_it_has_no_data_rows(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance", [], name="head.csv")
    assert "head.csv: the table has no rows: a header (row 1) and no data rows" in _calibrate(path)


def test_csv_that_is_not_utf8_says_so(tmp_path: Path) -> None:
    path = tmp_path / "latin.csv"
    path.write_bytes(f"{HEADER},distance,Bemerkung\n{POSE},100,Gr\xfcn\n".encode("latin-1"))
    assert 'latin.csv row 2: not UTF-8 text; save the file as "CSV UTF-8"' in _calibrate(path)


# --- spreadsheets ------------------------------------------------------------------------------
def _two_sheets(er20: Robot, path: Path, extra: pd.DataFrame | None = None) -> Path:
    a = pd.read_csv(_campaign(er20, path.with_name("a.csv"), n=30, seed=1))
    b = pd.read_csv(_campaign(er20, path.with_name("b.csv"), n=20, seed=2))
    with pd.ExcelWriter(path, engine="openpyxl") as writer:
        a.to_excel(writer, sheet_name="Monday", index=False)
        b.to_excel(writer, sheet_name="Tuesday", index=False)
        pd.DataFrame().to_excel(writer, sheet_name="Blank", index=False)
    return path


def test_xlsx_with_two_sheets_of_data_is_an_error(tmp_path: Path, er20: Robot) -> None:
    """Was: the first sheet read (100 of 200 poses), no word about the other."""
    path = _two_sheets(er20, tmp_path / "book.xlsx")
    line = _calibrate(path)
    assert "2 sheets hold data ('Monday', 'Tuesday')" in line and "--sheet NAME" in line
    unknown = _calibrate(path, "--sheet", "monday")
    assert "no sheet 'monday'; the workbook has sheets 'Monday', 'Tuesday', 'Blank'" in unknown
    assert "did you mean 'Monday'?" in unknown


def test_sheet_picks_one(tmp_path: Path, er20: Robot) -> None:
    path = _two_sheets(er20, tmp_path / "book.xlsx")
    assert read_dataset(path, 6, ColumnMap(sheet="Monday")).n_poses == 30
    assert read_dataset(path, 6, ColumnMap(sheet="Tuesday")).n_poses == 20
    cmap = tmp_path / "map.yaml"
    cmap.write_text("sheet: Tuesday\n")
    assert load_column_map(cmap).sheet == "Tuesday"
    assert read_dataset(path, 6, load_column_map(cmap)).n_poses == 20
    empty = _calibrate(path, "--sheet", "Blank")
    assert "sheet 'Blank' is empty" in empty


def test_one_sheet_of_data_needs_no_sheet_option(tmp_path: Path, er20: Robot) -> None:
    path = _campaign(er20, tmp_path / "one.xlsx", n=25)
    assert read_dataset(path, 6).n_poses == 25


def test_sheet_of_a_csv_is_an_error(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance", [f"{POSE},100"])
    assert "a csv file has no sheets; --sheet is for .xlsx files" in _calibrate(
        path, "--sheet", "Monday"
    )


# --- robot files: numbers and plausible values --------------------------------------------------
GOOD = TWO_JOINT_YAML + "tool: {x: 0, y: 0, z: 50}\n"


def _robot_error(tmp_path: Path, text: str) -> str:
    with pytest.raises(RobotFileError) as info:
        parse_robot(text, "two.yaml")
    path = tmp_path / "two.yaml"
    path.write_text(text)
    line = _one_line_error(["identifiability", "--robot", str(path)])
    assert str(info.value).split(": ", 1)[1] in line
    return str(info.value)


@pytest.mark.parametrize("text", ["1e2", "1.0e+2", "1E2", "'100'", "' 1e2 '", "100"])
def test_numbers_in_every_float_form_read(text: str) -> None:
    """YAML 1.1 reads ``1e2`` as text; ``1.0e+2`` as a number: both are the number 100."""
    robot = parse_robot(GOOD.replace("a: [0, 100]", f"a: [0, {text}]"), "two.yaml")
    assert robot.a[1] == 100.0


def test_leading_dot_numbers_read() -> None:
    robot = parse_robot(GOOD.replace("d: [300, 0]", "d: [300, -.5]"), "two.yaml")
    assert robot.d[1] == -0.5
    robot = parse_robot(GOOD.replace("z: 50", "z: .5e2"), "two.yaml")
    assert robot.tool[2] == 50.0


@pytest.mark.parametrize("text", ["1e9", "1.0e+9"])
def test_huge_numbers_read_as_numbers_and_are_refused(tmp_path: Path, text: str) -> None:
    """``d: 1e9`` was refused as text while ``1.0e+9`` was accepted silently."""
    message = _robot_error(tmp_path, GOOD.replace("d: [300, 0]", f"d: [{text}, 0]"))
    assert "field 'mdh.d[0]' is 1e+09 mm, beyond 20 m: implausible for a robot" in message
    assert "must be a number" not in message


def test_text_is_still_not_a_number(tmp_path: Path) -> None:
    message = _robot_error(tmp_path, GOOD.replace("a: [0, 100]", "a: [0, 1e9x]"))
    assert message == "two.yaml: field 'mdh.a[1]' must be a number, got '1e9x'"
    message = _robot_error(tmp_path, GOOD.replace("z: 50", "z: 'fifty'"))
    assert message == "two.yaml: field 'tool.z' must be a number, got 'fifty'"


@pytest.mark.parametrize("field", ["base: {x: 25000}", "tool: {y: -2.5e4}"])
def test_base_and_tool_lengths_are_range_checked(tmp_path: Path, field: str) -> None:
    text = GOOD.replace("tool: {x: 0, y: 0, z: 50}", field)
    name = field.split(":")[0] + "." + field.split("{")[1].split(":")[0]
    assert f"field '{name}' is" in _robot_error(tmp_path, text)


def test_metres_declared_but_millimetres_written(tmp_path: Path) -> None:
    """``units: {length: m}`` holding mm: was a 504 m base, accepted."""
    text = load_robot_text("er20_c10").replace("length: mm", "length: m")
    message = _robot_error(tmp_path, text)
    assert message.endswith(
        "field 'mdh.a[1]' is 166.605 m (166605 mm), beyond 20 m: "
        "implausible for a robot; check units.length (the file says m)"
    )
    only_d = GOOD.replace("length: mm", "length: m").replace("a: [0, 100]", "a: [0, 0.1]")
    only_d = only_d.replace("d: [300, 0]", "d: [504, 0]")
    assert "field 'mdh.d[0]' is 504 m (504000 mm), beyond 20 m" in _robot_error(tmp_path, only_d)


def test_reach_outside_a_robots_range(tmp_path: Path) -> None:
    """Millimetres declared, metres written: every length below 20 m, but the reach is 0.45 mm."""
    small = (GOOD.replace("a: [0, 100]", "a: [0, 0.1]").replace("d: [300, 0]", "d: [0.3, 0]")
             .replace("z: 50", "z: 0.05"))  # fmt: skip
    message = _robot_error(tmp_path, small)
    assert message.endswith("reach 0.45 mm is implausible for a robot; check units.length "
                            "(the file says mm; a robot reaches 20 mm to 50 m)")  # fmt: skip
    large = GOOD.replace("a: [0, 100]", "a: [19000, 19000]").replace("d: [300, 0]", "d: [0, 19e3]")
    assert "reach 5.705e+04 mm is implausible" in _robot_error(tmp_path, large)


def test_radians_declared_but_degrees_written(tmp_path: Path) -> None:
    """``angle: rad`` holding degrees: was accepted, 110 -> 0.077 mm "after"."""
    message = _robot_error(tmp_path, GOOD.replace("angle: deg", "angle: rad"))
    assert message == ("two.yaml: field 'mdh.alpha[1]' is 90 rad, beyond 2 pi rad: it looks "
                       "like degrees; the file says units.angle: rad")  # fmt: skip
    text = load_robot_text("ur5").replace("angle: deg", "angle: rad")
    assert "looks like degrees; the file says units.angle: rad" in _robot_error(tmp_path, text)


def test_joint_limits_in_degrees_in_a_radian_file(tmp_path: Path) -> None:
    text = (GOOD.replace("angle: deg", "angle: rad").replace("[0, 90]\n", "[0, 1.5708]\n")
            .replace("[0, -90]", "[0, -1.5708]"))  # fmt: skip
    message = _robot_error(tmp_path, text)
    assert "field 'limits.min[0]' is -90 rad, beyond 4 pi rad: it looks like degrees" in message
    big = GOOD.replace("max: [90, 90]", "max: [90, 1000]")
    assert "field 'limits.max[1]' is 1000 deg, beyond 720 deg" in _robot_error(tmp_path, big)


def test_mdh_angles_beyond_a_turn(tmp_path: Path) -> None:
    message = _robot_error(tmp_path, GOOD.replace("theta: [0, -90]", "theta: [0, -400]"))
    assert "field 'mdh.theta[1]' is -400 deg, beyond 360 deg: implausible" in message
    beta = GOOD.replace("  d: [300, 0]", "  d: [300, 0]\n  beta: [0, 7]")
    assert parse_robot(beta, "two.yaml").beta[1] == pytest.approx(np.radians(7))


def load_robot_text(name: str) -> str:
    from importlib import resources

    return (resources.files("robcal") / "robots" / f"{name}.yaml").read_text(encoding="utf-8")


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_robots_still_load(name: str) -> None:
    robot = load_robot(name)
    assert robot.n_joints == 6
    reach = np.abs(robot.a).sum() + np.abs(robot.d).sum() + np.linalg.norm(robot.tool)
    assert 20.0 < reach < 50_000.0
