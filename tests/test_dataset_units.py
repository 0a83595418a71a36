"""Units of every column the dataset readers convert, and row numbers in their messages."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from robcal.errors import DataError
from robcal.io import ColumnMap, read_dataset, write_dataset
from robcal.io.dataset import load_column_map, read_targets

HEADER = "j1,j2,j3,j4,j5,j6"
Q_DEG = [[10.0, -20.0, 30.0, 0.0, 45.0, 90.0], [-5.0, 15.0, -25.0, 60.0, -30.0, 180.0]]


def _csv(tmp_path: Path, header: str, rows: list[str], name: str = "d.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def _joints(i: int, scale: float = 1.0) -> str:
    return ",".join(f"{v * scale:.15g}" for v in Q_DEG[i])


@pytest.mark.parametrize(("unit", "factor"), [("mm", 1.0), ("m", 1000.0)])
def test_distance_and_tcp_columns_in_mm_or_m(tmp_path: Path, unit: str, factor: float) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,tx,ty,tz", [
        f"{_joints(0)},1.25,0.5,-0.75,2.0",
        f"{_joints(1)},0.5,1.5,0.25,-1.0",
    ])  # fmt: skip
    data = read_dataset(path, 6, ColumnMap(tcp=("tx", "ty", "tz"), length_unit=unit))
    np.testing.assert_allclose(data.distance, np.array([1.25, 0.5]) * factor, rtol=1e-15)
    assert data.tcp is not None
    np.testing.assert_allclose(
        data.tcp, np.array([[0.5, -0.75, 2.0], [1.5, 0.25, -1.0]]) * factor, rtol=1e-15
    )
    np.testing.assert_allclose(data.q, np.radians(Q_DEG), rtol=1e-15)
    assert data.kind == "distance" and data.positions is None


@pytest.mark.parametrize(("unit", "factor"), [("mm", 1.0), ("m", 1000.0)])
def test_position_columns_in_mm_or_m(tmp_path: Path, unit: str, factor: float) -> None:
    path = _csv(tmp_path, f"{HEADER},px,py,pz", [f"{_joints(0)},1.5,-2.25,0.125",
                                                  f"{_joints(1)},0.5,0.75,-3.0"])  # fmt: skip
    cmap = ColumnMap(position=("px", "py", "pz"), length_unit=unit)
    data = read_dataset(path, 6, cmap)
    assert data.kind == "position" and data.distance.size == 0
    assert data.positions is not None
    np.testing.assert_allclose(
        data.positions, np.array([[1.5, -2.25, 0.125], [0.5, 0.75, -3.0]]) * factor, rtol=1e-15
    )


def test_joints_in_radians(tmp_path: Path) -> None:
    rad = np.pi / 180.0
    path = _csv(
        tmp_path, f"{HEADER},distance", [f"{_joints(0, rad)},100", f"{_joints(1, rad)},200"]
    )
    data = read_dataset(path, 6, ColumnMap(joint_unit="rad"))
    np.testing.assert_allclose(data.q, np.radians(Q_DEG), rtol=1e-14)


def test_column_map_file_units(tmp_path: Path) -> None:
    cmap_file = tmp_path / "map.yaml"
    cmap_file.write_text(
        "columns:\n  distance: wire\n  tcp: [X, Y, Z]\n  position: [PX, PY, PZ]\n"
        "units: {joints: rad, length: m}\n"
    )
    cmap = load_column_map(cmap_file)
    assert (cmap.joint_unit, cmap.length_unit) == ("rad", "m")
    assert cmap.tcp == ("X", "Y", "Z") and cmap.position == ("PX", "PY", "PZ")
    assert cmap.distance == "wire"


def test_decimal_commas_in_metres(tmp_path: Path) -> None:
    rows = [";".join(f"{v:g}" for v in Q_DEG[i]) + f";{d}" for i, d in ((0, "1,5"), (1, "0,25"))]
    path = _csv(tmp_path, HEADER.replace(",", ";") + ";distance", rows)
    data = read_dataset(path, 6, ColumnMap(decimal=",", length_unit="m"))
    np.testing.assert_allclose(data.distance, [1500.0, 250.0], rtol=1e-15)


def test_missing_station_label_names_its_row(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,station", [
        f"{_joints(0)},100,A", f"{_joints(1)},200,B", f"{_joints(0)},300,", f"{_joints(1)},400,B",
    ])  # fmt: skip
    with pytest.raises(DataError, match=r"d.csv row 4, column 'station': missing station label"):
        read_dataset(path, 6)


def test_station_labels_sort_naturally(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,station", [
        f"{_joints(0)},100,S10", f"{_joints(1)},200,S2", f"{_joints(0)},300,S1",
    ])  # fmt: skip
    data = read_dataset(path, 6)
    assert data.station_labels == ("S1", "S2", "S10")
    np.testing.assert_array_equal(data.station, [2, 1, 0])
    np.testing.assert_array_equal(data.rows, [2, 3, 4])
    sub = data.select(np.array([2, 0]))
    np.testing.assert_array_equal(sub.rows, [4, 2])
    np.testing.assert_array_equal(sub.distance, [300.0, 100.0])
    np.testing.assert_array_equal(sub.station, [0, 2])


def test_bad_cell_names_row_column_and_unit(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance", [f"{_joints(0)},100", f"{_joints(1)},abc"])
    with pytest.raises(DataError, match=r"row 3, column 'distance': 'abc' is not a number; "
                                        r"expected a number in m"):  # fmt: skip
        read_dataset(path, 6, ColumnMap(length_unit="m"))
    path = _csv(tmp_path, f"{HEADER},distance", [f"{_joints(0)},", f"{_joints(1)},5"])
    with pytest.raises(DataError, match=r"row 2, column 'distance': missing value; expected a "
                                        r"number in mm"):  # fmt: skip
        read_dataset(path, 6)


@pytest.mark.parametrize(("unit", "factor"), [("mm", 1.0), ("m", 1000.0)])
def test_targets_in_mm_or_m(tmp_path: Path, unit: str, factor: float) -> None:
    path = _csv(tmp_path, "x,y,z", ["1.5,-2.0,0.25", "0.75,3.0,-1.0"], name="t.csv")
    t = read_targets(path, 6, length_unit=unit)
    assert t.q is None
    assert t.positions is not None
    np.testing.assert_allclose(
        t.positions, np.array([[1.5, -2.0, 0.25], [0.75, 3.0, -1.0]]) * factor
    )
    np.testing.assert_array_equal(t.rows, [2, 3])


@pytest.mark.parametrize(("unit", "factor"), [("deg", np.pi / 180.0), ("rad", 1.0)])
def test_target_joints_in_deg_or_rad(tmp_path: Path, unit: str, factor: float) -> None:
    path = _csv(tmp_path, HEADER, [_joints(0), _joints(1)], name="t.csv")
    t = read_targets(path, 6, joint_unit=unit)
    assert t.positions is None and t.q is not None
    np.testing.assert_allclose(t.q, np.array(Q_DEG) * factor, rtol=1e-15)


def test_targets_need_positions_or_joints(tmp_path: Path) -> None:
    path = _csv(tmp_path, "a,b", ["1,2"], name="t.csv")
    with pytest.raises(DataError, match=r"expected tool positions in columns x, y, z \(m\) or "
                                        r"joint programs in columns j1..j6 \(rad\)"):  # fmt: skip
        read_targets(path, 6, joint_unit="rad", length_unit="m")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("- a\n- b\n", "expected a mapping with 'columns' and 'units'"),
        ("columns:\n  tcp: [X, Y]\n", "field 'columns.tcp' must list three column names"),
        ("columns:\n  position: X\n", "field 'columns.position' must list three column names"),
        ("columns:\n  joints: A1\n", "field 'columns.joints' must be a list of column names"),
        ("units: {length: inch}\n", "length unit 'inch' is unknown; expected mm or m"),
        ("units: {joints: grad}\n", "joint unit 'grad' is unknown; expected deg or rad"),
        ("decimal: ';'\n", "decimal mark ';' is unknown; expected . or ,"),
        ("columns: [\n", "cannot read the column map"),
    ],
)
def test_column_map_file_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    with pytest.raises(DataError, match=re.escape(message)):
        load_column_map(path)


def test_column_map_defaults(tmp_path: Path) -> None:
    path = tmp_path / "map.yaml"
    path.write_text("columns:\n  joints: [A1, A2, A3, A4, A5, A6]\n  station: sensor\n")
    cmap = load_column_map(path)
    assert cmap.joints == ("A1", "A2", "A3", "A4", "A5", "A6")
    assert (cmap.distance, cmap.station, cmap.tcp, cmap.position) == (
        "distance", "sensor", None, None)  # fmt: skip
    assert (cmap.joint_unit, cmap.length_unit, cmap.decimal) == ("deg", "mm", ".")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert load_column_map(empty) == ColumnMap()


def test_write_dataset_units_labels_and_extras(tmp_path: Path) -> None:
    q = np.radians(Q_DEG)
    path = write_dataset(tmp_path / "out.csv", q, np.array([100.5, 200.25]), ["B", "A"],
                         joint_unit="rad", extra={"tcp_x": np.array([1.0, 2.0])})  # fmt: skip
    text = path.read_text().splitlines()
    assert text[0] == "j1,j2,j3,j4,j5,j6,distance,station,tcp_x"
    data = read_dataset(path, 6, ColumnMap(joint_unit="rad"))
    np.testing.assert_allclose(data.q, q, rtol=1e-9)
    np.testing.assert_allclose(data.distance, [100.5, 200.25])
    assert data.station_labels == ("A", "B") and data.station.tolist() == [1, 0]
    assert data.ignored == ("tcp_x",)
    deg = read_dataset(write_dataset(tmp_path / "deg.csv", q, np.array([1.0, 2.0])), 6)
    np.testing.assert_allclose(deg.q, q, rtol=1e-9)
    assert deg.station_labels == ("",) and deg.station.tolist() == [0, 0]
    with pytest.raises(DataError, match=r"unknown file type '\.json'"):
        write_dataset(tmp_path / "out.json", q, np.array([1.0, 2.0]))


def test_reading_errors_name_the_file(tmp_path: Path) -> None:
    empty = _csv(tmp_path, f"{HEADER},distance", [], name="empty.csv")
    with pytest.raises(DataError, match=r"empty.csv: the table has no rows"):
        read_dataset(empty, 6)
    five = _csv(tmp_path, "j1,j2,j3,j4,j5,distance", ["1,2,3,4,5,6"], name="five.csv")
    with pytest.raises(DataError, match=r"found 5 joint columns \(j1, j2, j3, j4, j5\) but the "
                                        r"robot has 6 joints"):  # fmt: skip
        read_dataset(five, 6)
    path = _csv(tmp_path, f"{HEADER},distance", [f"{_joints(0)},1"])
    with pytest.raises(DataError, match=r"2 joint columns named \(j1, j2\) but the robot has 6"):
        read_dataset(path, 6, ColumnMap(joints=("j1", "j2")))
    with pytest.raises(DataError, match=r"missing column\(s\) wire; the file has j1, j2"):
        read_dataset(path, 6, ColumnMap(distance="wire"))
    with pytest.raises(DataError, match=r"no joint columns found; expected columns j1\.\.j6"):
        read_dataset(_csv(tmp_path, "x,distance", ["1,2"], name="nj.csv"), 6)


@pytest.mark.parametrize("token", ["", "nan", "NA", "n/a", "None", "NULL"])
def test_missing_value_tokens(tmp_path: Path, token: str) -> None:
    path = _csv(tmp_path, f"{HEADER},distance", [f"{_joints(0)},100", f"{_joints(1)},{token}"])
    with pytest.raises(DataError, match=r"d.csv row 3, column 'distance': missing value"):
        read_dataset(path, 6)


@pytest.mark.parametrize("label", ["nan", "NaN", " "])
def test_missing_station_tokens(tmp_path: Path, label: str) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,station",
                [f"{_joints(0)},100,A", f"{_joints(1)},200,{label}"])  # fmt: skip
    with pytest.raises(DataError, match="row 3, column 'station': missing station label"):
        read_dataset(path, 6)


def test_spaces_after_commas(tmp_path: Path) -> None:
    header = ", ".join(HEADER.split(",")) + ", distance, station"
    path = _csv(tmp_path, header, [", ".join(_joints(0).split(",")) + ", 100.5, A"])
    data = read_dataset(path, 6)
    np.testing.assert_allclose(data.distance, [100.5])
    assert data.station_labels == ("A",)


def test_messages_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "map.yaml"
    bad.write_text("columns: [\n")
    with pytest.raises(DataError) as err:
        load_column_map(bad)
    try:
        yaml.safe_load("columns: [\n")
    except yaml.YAMLError as exc:
        expected = f"{bad}: cannot read the column map ({exc})".replace("\n", " ")
    assert str(err.value) == expected and "\n" not in str(err.value)
    for text in ("- a\n", "columns:\n  position: XYZ\n"):  # a 3-letter string is no list
        bad.write_text(text)
        with pytest.raises(DataError, match=rf"^{re.escape(str(bad))}: "):
            load_column_map(bad)
    five = _csv(tmp_path, "j1,j2,j3,j4,j5,distance", ["1,2,3,4,5,6"], name="five.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(five))}: found 5 joint columns"):
        read_dataset(five, 6)
    targets = _csv(tmp_path, "j1,j2,j3,j4,j5", ["1,2,3,4,5"], name="t5.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(targets))}: found 5 joint columns"):
        read_targets(targets, 6)
    empty = _csv(tmp_path, "x,y,z", [], name="t0.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(empty))}: the table has no rows$"):
        read_targets(empty, 6)
    cell = _csv(tmp_path, "x,y,z", ["1,2,3", "4,oops,6"], name="t1.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(cell))} row 3, column 'y': 'oops' is "
                                        r"not a number; expected a number in m$"):  # fmt: skip
        read_targets(cell, 6, length_unit="m")
    cell = _csv(tmp_path, HEADER, [_joints(0), _joints(1).replace("15", "x15")], name="t2.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(cell))} row 3, column 'j2': 'x15' is "
                                        r"not a number; expected a number in rad$"):  # fmt: skip
        read_targets(cell, 6, joint_unit="rad")


def test_bad_tcp_and_position_cells_name_the_length_unit(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},distance,tx,ty,tz", [f"{_joints(0)},1,2,?,3"])
    with pytest.raises(
        DataError, match=r"column 'ty': '\?' is not a number; expected a number in m"
    ):
        read_dataset(path, 6, ColumnMap(tcp=("tx", "ty", "tz"), length_unit="m"))
    path = _csv(tmp_path, f"{HEADER},px,py,pz", [f"{_joints(0)},1,2,?"], name="p.csv")
    with pytest.raises(
        DataError, match=r"column 'pz': '\?' is not a number; expected a number in mm"
    ):
        read_dataset(path, 6, ColumnMap(position=("px", "py", "pz")))


def test_resolved_columns_and_select_keep_everything(tmp_path: Path) -> None:
    path = _csv(tmp_path, f"{HEADER},px,py,pz,tx,ty,tz,station,note", [
        f"{_joints(0)},1,2,3,4,5,6,A,x", f"{_joints(1)},7,8,9,10,11,12,B,y",
        f"{_joints(0)},13,14,15,16,17,18,A,z",
    ])  # fmt: skip
    cmap = ColumnMap(position=("px", "py", "pz"), tcp=("tx", "ty", "tz"), length_unit="m")
    data = read_dataset(path, 6, cmap)
    joints = tuple(HEADER.split(","))
    tcp, pos = ("tx", "ty", "tz"), ("px", "py", "pz")
    assert data.columns == ColumnMap(joints, "distance", "station", tcp, "deg", "m", pos, ".")
    assert data.ignored == ("note",)
    sub = data.select(np.array([2, 1]))
    assert sub.path == data.path and sub.columns == data.columns and sub.ignored == ("note",)
    assert sub.station_labels == ("A", "B")
    np.testing.assert_array_equal(sub.rows, [4, 3])
    np.testing.assert_array_equal(sub.station, [0, 1])
    assert sub.positions is not None and sub.tcp is not None
    np.testing.assert_allclose(sub.positions, [[13000, 14000, 15000], [7000, 8000, 9000]])
    np.testing.assert_allclose(sub.tcp, [[16000, 17000, 18000], [10000, 11000, 12000]])
    assert sub.distance.size == 0 and sub.kind == "position"
    mask = sub.select(np.array([True, False]))
    np.testing.assert_array_equal(mask.rows, [4])


@pytest.mark.parametrize("suffix", [".csv", ".xlsx", ".parquet"])
def test_written_files_hold_only_the_named_columns(tmp_path: Path, suffix: str) -> None:
    q = np.radians(Q_DEG)
    extra = {"tcp_x": np.array([1.25, -2.5])}
    path = write_dataset(tmp_path / f"w{suffix}", q, np.array([100.5, 200.25]), extra=extra)
    data = read_dataset(path, 6, ColumnMap(tcp=("tcp_x", "tcp_x", "tcp_x")))
    assert data.ignored == ()
    assert data.tcp is not None
    np.testing.assert_allclose(data.tcp[:, 0], [1.25, -2.5])


def test_targets_with_too_few_joint_columns_are_refused_not_dropped(tmp_path: Path) -> None:
    """Positions plus five joint columns for a six-joint robot: the joints are not ignored."""
    from robcal.io.dataset import read_targets

    path = tmp_path / "targets.csv"
    path.write_text("x,y,z,j1,j2,j3,j4,j5\n1,2,3,1,2,3,4,5\n")
    with pytest.raises(DataError, match="found 5 joint columns"):
        read_targets(path, 6)
    path.write_text("x,y,z\n1,2,3\n")
    assert read_targets(path, 6).q is None
