"""Pair files that name their poses by number in a poses file (robcal.io.pair_file): how the
numbers are found (a ``pose`` column, else the row numbers), the poses file's own joint columns,
the decimal comma, and every refusal word for word."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from robcal.errors import DataError
from robcal.io.pair_file import PAIR_SIGMA, PairColumns, PairDataset, read_pair_file

Q = np.array([[10.0, -20.0, 30.0, 5.0, 40.0, 0.0], [0.0, 10.0, 20.0, -30.0, 50.0, 10.0],
              [-15.0, 5.0, 10.0, 20.0, 30.0, -20.0], [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]])  # fmt: skip


def _poses(path: Path, numbers: list[object] | None = None, prefix: str = "j") -> Path:
    t = pd.DataFrame({f"{prefix}{k + 1}": Q[:, k] for k in range(6)})
    if numbers is not None:
        t.insert(0, "pose", numbers)
    t.to_csv(path, index=False)
    return path


def _bar(path: Path, a: list[object], b: list[object], length: list[object]) -> Path:
    pd.DataFrame({"a_pose": a, "b_pose": b, "length": length}).to_csv(path, index=False)
    return path


def _read(tmp_path: Path, bar: Path, poses: Path, **kw: Any) -> PairDataset:
    return read_pair_file(bar, 6, PairColumns(poses=poses, length="length", **kw))


def test_numbers_from_the_pose_column(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    data = _read(tmp_path, _bar(tmp_path / "bar.csv", [7, 10], [9, 7], [150.0, 151.0]), poses)
    assert data.pairs.tolist() == [[0, 2], [3, 0]]
    np.testing.assert_allclose(np.degrees(data.q), Q)
    assert data.length.tolist() == [150.0, 151.0] and data.rows.tolist() == [2, 3]
    assert data.sigma == PAIR_SIGMA


def test_without_a_pose_column_the_numbers_are_the_row_numbers(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv")
    data = _read(tmp_path, _bar(tmp_path / "bar.csv", [2, 5], [4, 3], [150.0, 151.0]), poses)
    assert data.pairs.tolist() == [[0, 2], [3, 1]]
    bar = _bar(tmp_path / "far.csv", [2, 6], [4, 3], [150.0, 151.0])
    with pytest.raises(DataError) as err:
        _read(tmp_path, bar, poses)
    assert str(err.value) == (f"{bar} row 3, column 'a_pose': pose 6 is not in {poses} (by its "
                              "row numbers (it has no 'pose' column))")  # fmt: skip


def test_a_pose_the_poses_file_lacks_is_named_with_how_it_was_looked_up(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    bar = _bar(tmp_path / "bar.csv", [7, 8], [9, 2], [150.0, 151.0])
    with pytest.raises(DataError) as err:
        _read(tmp_path, bar, poses)
    assert str(err.value) == (f"{bar} row 3, column 'b_pose': pose 2 is not in {poses} (by its "
                              "'pose' column)")  # fmt: skip


def test_the_poses_files_own_joint_columns(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [1, 2, 3, 4], prefix="axis_")
    bar = _bar(tmp_path / "bar.csv", [1], [2], [150.0])
    names = tuple(f"axis_{k}" for k in range(1, 7))
    data = _read(tmp_path, bar, poses, pose_joints=names)
    np.testing.assert_allclose(np.degrees(data.q), Q)
    with pytest.raises(DataError):
        _read(tmp_path, bar, poses)  # j1..j6 are not there


def test_a_pose_named_twice_is_refused(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 7, 10])
    with pytest.raises(DataError) as err:
        _read(tmp_path, _bar(tmp_path / "bar.csv", [7], [8], [150.0]), poses)
    assert str(err.value) == (f"{poses}: the 'pose' column names a pose twice; pair files refer "
                              "to poses by it")  # fmt: skip


def test_a_pair_of_one_pose_is_refused_at_its_row(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    bar = _bar(tmp_path / "bar.csv", [7, 8, 10], [8, 9, 10], [150.0, 151.0, 152.0])
    with pytest.raises(DataError) as err:
        _read(tmp_path, bar, poses)
    assert str(err.value) == (f"{bar} row 4, columns 'a_pose' and 'b_pose': both poses of the "
                              "pair are the same pose")  # fmt: skip
    # the first such row, when there are several
    bar = _bar(tmp_path / "bar2.csv", [7, 9, 10], [8, 9, 10], [150.0, 151.0, 152.0])
    with pytest.raises(DataError, match="row 3, columns"):
        _read(tmp_path, bar, poses)


def test_bad_pose_numbers_name_their_file_row_and_column(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, "eight", 9, 10])
    with pytest.raises(DataError) as err:
        _read(tmp_path, _bar(tmp_path / "bar.csv", [7], [9], [150.0]), poses)
    assert str(err.value) == (f"{poses} row 3, column 'pose': 'eight' is not a number; "
                              "expected a number in a pose number")  # fmt: skip
    poses = _poses(tmp_path / "poses2.csv", [7, 8, 9, 10])
    bar = _bar(tmp_path / "bar2.csv", [7, "x"], [9, 8], [150.0, 151.0])
    with pytest.raises(DataError) as err:
        _read(tmp_path, bar, poses)
    assert str(err.value) == (f"{bar} row 3, column 'a_pose': 'x' is not a number; expected a "
                              "number in a pose number")  # fmt: skip


def test_a_decimal_comma_in_a_pair_file_by_pose_number(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    bar = tmp_path / "bar.csv"
    bar.write_text('a_pose;b_pose;length\n7;9;"150,25"\n"8,0";10;"151,5"\n')
    data = read_pair_file(bar, 6, PairColumns(poses=poses, length="length", decimal=",",
                                              sigma=0.02))  # fmt: skip
    assert data.pairs.tolist() == [[0, 2], [1, 3]]
    assert data.length.tolist() == [150.25, 151.5] and data.sigma == 0.02


def test_inline_joint_columns_by_name_and_count(tmp_path: Path) -> None:
    t = pd.DataFrame({**{f"qa{k}": Q[:2, k] for k in range(6)},
                      **{f"qb{k}": Q[2:, k] for k in range(6)}, "length_mm": [150.0, 151.0],
                      "note": ["x", "y"]})  # fmt: skip
    t.to_csv(tmp_path / "bar.csv", index=False)
    a, b = tuple(f"qa{k}" for k in range(6)), tuple(f"qb{k}" for k in range(6))
    data = read_pair_file(tmp_path / "bar.csv", 6, PairColumns(a_joints=a, b_joints=b))
    np.testing.assert_allclose(np.degrees(data.q), Q)
    assert data.pairs.tolist() == [[0, 2], [1, 3]] and data.ignored == ("note",)
    with pytest.raises(DataError) as err:
        read_pair_file(tmp_path / "bar.csv", 6, PairColumns(a_joints=a[:5], b_joints=b))
    assert str(err.value) == (f"{tmp_path / 'bar.csv'}: 5 joint columns named for pose a "
                              "(qa0, qa1, qa2, qa3, qa4) but the robot has 6 joints")  # fmt: skip
    with pytest.raises(DataError, match="6 joint columns named for pose b"):
        read_pair_file(tmp_path / "bar.csv", 5, PairColumns(a_joints=a[:5], b_joints=b))


def _inline(path: Path) -> Path:
    t = pd.DataFrame({**{f"a_j{k + 1}": Q[:2, k] for k in range(6)},
                      **{f"b_j{k + 1}": Q[2:, k] for k in range(6)},
                      "length_mm": [150.0, 151.0]})  # fmt: skip
    t.to_csv(path, index=False)
    return path


def test_inline_cells_and_columns_are_named_with_their_unit(tmp_path: Path) -> None:
    bad = pd.read_csv(_inline(tmp_path / "bar.csv"))
    bad["a_j2"] = bad["a_j2"].astype(object)
    bad.loc[1, "a_j2"] = "x"
    bad.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(DataError) as err:
        read_pair_file(tmp_path / "bad.csv", 6)
    assert str(err.value) == (f"{tmp_path / 'bad.csv'} row 3, column 'a_j2': 'x' is not a number; "
                              "expected a number in deg")  # fmt: skip
    with pytest.raises(DataError, match="expected a number in rad"):
        read_pair_file(tmp_path / "bad.csv", 6, PairColumns(joint_unit="rad"))
    bad = pd.read_csv(tmp_path / "bar.csv")
    bad["length_mm"] = ["150", "long"]
    bad.to_csv(tmp_path / "len.csv", index=False)
    with pytest.raises(DataError, match=r"len\.csv row 3, column 'length_mm': 'long' is not a "
                                        "number; expected a number in m$"):  # fmt: skip
        read_pair_file(tmp_path / "len.csv", 6, PairColumns(length_unit="m"))
    with pytest.raises(DataError) as err:
        read_pair_file(tmp_path / "bar.csv", 6, PairColumns(length="bar"))
    assert str(err.value).startswith(f"{tmp_path / 'bar.csv'}: missing column(s) bar; the file")


def test_a_sheet_of_a_workbook(tmp_path: Path) -> None:
    t = pd.read_csv(_inline(tmp_path / "bar.csv"))
    with pd.ExcelWriter(tmp_path / "bar.xlsx") as xl:
        pd.DataFrame({"note": ["not pairs"]}).to_excel(xl, sheet_name="notes", index=False)
        t.to_excel(xl, sheet_name="pairs", index=False)
    data = read_pair_file(tmp_path / "bar.xlsx", 6, PairColumns(sheet="pairs"))
    np.testing.assert_allclose(np.degrees(data.q), Q)
    with pytest.raises(DataError):
        read_pair_file(tmp_path / "bar.xlsx", 6)  # two sheets hold data: which one?


@pytest.mark.parametrize(
    ("kw", "word"),
    [({"joint_unit": "grad"}, "joint unit"), ({"length_unit": "cm"}, "length unit"),
     ({"decimal": ";"}, "decimal"), ({"sigma": -1.0}, "sigma")],
)  # fmt: skip
def test_pair_columns_refuse_a_bad_unit_decimal_or_sigma(kw: dict[str, Any], word: str) -> None:
    with pytest.raises(DataError, match=word):
        PairColumns(**kw)


def test_select_keeps_the_chosen_pairs_and_only_their_poses(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    bar = _bar(tmp_path / "bar.csv", [7, 8, 10], [9, 10, 8], [150.0, 151.0, 152.0])
    data = _read(tmp_path, bar, poses)
    two = data.select(np.array([1, 2]))
    assert two.length.tolist() == [151.0, 152.0] and two.rows.tolist() == [3, 4]
    assert two.pairs.dtype == np.intp and two.pairs.tolist() == [[0, 1], [1, 0]]
    np.testing.assert_allclose(np.degrees(two.q), Q[[1, 3]])
    one = data.select(np.array([True, False, False]))
    assert one.n_pairs == 1 and one.length.tolist() == [150.0] and one.q.shape == (2, 6)


def test_a_pair_file_by_pose_number_without_its_columns_is_named(tmp_path: Path) -> None:
    poses = _poses(tmp_path / "poses.csv", [7, 8, 9, 10])
    bar = tmp_path / "bar.csv"
    pd.DataFrame({"a_pose": [7], "b": [8], "length": [150.0]}).to_csv(bar, index=False)
    with pytest.raises(DataError) as err:
        _read(tmp_path, bar, poses)
    assert str(err.value).startswith(f"{bar}: missing column(s) b_pose; the file has a_pose, b")
