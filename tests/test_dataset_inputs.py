"""read_dataset on the red team's inputs, word by word: the header row's checks, a column of
dates, durations or booleans named by its dtype, the decimal-comma hint, robcal's own truth
columns kept out of the ignored ones, a header with no rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.errors import DataError
from robcal.io.dataset import TRUTH_COLUMNS, ColumnMap, column_map_from_doc, read_dataset

JOINTS = [f"j{k}" for k in range(1, 7)]


def _table(n: int = 6) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    t = pd.DataFrame(rng.uniform(-30, 30, (n, 6)), columns=JOINTS)
    t["distance"] = rng.uniform(900, 1100, n)
    return t


@pytest.mark.parametrize("bad", [0, -1, True, 2.0, "2"])
def test_the_header_row_is_a_row_number(bad: object) -> None:
    with pytest.raises(DataError) as err:
        ColumnMap(header_row=bad)  # type: ignore[arg-type]
    assert str(err.value) == f"the header row must be a row number of 1 or more, got {bad!r}"
    with pytest.raises(DataError) as err:
        column_map_from_doc({"header_row": bad}, "m.yaml")
    assert str(err.value) == (
        f"m.yaml: field 'header_row' must be a row number of 1 or more, got {bad!r}"
    )
    with pytest.raises(DataError, match=r"field 'part\.header_row' must be"):
        column_map_from_doc({"header_row": bad}, "m.yaml", "part.")


def test_a_header_row_of_one_and_more() -> None:
    assert ColumnMap().header_row == 1
    assert column_map_from_doc({}, "m.yaml").header_row == 1
    assert column_map_from_doc({"header_row": 1}, "m.yaml").header_row == 1
    assert column_map_from_doc({"header_row": 4}, "m.yaml").header_row == 4


@pytest.mark.parametrize(
    ("values", "kind", "dtype"),
    [
        (pd.date_range("2026-01-01", periods=6), "dates and times", "datetime64"),
        (pd.to_timedelta(np.arange(6), unit="s"), "durations", "timedelta64"),
        ([True, False] * 3, "true/false values", "bool"),
    ],
)
def test_a_column_that_cannot_hold_numbers_names_its_dtype(
    values: object, kind: str, dtype: str, tmp_path: Path
) -> None:
    t = _table()
    t["j3"] = values
    path = tmp_path / "d.parquet"
    t.to_parquet(path)
    written = pd.read_parquet(path)["j3"].dtype  # the unit (ns, us) is the writer's
    assert str(written).startswith(dtype)
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    assert str(err.value) == (
        f"{path}, column 'j3': holds {kind} (dtype {written}), not numbers; expected a number "
        "in deg"
    )


def test_a_decimal_comma_names_the_option(tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    _table().to_csv(path, index=False)
    lines = path.read_text().splitlines()
    cells = lines[2].split(",")
    lines[2] = ",".join([*cells[:2], '"44,79"', *cells[3:]])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    assert str(err.value).endswith(
        "expected a number in deg; if the file writes decimal commas, add --decimal , (or "
        "'decimal: ,' in a column map)"
    )
    lines[2] = ",".join([*cells[:2], "4x", *cells[3:]])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    assert str(err.value).endswith("expected a number in deg")


def test_truth_columns_are_kept_but_not_called_ignored(tmp_path: Path) -> None:
    t = _table()
    for c in TRUTH_COLUMNS:
        t[c] = 1.0
    t["operator"] = "A"
    path = tmp_path / "d.csv"
    t.to_csv(path, index=False)
    data = read_dataset(path, 6)
    assert data.ignored == ("operator",)
    assert set(data.others) == {*TRUTH_COLUMNS, "operator"}
    assert data.others["operator"].tolist() == ["A"] * 6


def test_a_header_and_no_rows(tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    path.write_text("Run 1\n" + ",".join([*JOINTS, "distance"]) + "\n")
    with pytest.raises(DataError) as err:
        read_dataset(path, 6, ColumnMap(header_row=2))
    assert str(err.value) == (
        f"{path}: the table has no rows: a header (row 2) and no data rows below it"
    )


def test_title_rows_are_found_by_the_mapped_joint_names(tmp_path: Path) -> None:
    t = _table().rename(columns={j: f"axis {k}" for k, j in enumerate(JOINTS, start=1)})
    path = tmp_path / "d.csv"
    path.write_text("Run 1\n" + t.to_csv(index=False))
    cmap = ColumnMap(joints=tuple(f"axis {k}" for k in range(1, 7)))
    with pytest.raises(DataError, match=r"row 2 is \(axis 1, .*add --header-row 2"):
        read_dataset(path, 6, cmap)
    assert read_dataset(path, 6, ColumnMap(joints=cmap.joints, header_row=2)).n_poses == 6


def test_groups_by_a_column_of_the_file(tmp_path: Path) -> None:
    """``--split column:NAME``: the station column gives the stations; another column one group
    per distinct value (in sorted order); a name the file lacks lists the columns that can."""
    t = _table(6)
    t["station"] = ["A", "B", "A", "B", "A", "B"]
    t["rig"] = ["north", "south", "east", "north", "east", "south"]
    path = tmp_path / "d.csv"
    t.to_csv(path, index=False)
    data = read_dataset(path, 6)
    np.testing.assert_array_equal(data.groups("station"), data.station)
    rig = data.groups("rig")
    assert rig.dtype == np.intp
    np.testing.assert_array_equal(rig, [1, 2, 0, 1, 0, 2])  # east, north, south
    with pytest.raises(DataError) as err:
        data.groups("shift")
    assert str(err.value) == (
        f"{path}: --split column:shift: no such column; columns that can split: station, rig"
    )
    plain = tmp_path / "p.csv"
    _table(6).to_csv(plain, index=False)
    with pytest.raises(DataError) as err:
        read_dataset(plain, 6).groups("rig")
    assert str(err.value).endswith("no such column; columns that can split: none")


def test_targets_from_one_sheet_of_a_workbook(tmp_path: Path) -> None:
    from robcal.io.dataset import read_targets

    path = tmp_path / "t.xlsx"
    with pd.ExcelWriter(path) as book:
        pd.DataFrame({"x": [1000.0], "y": [0.0], "z": [500.0]}).to_excel(
            book, sheet_name="cell", index=False
        )
        pd.DataFrame({"x": [900.0, 800.0], "y": [10.0, 20.0], "z": [400.0, 300.0]}).to_excel(
            book, sheet_name="line", index=False
        )
    got = read_targets(path, 6, sheet="line")
    assert got.q is None and got.positions is not None
    np.testing.assert_array_equal(got.positions, [[900.0, 10.0, 400.0], [800.0, 20.0, 300.0]])
    with pytest.raises(DataError, match="sheet"):
        read_targets(path, 6)


@pytest.mark.parametrize(
    ("header", "says"),
    [
        (
            "a,b,c,distance",
            "no joint columns found; expected columns j1..j6 (or q1.., joint_1..), or",
        ),
        ("j1,j2,j3,j4,j5,j6,q1,q2,q3,q4,q5,q6,distance", "joint columns of two naming conventions"),
        ("j1,J1,j2,j3,j4,j5,j6,distance", "columns 'j1' and 'J1' both name joint 1;"),
        (
            "j1,j2,j3,j4,j5,distance",
            "found 5 joint columns (j1, j2, j3, j4, j5) but the robot has 6",
        ),
    ],
)
def test_joint_column_problems_say_how_to_name_them(header: str, says: str, tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    n = header.count(",")
    path.write_text(header + "\n" + ",".join(["1"] * n + ["1000"]) + "\n")
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and says in msg, msg
    assert msg.endswith(" name the joint columns with --joints or a column map")


@pytest.mark.parametrize(
    ("header", "says"),
    [
        ("j1,j2,j4,j5,j6", "no column for joint 3 (looked for j3, q3, joint_3, joint3, a3, in any "
         "case); found j1, j2, j4, j5, j6"),
        ("j1,j2,j4,j6", "no column for joint 3 (looked for j3, q3, joint_3, joint3, a3, in any "
         "case) (and joint 5); found j1, j2, j4, j6"),
        ("j1,j2,j3,j4,j5", "found 5 joint columns (j1, j2, j3, j4, j5) but the robot has 6 "
         "joints; no column for joint 6; name the joint columns with --joints or a column map"),
        ("j1,j2,j3,j4", "found 4 joint columns (j1, j2, j3, j4) but the robot has 6 joints; name "
         "the joint columns with --joints or a column map"),
    ],
)  # fmt: skip
def test_missing_joint_columns_are_named_each(header: str, says: str, tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    n = header.count(",") + 1
    path.write_text(header + ",distance\n" + ",".join(["1"] * n + ["1000"]) + "\n")
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    assert str(err.value) == f"{path}: {says}"


def test_a_column_maps_keys_and_sigma_are_checked() -> None:
    assert column_map_from_doc({"sigma": 0.05}, "m.yaml").sigma == 0.05
    assert column_map_from_doc({}, "m.yaml").sigma is None
    with pytest.raises(DataError) as err:
        column_map_from_doc({"sigma": "small"}, "m.yaml", "parts[1].")
    assert str(err.value) == "m.yaml: field 'parts[1].sigma' must be a number of mm, got 'small'"
    with pytest.raises(DataError) as err:
        column_map_from_doc({"colums": {}}, "m.yaml")
    assert str(err.value) == (
        "m.yaml: field 'colums' is unknown; did you mean 'columns'? (known: columns, units, "
        "decimal, sigma, sheet, header_row)"
    )
    with pytest.raises(DataError) as err:
        column_map_from_doc({"units": {"time": "s"}}, "m.yaml")
    assert str(err.value) == "m.yaml: field 'units.time' is unknown (known: joints, length)"


@pytest.mark.slow
def test_a_column_map_is_read_as_utf8_under_an_ascii_locale(tmp_path: Path) -> None:
    """Column names in German ("Länge") read under LC_ALL=C with Python's locale coercion and
    UTF-8 mode off (an ASCII locale)."""
    import os
    import subprocess
    import sys

    import robcal

    path = tmp_path / "map.yaml"
    path.write_text("columns: {distance: Länge}\n", encoding="utf-8")
    env = dict(os.environ, LC_ALL="C", PYTHONCOERCECLOCALE="0", PYTHONUTF8="0")
    env["PYTHONIOENCODING"] = "utf-8"
    env["PYTHONPATH"] = str(Path(robcal.__file__).resolve().parents[1])
    code = "import sys; from robcal.io import load_column_map as m; print(m(sys.argv[1]).distance)"
    done = subprocess.run([sys.executable, "-c", code, str(path)], env=env, capture_output=True,
                          text=True, encoding="utf-8", check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "Länge"


def test_select_keeps_each_poses_columns_and_runs(tmp_path: Path) -> None:
    from dataclasses import replace

    t = _table(6)
    t["rig"] = ["n", "s", "e", "n", "e", "s"]
    path = tmp_path / "d.csv"
    t.to_csv(path, index=False)
    data = replace(read_dataset(path, 6), segment=np.array([0, 0, 0, 1, 1, 1]),
                   segment_labels=("", "row 5"))  # fmt: skip
    part = data.select(np.array([1, 4]))
    assert part.others["rig"].tolist() == ["s", "e"]
    assert part.segment is not None and part.segment.tolist() == [0, 1]
    assert part.segment_labels == ("", "row 5")
    assert read_dataset(path, 6).select(np.array([1, 4])).segment is None


def test_station_and_named_columns_that_are_missing_name_the_file(tmp_path: Path) -> None:
    from robcal.io.dataset import ColumnMap

    t = _table(6)
    t["Station"] = ["A", "B"] * 3
    path = tmp_path / "d.csv"
    t.to_csv(path, index=False)
    with pytest.raises(DataError) as err:
        read_dataset(path, 6)
    assert str(err.value) == (
        f"{path}: no column 'station', but 'Station' looks like one; name it with --station "
        "'Station' (or 'columns: {station: ...}' in a column map)"
    )
    with pytest.raises(DataError) as err:
        read_dataset(path, 6, ColumnMap(distance="range"))
    assert str(err.value).startswith(f"{path}: missing column(s) range; the file has j1, ")
    with pytest.raises(DataError) as err:
        column_map_from_doc({"columns": {"tcp": ["x", "y"]}}, "m.yaml")
    assert str(err.value) == "m.yaml: field 'columns.tcp' must list three column names (x, y, z)"
