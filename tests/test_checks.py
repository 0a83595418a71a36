"""Every check in robcal.checks at its limit and one step either side."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.checks import (
    MIN_MOVE_MM,
    OUTLIER_Z,
    TCP_TOL_MM,
    check_dataset,
    check_pose_count,
    close_poses,
    robust_outliers,
    steps,
    tcp_contradictions,
)
from robcal.errors import DataError
from robcal.io.dataset import ColumnMap, Dataset
from robcal.kinematics import tool_points
from robcal.robot import Robot

JOINTS = ("j1", "j2", "j3", "j4", "j5", "j6")


def _dataset(q: np.ndarray, distance: np.ndarray | None = None, **kw) -> Dataset:  # type: ignore[no-untyped-def]
    n = q.shape[0]
    d = np.full(n, 1000.0) + np.arange(n) if distance is None else distance
    station = kw.pop("station", np.zeros(n, dtype=np.intp))
    labels = kw.pop("labels", ("",))
    cols = ColumnMap(joints=JOINTS, joint_unit=kw.pop("joint_unit", "deg"))
    rows = np.arange(2, n + 2, dtype=np.intp)
    return Dataset("poses.csv", q, d, station, labels, rows, cols, **kw)


def _spread(robot: Robot, n: int = 4) -> np.ndarray:
    """``n`` configurations far apart (tool moves by hundreds of mm between them)."""
    mid = 0.5 * (robot.q_min + robot.q_max)
    span = robot.q_max - robot.q_min
    return mid + span * np.linspace(-0.2, 0.2, n)[:, None]


def test_the_documented_limits() -> None:
    assert MIN_MOVE_MM == 10.0
    assert OUTLIER_Z == 3.5
    assert TCP_TOL_MM == 1.0


def test_joint_limits_exactly_and_just_beyond(er20: Robot) -> None:
    q = _spread(er20)
    for j in range(6):
        for bound, sign in ((er20.q_max, 1.0), (er20.q_min, -1.0)):
            at = q.copy()
            at[2, j] = bound[j]
            check_dataset(_dataset(at), er20)  # exactly at the limit is fine
            at[2, j] = bound[j] + sign * 0.5e-12  # within the round-off tolerance
            check_dataset(_dataset(at), er20)
            at[2, j] = bound[j] + sign * 1e-12  # exactly the tolerance: still accepted
            check_dataset(_dataset(at), er20)
            at[2, j] = bound[j] + sign * 1e-9
            with pytest.raises(DataError) as err:
                check_dataset(_dataset(at), er20)
            msg = str(err.value)
            assert f"row 4, column 'j{j + 1}'" in msg
            assert f"joint {j + 1}'s limits" in msg
            deg = np.degrees(bound[j] + sign * 1e-9)
            assert f"{deg:g} deg" in msg
            assert f"[{np.degrees(er20.q_min[j]):g}, {np.degrees(er20.q_max[j]):g}] deg" in msg


def test_joint_limit_message_in_radians(er20: Robot) -> None:
    q = _spread(er20)
    q[1, 0] = er20.q_max[0] + 0.1
    with pytest.raises(DataError, match=rf"{er20.q_max[0] + 0.1:g} rad is outside"):
        check_dataset(_dataset(q, joint_unit="rad"), er20)


def test_distance_must_be_positive(er20: Robot) -> None:
    q = _spread(er20)
    d = np.array([900.0, 950.0, 1000.0, 1050.0])
    d[2] = 5e-324  # the smallest positive double passes
    check_dataset(_dataset(q, d), er20)
    for bad in (0.0, -5e-324, -3.0):
        d[2] = bad
        with pytest.raises(DataError, match=r"poses.csv row 4, column 'distance': distance"):
            check_dataset(_dataset(q, d), er20)


def test_duplicates_name_both_rows(er20: Robot) -> None:
    q = _spread(er20, 5)
    q[4] = q[1]
    d = np.array([900.0, 950.0, 1000.0, 1050.0, 950.0])
    with pytest.raises(DataError) as err:
        check_dataset(_dataset(q, d), er20)
    assert str(err.value) == (
        "poses.csv row 6: duplicates row 3 (same joints, station and reading, so a copied row, "
        "not a second reading); remove one"
    )
    # A second reading (other value) or another station at the same pose is no copy.
    d[4] = 950.001
    check_dataset(_dataset(q, d), er20)
    d[4] = 950.0
    station = np.array([0, 0, 0, 0, 1], dtype=np.intp)
    check_dataset(_dataset(q, d, station=station, labels=("A", "B")), er20)


def _move(robot: Robot, q: np.ndarray) -> float:
    p = tool_points(robot, q)
    return float(np.sqrt(np.sum((p[1] - p[0]) ** 2)))


def test_close_poses_at_the_limit(er20: Robot) -> None:
    q = _spread(er20, 2)
    q[1] = q[0]
    q[1, 0] += np.radians(0.3)  # joint 1 turns: the tool moves some mm
    step = _move(er20, q)
    assert 1.0 < step < 100.0
    check_dataset(_dataset(q), er20)  # close poses are never an error
    assert steps(_dataset(q), er20) == pytest.approx([step])
    assert close_poses(_dataset(q), er20, step).size == 0  # exactly the limit: kept
    assert list(close_poses(_dataset(q), er20, np.nextafter(step, np.inf))) == [1]
    assert close_poses(_dataset(q), er20, 0.0).size == 0  # 0 keeps everything


def test_close_poses_measure_from_the_last_kept_pose(er20: Robot) -> None:
    """A slow trajectory is thinned, not emptied: each pose is compared with the last kept."""
    q = np.repeat(_spread(er20, 1), 7, axis=0)
    radius = np.linalg.norm(tool_points(er20, q[:1])[0, :2])
    q[:, 0] += np.arange(7) * 2.0 * np.arcsin(4.0 / (2.0 * radius))  # 4 mm chords
    assert steps(_dataset(q), er20) == pytest.approx(np.full(6, 4.0), abs=1e-6)
    # kept: 0, 3 (12 mm from 0), 6 (12 mm from 3); the others are within 10 mm of a kept one
    assert list(close_poses(_dataset(q), er20, 10.0)) == [1, 2, 4, 5]
    assert close_poses(_dataset(q[:1]), er20, 10.0).size == 0  # a single pose has no step


def test_position_file_skips_the_distance_check(er20: Robot) -> None:
    q = _spread(er20)
    pos = tool_points(er20, q)
    check_dataset(_dataset(q, np.zeros(0), positions=pos), er20)
    pos2 = pos.copy()
    q2 = q.copy()
    q2[3], pos2[3] = q[0], pos[0]
    with pytest.raises(DataError, match="row 5: duplicates row 2"):
        check_dataset(_dataset(q2, np.zeros(0), positions=pos2), er20)


def test_pose_count_at_the_limit() -> None:
    check_pose_count(20, 19, "f.csv")  # one more than the parameters: enough
    for n in (19, 5):
        with pytest.raises(DataError) as err:
            check_pose_count(n, 19, "f.csv")
        assert str(err.value).startswith(f"f.csv: {n} distances for 19 identifiable parameters")
        assert "at least 20 are needed" in str(err.value)
        assert "about 57 to calibrate well" in str(err.value)


# Median 0; absolute deviations 0 0 0 1 1 1 1 x: MAD 1, scale 1.4826.
BASE = [-1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 1.0]


def test_outlier_scale_is_1_4826_mad() -> None:
    rows = np.arange(10, 18)
    # 4 / 1.4826 = 2.70 robust sigma: not an outlier (it would be without the 1.4826).
    assert robust_outliers(np.array([*BASE, 4.0]), rows) == []
    # 6 / 1.4826 = 4.05 > 3.5: an outlier, reported by its file row.
    out = robust_outliers(np.array([*BASE, 6.0]), rows)
    assert [s.row for s in out] == [17]
    assert "residual +6.0000 mm is 4.0 robust sigma" in out[0].reason
    assert "(scale 1.4826 mm)" in out[0].reason
    # Both signs, and the median is subtracted first.
    out = robust_outliers(np.array([*BASE, -6.0]) + 100.0, rows)
    assert [s.row for s in out] == [17]


def test_outlier_threshold_exactly() -> None:
    r = np.array([*BASE, 6.0])
    rows = np.arange(8)
    z = 6.0 / 1.4826
    assert robust_outliers(r, rows, z=z) == []  # exactly z: not more than z
    assert [s.row for s in robust_outliers(r, rows, z=np.nextafter(z, 0.0))] == [7]
    assert robust_outliers(r, rows, z=4.1) == []
    assert len(robust_outliers(r, rows, z=0.5)) == 5  # every |r| = 1 is 0.67 sigma


def test_outliers_at_a_small_scale() -> None:
    # The same shape a tenth the size: scale 0.148 mm, the 0.6 mm residual still 4.05 sigma.
    out = robust_outliers(np.array([*BASE, 6.0]) * 0.1, np.arange(8))
    assert [s.row for s in out] == [7]
    assert "(scale 0.1483 mm)" in out[0].reason


def test_no_spread_no_outliers() -> None:
    assert robust_outliers(np.zeros(6), np.arange(6)) == []
    # MAD 0 with one wild value: no scale to judge by, so nothing is flagged.
    assert robust_outliers(np.array([0.0, 0.0, 0.0, 0.0, 5.0]), np.arange(5)) == []


def test_tcp_tolerance_at_the_limit(er20: Robot) -> None:
    q = _spread(er20, 5)
    p = tool_points(er20, q)
    shift = np.array([0.0, 0.5, 0.999, 1.001, 3.0])
    tcp = p + shift[:, None] * np.array([0.6, 0.0, 0.8])
    ds = _dataset(q, tcp=tcp)
    out = tcp_contradictions(ds, er20)
    assert [s.row for s in out] == [5, 6]
    assert "controller TCP is 1.001 mm from the nominal" in out[0].reason
    assert "(tolerance 1 mm)" in out[0].reason
    gap = float(np.linalg.norm(tcp[3] - p[3]))
    assert [s.row for s in tcp_contradictions(ds, er20, tol_mm=gap)] == [6]
    assert [s.row for s in tcp_contradictions(ds, er20, tol_mm=np.nextafter(gap, 0))] == [5, 6]
    assert tcp_contradictions(_dataset(q), er20) == []


def test_identical_poses_from_two_on_and_one_joint_moving_is_enough(er20: Robot) -> None:
    same = np.repeat(_spread(er20, 1), 2, axis=0)
    with pytest.raises(DataError) as err:
        check_dataset(_dataset(same), er20)
    assert str(err.value) == (
        "poses.csv: all 2 poses are identical (the same joint values in every row): the robot "
        "never moved, so the readings cannot tell one parameter from another"
    )
    check_dataset(_dataset(same[:1]), er20)  # one pose is no repeat
    for j in range(6):  # any one joint moving by one ulp makes the poses differ
        moved = same.copy()
        moved[1, j] = np.nextafter(moved[1, j], np.inf)
        check_dataset(_dataset(moved), er20)


def test_relative_readings_may_be_zero_or_negative(er20: Robot) -> None:
    q = _spread(er20)
    for low in (0.0, -250.0):
        d = np.array([low, 800.0, 900.0, 1000.0])
        with pytest.raises(DataError) as err:
            check_dataset(_dataset(q, d), er20)
        assert str(err.value) == (
            f"poses.csv row 2, column 'distance': distance {low:g} mm; a distance must be "
            "greater than 0 (a draw-wire zeroed at some pose reads relative lengths: add "
            "--extras offset to identify its zero)"
        )
        check_dataset(_dataset(q, d), er20, relative=True)
    tiny = np.array([1e-300, 800.0, 900.0, 1000.0])  # the smallest positive reading is one
    check_dataset(_dataset(q, tiny), er20)


def test_close_poses_below_a_millimetre_and_their_index_type(er20: Robot) -> None:
    q = np.repeat(_spread(er20, 1), 3, axis=0)
    radius = np.linalg.norm(tool_points(er20, q[:1])[0, :2])
    q[1, 0] += 2.0 * np.arcsin(0.5 / (2.0 * radius))  # a 0.5 mm chord
    q[2, 0] += 1.0  # far away
    assert list(close_poses(_dataset(q), er20, 1.0)) == [1]  # a limit of 1 mm still applies
    for limit, data in ((1.0, q[[0, 2]]), (0.0, q), (10.0, q[:1])):
        found = close_poses(_dataset(data), er20, limit)
        assert found.size == 0 and found.dtype == np.intp  # an index array, even when empty
        assert data[found].shape == (0, 6)


def test_a_copied_row_with_a_negative_zero_is_a_copy(er20: Robot) -> None:
    q = _spread(er20, 5)
    q[:, 0] = 0.0
    q[4] = q[1]
    q[4, 0] = -0.0  # the same joint value, written "-0" by some exporter
    d = np.array([900.0, 950.0, 1000.0, 1050.0, 950.0])
    with pytest.raises(DataError, match="row 6: duplicates row 3"):
        check_dataset(_dataset(q, d), er20)
