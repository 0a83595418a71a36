"""Every check of robcal.sanity exactly at its limit and one step (one ulp, or the smallest
change the data can make) either side.

The checks take the nominal tool points as an argument, so most tests hand them a cloud whose
radii are exact in floating point (six points at +-R on the axes: RMS and largest radius both
R), and readings whose median, spread and deviations are exact too; a limit is then hit
exactly, not approximately. A valid campaign of two pose clusters, whose farthest reading lies
near the bound, is the realistic case of the same limit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from robcal.errors import DataError
from robcal.io import load_robot
from robcal.io.dataset import ANGLE_UNITS, ColumnMap, Dataset
from robcal.io.pair_file import PairColumns, PairDataset
from robcal.kinematics import tool_points
from robcal.metrics import MAD_TO_SIGMA
from robcal.robot import Robot
from robcal.sanity import (
    MIN_POSES,
    SLACK_MM,
    TOO_LARGE,
    TOO_SMALL,
    check_joint_units,
    check_pair_lengths,
    check_reading_scale,
    impossible_readings,
)

JOINTS = ("j1", "j2", "j3", "j4", "j5", "j6")
UP, DOWN = np.inf, -np.inf


def _cloud(radius: float) -> np.ndarray:
    """Six tool points at +-radius on the axes: centroid 0, every radius exactly ``radius``."""
    return np.concatenate([np.eye(3), -np.eye(3)]) * radius


def _data(
    n: int,
    distance: np.ndarray | None = None,
    positions: np.ndarray | None = None,
    station: np.ndarray | None = None,
    labels: tuple[str, ...] = ("",),
    q: np.ndarray | None = None,
    joint_unit: str = "deg",
    length_unit: str = "mm",
) -> Dataset:
    d = np.zeros(0) if distance is None else np.asarray(distance, dtype=np.float64)
    st = np.zeros(n, dtype=np.intp) if station is None else station
    cols = ColumnMap(joints=JOINTS, joint_unit=joint_unit, length_unit=length_unit)
    qq = np.zeros((n, 6)) if q is None else q
    rows = np.arange(2, n + 2, dtype=np.intp)
    return Dataset("d.csv", qq, d, st, labels, rows, cols, positions=positions)


def _preimage(f: Callable[[float], float], target: float, guess: float) -> float:
    """An x within a few ulps of ``guess`` with ``f(x) == target`` exactly."""
    lo = hi = guess
    for _ in range(64):
        for x in (lo, hi):
            if f(x) == target:
                return x
        lo, hi = np.nextafter(lo, DOWN), np.nextafter(hi, UP)
    raise AssertionError(f"no exact preimage of {target!r} near {guess!r}")


def _mad_for(spread: float) -> float:
    """A MAD whose robust scale (1.4826 MAD) is exactly ``spread``."""
    return _preimage(lambda m: MAD_TO_SIGMA * m, spread, spread / MAD_TO_SIGMA)


def _spread_readings(mad: float) -> np.ndarray:
    """Six readings with median 0 and MAD exactly ``mad``."""
    return np.array([-mad, -mad, -mad, mad, mad, mad])


@pytest.fixture
def robot() -> Robot:
    return load_robot("er20_c10")


def test_the_documented_constants() -> None:
    assert (TOO_SMALL, TOO_LARGE, SLACK_MM, MIN_POSES) == (0.02, 1.5, 20.0, 5)


# --- impossible readings: farther from the median than the tool cloud's diameter ------------


def test_a_reading_exactly_a_diameter_plus_slack_away_is_possible(robot: Robot) -> None:
    points = _cloud(100.0)
    bound = 2.0 * 100.0 + SLACK_MM  # 220 mm, exact
    at = np.array([0.0, 0.0, 0.0, 0.0, 0.0, bound])  # median 0: deviation exactly the bound
    assert impossible_readings(_data(6, at), robot, points).size == 0
    beyond = at.copy()
    beyond[5] = np.nextafter(bound, UP)
    assert impossible_readings(_data(6, beyond), robot, points).tolist() == [5]
    inside = at.copy()
    inside[5] = np.nextafter(bound, DOWN)
    assert impossible_readings(_data(6, inside), robot, points).size == 0
    below = -beyond  # the other side of the median
    assert impossible_readings(_data(6, below), robot, points).tolist() == [5]


def test_a_position_exactly_a_diameter_plus_slack_away_is_possible(robot: Robot) -> None:
    points = _cloud(100.0)
    bound = 2.0 * 100.0 + SLACK_MM
    pos = np.zeros((6, 3))
    pos[4, 1] = bound  # the median position is the origin
    assert impossible_readings(_data(6, positions=pos), robot, points).size == 0
    pos[4, 1] = np.nextafter(bound, UP)
    assert impossible_readings(_data(6, positions=pos), robot, points).tolist() == [4]
    # about the median position, axis by axis, wherever the instrument's frame puts it
    shifted = np.tile([1024.0, -2048.0, 512.0], (6, 1))
    shifted[4, 1] += bound
    assert impossible_readings(_data(6, positions=shifted), robot, points).size == 0
    shifted[4, 1] = np.nextafter(shifted[4, 1], UP)
    assert impossible_readings(_data(6, positions=shifted), robot, points).tolist() == [4]


def test_impossible_readings_are_judged_per_station(robot: Robot) -> None:
    """Each station against its own median and its own poses' cloud; a station with fewer than
    MIN_POSES poses is not judged at all."""
    points = np.concatenate([_cloud(100.0), _cloud(10.0)])
    d = np.zeros(12)
    d[5] = 2.0 * 100.0 + SLACK_MM  # station A, 6 poses of radius 100: at its bound
    d[11] = 2.0 * 10.0 + SLACK_MM  # station B, radius 10: at its own (smaller) bound
    station = np.repeat(np.arange(2, dtype=np.intp), 6)
    data = _data(12, d, station=station, labels=("A", "B"))
    assert impossible_readings(data, robot, points).size == 0
    d[11] = np.nextafter(d[11], UP)
    d[5] = np.nextafter(d[5], UP)
    assert impossible_readings(_data(12, d, station=station, labels=("A", "B")), robot,
                               points).tolist() == [5, 11]  # fmt: skip
    # a station too small to judge does not stop the judging of the next one
    pts = np.concatenate([_cloud(100.0)[: MIN_POSES - 1], _cloud(100.0)])
    d = np.zeros(MIN_POSES - 1 + 6)
    d[-1] = 1e6
    station = np.repeat(np.arange(2, dtype=np.intp), [MIN_POSES - 1, 6])
    found = impossible_readings(_data(len(d), d, station=station, labels=("A", "B")), robot, pts)
    assert found.tolist() == [len(d) - 1]
    # nothing judged: an empty index array, usable as an index
    none = impossible_readings(_data(MIN_POSES - 1, np.zeros(MIN_POSES - 1)), robot, pts[:4])
    assert none.dtype == np.intp and none.size == 0
    # a station of MIN_POSES - 1 poses is skipped, one of MIN_POSES is judged
    for n, flagged in ((MIN_POSES - 1, []), (MIN_POSES, [MIN_POSES - 1])):
        pts = _cloud(100.0)[:n]
        pts = pts - pts.mean(axis=0)
        radius = float(np.max(np.linalg.norm(pts, axis=1)))
        dn = np.zeros(n)
        dn[-1] = 1e6 + 2.0 * radius
        assert impossible_readings(_data(n, dn), robot, pts).tolist() == flagged


def test_a_valid_campaign_of_two_pose_clusters_is_accepted(robot: Robot) -> None:
    """Two clusters of poses far apart and a draw-wire anchor beyond one of them, on the line
    through both: the far cluster's readings differ from the median by almost the clouds' full
    extent, and they are genuine (computed from the robot itself)."""
    rng = np.random.default_rng(4)
    mid = 0.5 * (robot.q_min + robot.q_max)
    qa = mid + np.radians([-50.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    qb = mid + np.radians([50.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    q = np.concatenate([qa + rng.normal(0, 0.01, (6, 6)), qb + rng.normal(0, 0.01, (5, 6))])
    points = tool_points(robot, q)
    ca, cb = points[:6].mean(axis=0), points[6:].mean(axis=0)
    anchor = ca - 400.0 * (cb - ca) / np.linalg.norm(cb - ca)
    d = np.linalg.norm(points - anchor, axis=1)
    data = _data(11, d, q=q)
    centre = points.mean(axis=0)
    radius = float(np.max(np.linalg.norm(points - centre, axis=1)))
    far = float(np.max(np.abs(d - np.median(d))))
    assert far > radius + SLACK_MM  # half the bound would refuse this campaign
    assert impossible_readings(data, robot).size == 0
    check_reading_scale(data, robot, np.zeros(0, dtype=np.intp))


# --- the readings' spread: a wrong length unit ------------------------------------------------


def test_a_distance_spread_exactly_at_the_physical_bound_passes(robot: Robot) -> None:
    points = _cloud(100.0)  # RMS radius exactly 100
    bound = TOO_LARGE * 100.0 + SLACK_MM  # 170 mm
    mad = _mad_for(bound)
    none = np.zeros(0, dtype=np.intp)
    check_reading_scale(_data(6, _spread_readings(mad)), robot, none, points)
    check_reading_scale(_data(6, _spread_readings(np.nextafter(mad, DOWN))), robot, none, points)
    message = r"the distances vary by 170 mm .* moves only 100 mm .*read as mm; check the column"
    with pytest.raises(DataError, match=message):
        check_reading_scale(_data(6, _spread_readings(np.nextafter(mad, UP))), robot, none,
                            points)  # fmt: skip
    with pytest.raises(DataError, match=r"read as m; try --length-unit mm, or 'units: "):
        check_reading_scale(_data(6, _spread_readings(np.nextafter(mad, UP)), length_unit="m"),
                            robot, none, points)  # fmt: skip


def test_a_distance_spread_exactly_at_the_metres_limit_passes(robot: Robot) -> None:
    points = _cloud(100.0)
    mad = _mad_for(TOO_SMALL * 100.0)  # 2 mm of spread for 100 mm of motion
    none = np.zeros(0, dtype=np.intp)
    check_reading_scale(_data(6, _spread_readings(mad)), robot, none, points)
    check_reading_scale(_data(6, _spread_readings(np.nextafter(mad, UP))), robot, none, points)
    with pytest.raises(DataError, match=r"vary by only 2 mm .*moves 100 mm.*try --length-unit m,"):
        check_reading_scale(_data(6, _spread_readings(np.nextafter(mad, DOWN))), robot, none,
                            points)  # fmt: skip
    # in metres the advice is to check the column
    with pytest.raises(DataError, match=r"read as m; check the column holds metres"):
        check_reading_scale(_data(6, _spread_readings(0.0), length_unit="m"), robot, none,
                            points)  # fmt: skip


def test_the_too_small_check_needs_the_tool_to_move_more_than_50_mm(robot: Robot) -> None:
    none = np.zeros(0, dtype=np.intp)
    flat = _data(6, np.zeros(6))
    check_reading_scale(flat, robot, none, _cloud(50.0))  # 50 mm exactly: not judged
    with pytest.raises(DataError, match="vary by only 0 mm"):
        check_reading_scale(flat, robot, none, _cloud(np.nextafter(50.0, UP)))


def test_a_station_needs_min_poses_to_be_judged(robot: Robot) -> None:
    none = np.zeros(0, dtype=np.intp)
    for n in (MIN_POSES - 1, MIN_POSES):
        pts = _cloud(100.0)[:n]
        wild = np.arange(n) * 1e6  # far beyond the tool's motion
        if n < MIN_POSES:
            check_reading_scale(_data(n, wild), robot, none, pts)
        else:
            with pytest.raises(DataError, match="the length unit looks wrong"):
                check_reading_scale(_data(n, wild), robot, none, pts)


def test_stations_are_judged_separately_and_named(robot: Robot) -> None:
    none = np.zeros(0, dtype=np.intp)
    # a station too small to judge does not stop the judging of the next one
    pts = np.concatenate([_cloud(100.0)[: MIN_POSES - 1], _cloud(100.0)])
    d = np.concatenate([np.zeros(MIN_POSES - 1), np.arange(6) * 1e6])
    station = np.repeat(np.arange(2, dtype=np.intp), [MIN_POSES - 1, 6])
    with pytest.raises(DataError, match="station 'B' vary by"):
        check_reading_scale(_data(len(d), d, station=station, labels=("A", "B")), robot, none, pts)
    points = np.concatenate([_cloud(100.0), _cloud(100.0)])
    mad = _mad_for(TOO_LARGE * 100.0 + SLACK_MM)
    d = np.concatenate([_spread_readings(mad), _spread_readings(np.nextafter(mad, UP))])
    station = np.repeat(np.arange(2, dtype=np.intp), 6)
    with pytest.raises(DataError, match="station 'B' vary by"):
        check_reading_scale(_data(12, d, station=station, labels=("A", "B")), robot, none, points)
    d[6:] = _spread_readings(0.99 * mad) + 500.0  # an offset between stations is fine
    check_reading_scale(_data(12, d, station=station, labels=("A", "B")), robot, none, points)


def test_skipped_poses_leave_the_spread(robot: Robot) -> None:
    points = np.concatenate([_cloud(100.0), [[0.0, 0.0, 0.0]]])
    mad = _mad_for(TOO_LARGE * 100.0 + SLACK_MM)
    d = np.concatenate([_spread_readings(np.nextafter(mad, UP)), [0.0]])
    with pytest.raises(DataError, match="vary by"):
        check_reading_scale(_data(7, d), robot, np.zeros(0, dtype=np.intp), points)
    # pose 6 sits at the cloud's centre and reads 0: leaving out pose 0 instead changes both
    d2 = np.concatenate([_spread_readings(mad), [1e9]])
    check_reading_scale(_data(7, d2), robot, np.array([6]), points)


@pytest.mark.parametrize("limit", ["small", "large"])
def test_a_position_cloud_exactly_at_either_ratio_limit_passes_the_rigid_frame(
    robot: Robot, limit: str
) -> None:
    """The tracker's cloud must be between TOO_SMALL and 1 / TOO_SMALL of the tool's (RMS about
    the centre), exclusive: exactly at either ratio it is refused, one ulp inside accepted."""
    none = np.zeros(0, dtype=np.intp)
    tool = 100.0
    seen = TOO_SMALL * tool if limit == "small" else tool / TOO_SMALL  # 2 mm or 5000 mm, exact
    assert seen / tool == (TOO_SMALL if limit == "small" else 1.0 / TOO_SMALL)
    inward = 1.0 + 1e-12 if limit == "small" else 1.0 - 1e-12  # a ratio a few ulps inside
    ok = _cloud(seen * inward)
    check_reading_scale(_data(6, positions=ok), robot, none, _cloud(tool))
    advice = "try --length-unit m," if limit == "small" else "check the column holds mm"
    with pytest.raises(DataError, match=rf"a tracker's frame is rigid.*read as mm; {advice}"):
        check_reading_scale(_data(6, positions=_cloud(seen)), robot, none, _cloud(tool))
    # the tool must move more than 50 mm for the ratio to be judged
    outside = _cloud(seen * 0.5 / inward**1000)  # a ratio clearly outside, for 50 mm of motion
    check_reading_scale(_data(6, positions=outside), robot, none, _cloud(50.0))
    with pytest.raises(DataError, match="rigid"):
        check_reading_scale(_data(6, positions=outside), robot, none,
                            _cloud(np.nextafter(50.0, UP)))  # fmt: skip


def test_a_position_file_in_metres_gets_the_metres_advice(robot: Robot) -> None:
    none = np.zeros(0, dtype=np.intp)
    with pytest.raises(DataError, match=r"read as m; try --length-unit mm, or 'units: "):
        check_reading_scale(_data(6, positions=_cloud(100.0 / TOO_SMALL), length_unit="m"),
                            robot, none, _cloud(100.0))  # fmt: skip
    with pytest.raises(DataError, match=r"read as m; check the column holds metres"):
        check_reading_scale(_data(6, positions=_cloud(100.0 * TOO_SMALL), length_unit="m"),
                            robot, none, _cloud(100.0))  # fmt: skip
    # too few positions are not judged, MIN_POSES are
    few = _data(MIN_POSES - 1, positions=_cloud(1e6)[: MIN_POSES - 1])
    check_reading_scale(few, robot, none, _cloud(100.0)[: MIN_POSES - 1])
    enough = _data(MIN_POSES, positions=_cloud(1e6)[:MIN_POSES])
    with pytest.raises(DataError, match="rigid"):
        check_reading_scale(enough, robot, none, _cloud(100.0)[:MIN_POSES])


def test_a_tool_that_does_not_move_is_not_judged(robot: Robot) -> None:
    """Every pose with the same nominal tool point: no spread to compare with (and no division
    by it)."""
    none = np.zeros(0, dtype=np.intp)
    still = np.zeros((6, 3))
    check_reading_scale(_data(6, positions=_cloud(100.0)), robot, none, still)
    check_reading_scale(_data(6, np.zeros(6)), robot, none, still)


def test_the_spread_check_computes_the_nominal_points_itself(robot: Robot) -> None:
    """Without ``points`` the nominal tool points at the data's joints are used."""
    rng = np.random.default_rng(2)
    q = rng.uniform(robot.q_min * 0.5, robot.q_max * 0.5, (12, 6))
    true = np.linalg.norm(tool_points(robot, q) - [1500.0, 0.0, 400.0], axis=1)
    none = np.zeros(0, dtype=np.intp)
    check_reading_scale(_data(12, true, q=q), robot, none)
    with pytest.raises(DataError, match="vary by only"):
        check_reading_scale(_data(12, true / 1000.0, q=q), robot, none)
    check_reading_scale(_data(12, positions=tool_points(robot, q), q=q), robot, none)
    with pytest.raises(DataError, match="rigid"):
        check_reading_scale(_data(12, positions=tool_points(robot, q) / 1000.0, q=q), robot, none)


# --- joint units ------------------------------------------------------------------------------


def _written(target: float, unit: str) -> float:
    """A joint value (rad) that reads back as exactly ``target`` in ``unit``."""
    k = ANGLE_UNITS[unit]
    return _preimage(lambda x: x / k, target, target * k)


def _one_joint(robot: Robot, value_rad: float, unit: str, n: int = MIN_POSES) -> Dataset:
    q = np.zeros((n, 6))
    q[0, 1] = value_rad
    return _data(n, np.ones(n), q=q, joint_unit=unit)


def test_degrees_that_never_leave_a_full_turn_look_like_radians(robot: Robot) -> None:
    limit = 2.0 * np.pi + 1e-9
    for value in (limit, np.nextafter(limit, DOWN), 1e-300):
        with pytest.raises(DataError, match=r"within \+-6.2832 .* they look like radians; add "
                                            "--joint-unit rad"):  # fmt: skip
            check_joint_units(_one_joint(robot, _written(value, "deg"), "deg"), robot)
    check_joint_units(_one_joint(robot, _written(np.nextafter(limit, UP), "deg"), "deg"), robot)
    check_joint_units(_one_joint(robot, 0.0, "deg"), robot)  # all zero: nothing to judge
    with pytest.raises(DataError) as err:
        check_joint_units(_one_joint(robot, _written(3.0, "deg"), "deg"), robot)
    assert str(err.value) == (
        "d.csv, columns j1, j2, j3, j4, j5, j6: every joint value lies within +-6.2832 (largest "
        "3) although they are read as deg: they look like radians; add --joint-unit rad (if "
        "they really are degrees, this campaign barely moves the robot)"
    )
    # negative values count by their size
    with pytest.raises(DataError, match="look like radians"):
        check_joint_units(_one_joint(robot, -_written(limit, "deg"), "deg"), robot)
    check_joint_units(_one_joint(robot, -_written(np.nextafter(limit, UP), "deg"), "deg"), robot)


def test_radians_beyond_a_full_turn_look_like_degrees(robot: Robot) -> None:
    limit = 2.0 * np.pi + 1e-9
    check_joint_units(_one_joint(robot, limit, "rad"), robot)
    with pytest.raises(DataError, match=r"more than a full turn: they look like degrees; use "
                                        "--joint-unit deg"):  # fmt: skip
        check_joint_units(_one_joint(robot, np.nextafter(limit, UP), "rad"), robot)
    with pytest.raises(DataError, match="more than a full turn"):
        check_joint_units(_one_joint(robot, -np.nextafter(limit, UP), "rad"), robot)


def test_the_radians_suspicion_needs_a_robot_that_can_turn_more_than_60_deg(
    robot: Robot,
) -> None:
    """No float reads exactly 60 deg through np.degrees (it jumps from 59.99999999999999 to
    60.00000000000001), so the limit is tested at the two floats either side of it."""
    below = float(np.radians(60.0))
    above = float(np.nextafter(below, UP))
    assert np.degrees(below) < 60.0 < np.degrees(above)
    small = _one_joint(robot, _written(3.0, "deg"), "deg")  # 3 deg at most
    for lim, refused in ((below, False), (above, True)):
        narrow = replace(robot, q_min=np.full(6, -lim), q_max=np.full(6, lim * 0.5))
        if refused:
            with pytest.raises(DataError, match="look like radians"):
                check_joint_units(small, narrow)
        else:
            check_joint_units(small, narrow)
    # the reach is the largest limit in size, min or max
    lim = float(np.radians(90.0))
    wide_min = replace(robot, q_min=np.full(6, -lim), q_max=np.full(6, 0.1))
    with pytest.raises(DataError, match="look like radians"):
        check_joint_units(small, wide_min)
    wide_max = replace(robot, q_min=np.full(6, -0.1), q_max=np.full(6, lim))
    with pytest.raises(DataError, match="look like radians"):
        check_joint_units(small, wide_max)


def test_joint_units_need_min_poses(robot: Robot) -> None:
    value = _written(3.0, "deg")
    check_joint_units(_one_joint(robot, value, "deg", MIN_POSES - 1), robot)
    with pytest.raises(DataError, match="look like radians"):
        check_joint_units(_one_joint(robot, value, "deg", MIN_POSES), robot)
    check_joint_units(_one_joint(robot, 100.0, "rad", MIN_POSES - 1), robot)
    with pytest.raises(DataError, match=r"d.csv, columns j1, j2, j3, j4, j5, j6: a joint value of "
                                        r"100 rad"):  # fmt: skip
        check_joint_units(_one_joint(robot, 100.0, "rad", MIN_POSES), robot)


# --- pair lengths -----------------------------------------------------------------------------


def _pairs(robot: Robot, nominal: float, n: int = 3) -> tuple[np.ndarray, float]:
    """Pairs of poses turned about joint 1 (vertical, through the origin) so that their tool
    points are ``nominal`` mm apart (to round-off); the configurations and the exact median."""
    q0 = 0.5 * (robot.q_min + robot.q_max)
    p0 = tool_points(robot, q0[None])[0]
    r = float(np.hypot(p0[0], p0[1]))
    turn = 2.0 * np.arcsin(nominal / (2.0 * r))
    qa = np.repeat(q0[None], n, axis=0) + np.linspace(-0.3, 0.3, n)[:, None] * [1, 0, 0, 0, 0, 0]
    qb = qa + turn * np.array([1.0, 0, 0, 0, 0, 0])
    q = np.concatenate([qa, qb])
    pts = tool_points(robot, q)
    dist = np.linalg.norm(pts[:n] - pts[n:], axis=1)
    assert np.allclose(dist, nominal, rtol=1e-9)
    return q, float(np.median(dist))


def _pair_data(q: np.ndarray, length: float, n: int = 3, unit: str = "mm") -> PairDataset:
    pairs = np.stack([np.arange(n), n + np.arange(n)], axis=1).astype(np.intp)
    return PairDataset("bar.csv", q, pairs, np.full(n, length), np.arange(2, n + 2),
                       PairColumns(length_unit=unit))  # fmt: skip


def test_pair_lengths_exactly_at_the_metres_limit_pass(robot: Robot) -> None:
    q, expected = _pairs(robot, 300.0)
    at = TOO_SMALL * expected
    check_pair_lengths(_pair_data(q, at), robot)
    check_pair_lengths(_pair_data(q, np.nextafter(at, UP)), robot)
    message = r"bar.csv, column 'length_mm': the lengths \(median 6 mm\) are far shorter .*as mm"
    with pytest.raises(DataError, match=message + "; try --length-unit m"):
        check_pair_lengths(_pair_data(q, np.nextafter(at, DOWN)), robot)


def test_pair_lengths_exactly_at_the_mm_limit_pass(robot: Robot) -> None:
    q, expected = _pairs(robot, 300.0)
    at = expected / TOO_SMALL + SLACK_MM
    check_pair_lengths(_pair_data(q, at), robot)
    check_pair_lengths(_pair_data(q, np.nextafter(at, DOWN)), robot)
    with pytest.raises(DataError, match=r"far longer .*read as m; try --length-unit mm"):
        check_pair_lengths(_pair_data(q, np.nextafter(at, UP), unit="m"), robot)


def test_the_metres_check_needs_pairs_more_than_5_mm_apart(robot: Robot) -> None:
    """Below 5 mm of nominal distance the check cannot tell (a bar is never that short); above
    it, tiny lengths are refused. The 5 mm is hit to a part in 1e9, not exactly."""
    for nominal, refused in ((5.0 * (1 - 1e-9), False), (5.0 * (1 + 1e-9), True)):
        q, expected = _pairs(robot, nominal)
        assert (expected > 5.0) == refused
        data = _pair_data(q, 1e-6)
        if refused:
            with pytest.raises(DataError, match="far shorter"):
                check_pair_lengths(data, robot)
        else:
            check_pair_lengths(data, robot)
    q, _ = _pairs(robot, 300.0, n=1)
    with pytest.raises(DataError, match="far shorter"):
        check_pair_lengths(_pair_data(q, 0.3, n=1), robot)  # one pair is judged
    empty = PairDataset("bar.csv", np.zeros((0, 6)), np.zeros((0, 2), dtype=np.intp),
                        np.zeros(0), np.zeros(0, dtype=np.intp), PairColumns())  # fmt: skip
    check_pair_lengths(empty, robot)
