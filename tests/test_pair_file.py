"""Ballbar / pair-distance files (robcal.io.pair_file) and their scale check (robcal.sanity)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.errors import DataError
from robcal.io import load_robot
from robcal.io.pair_file import PairColumns, read_pair_file
from robcal.kinematics import tool_points
from robcal.sanity import check_pair_lengths

QA = np.array([[10.0, -20.0, 30.0, 5.0, 40.0, 0.0], [0.0, 10.0, 20.0, -30.0, 50.0, 10.0],
               [-15.0, 5.0, 10.0, 20.0, 30.0, -20.0]])  # fmt: skip
QB = QA + np.array([4.0, 3.0, -2.0, 5.0, -4.0, 6.0])


def _plan_shaped(path: Path, length: np.ndarray | None = None) -> Path:
    """A file of the shape ``robcal plan --instrument ballbar`` writes, measured lengths in
    ``length_mm``."""
    robot = load_robot("er20_c10")
    pa, pb = tool_points(robot, np.radians(QA)), tool_points(robot, np.radians(QB))
    t = pd.DataFrame({"pair": [1, 2, 3]})
    for side, q in (("a", QA), ("b", QB)):
        for k in range(6):
            t[f"{side}_j{k + 1}"] = q[:, k]
    for side, p in (("a", pa), ("b", pb)):
        for k, c in enumerate("xyz"):
            t[f"{side}_{c}_mm"] = p[:, k]
    t["length_mm"] = np.linalg.norm(pa - pb, axis=1) if length is None else length
    t.to_csv(path, index=False)
    return path


def test_a_plan_shaped_file_is_a_pair_file(tmp_path: Path) -> None:
    data = read_pair_file(_plan_shaped(tmp_path / "poses.csv"), 6)
    assert data.n_pairs == 3 and data.q.shape == (6, 6)
    np.testing.assert_allclose(np.degrees(data.q[data.pairs[:, 1]]), QB)
    assert data.rows.tolist() == [2, 3, 4]
    assert "a_x_mm" in data.ignored and "pair" in data.ignored
    check_pair_lengths(data, load_robot("er20_c10"))  # the nominal lengths pass
    one = data.select(np.array([2]))
    assert one.n_pairs == 1 and one.q.shape == (2, 6) and one.rows.tolist() == [4]


def test_pose_numbers_into_a_poses_file(tmp_path: Path) -> None:
    poses = pd.DataFrame({"pose": [7, 8, 9], **{f"j{k + 1}": QA[:, k] for k in range(6)}})
    poses.to_csv(tmp_path / "poses.csv", index=False)
    pd.DataFrame({"a_pose": [7, 9], "b_pose": [8, 7], "length": [150.0, 151.0]}).to_csv(
        tmp_path / "bar.csv", index=False
    )
    cols = PairColumns(poses=tmp_path / "poses.csv", length="length", length_unit="mm")
    data = read_pair_file(tmp_path / "bar.csv", 6, cols)
    assert data.pairs.tolist() == [[0, 1], [2, 0]]
    pd.DataFrame({"a_pose": [7, 4], "b_pose": [8, 7], "length": [150.0, 151.0]}).to_csv(
        tmp_path / "bad.csv", index=False
    )
    with pytest.raises(DataError, match=r"bad\.csv row 3, column 'a_pose': pose 4 is not in"):
        read_pair_file(tmp_path / "bad.csv", 6, cols)


def test_errors_name_the_file_row_and_column(tmp_path: Path) -> None:
    path = _plan_shaped(tmp_path / "p.csv")
    with pytest.raises(DataError, match=r"p\.csv: missing column\(s\) length"):
        read_pair_file(path, 6, PairColumns(length="length"))
    bad = pd.read_csv(path)
    bad.loc[1, "length_mm"] = -1.0
    bad.to_csv(tmp_path / "neg.csv", index=False)
    with pytest.raises(DataError, match=r"neg\.csv row 3, column 'length_mm': a length must be "
                                        "positive"):  # fmt: skip
        read_pair_file(tmp_path / "neg.csv", 6)
    same = pd.read_csv(path)
    for k in range(6):
        same.loc[2, f"b_j{k + 1}"] = same.loc[2, f"a_j{k + 1}"]
    same.to_csv(tmp_path / "same.csv", index=False)
    with pytest.raises(DataError, match=r"same\.csv row 4.*both poses of the pair are the same"):
        read_pair_file(tmp_path / "same.csv", 6)


def test_metres_read_as_mm_are_refused(tmp_path: Path) -> None:
    robot = load_robot("er20_c10")
    nominal = read_pair_file(_plan_shaped(tmp_path / "p.csv"), 6).length
    data = read_pair_file(_plan_shaped(tmp_path / "m.csv", nominal / 1000.0), 6)
    with pytest.raises(DataError, match=r"length unit looks wrong \(read as mm; try "
                                        "--length-unit m"):  # fmt: skip
        check_pair_lengths(data, robot)
    fine = read_pair_file(tmp_path / "m.csv", 6, PairColumns(length_unit="m"))
    check_pair_lengths(fine, robot)
    np.testing.assert_allclose(fine.length, nominal, rtol=1e-9)
