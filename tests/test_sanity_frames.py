"""robcal.sanity's frame and column-order checks at their limits: the poses they need, the
stations they fit, the misfits they compare (``check_handedness``, ``check_joint_order``).

The readings are exact (no noise) from the nominal robot, so a fit that sees the joints in the
right order leaves residuals at round-off and one that sees them reversed is millimetres off.
"""

from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import DataError
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap, Dataset
from robcal.kinematics import tool_points
from robcal.robot import Robot
from robcal.sanity import (
    MIN_POSES,
    _distance_misfit,
    _rigid_misfit,
    check_handedness,
    check_joint_order,
)

JOINTS = ("j1", "j2", "j3", "j4", "j5", "j6")
ANCHORS = np.array([[1200.0, -400.0, 300.0], [-300.0, 1100.0, -200.0], [400.0, 400.0, 1500.0]])


def _q(robot: Robot, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.q_min, -2.5), np.minimum(robot.q_max, 2.5)
    return rng.uniform(lo, hi, (n, robot.n_joints))


def _distances(robot: Robot, q: np.ndarray, station: np.ndarray, offset: float = 0.0) -> np.ndarray:
    p = tool_points(robot, q)
    return np.linalg.norm(p - ANCHORS[station], axis=1) + offset


def _dataset(
    q: np.ndarray,
    distance: np.ndarray | None = None,
    station: np.ndarray | None = None,
    positions: np.ndarray | None = None,
) -> Dataset:
    n, j = q.shape
    st = np.zeros(n, dtype=np.intp) if station is None else station
    d = np.zeros(0) if distance is None else distance
    cols = ColumnMap(joints=JOINTS[:j], position=("x", "y", "z") if positions is not None else None)
    rows = np.arange(2, n + 2, dtype=np.intp)
    return Dataset("d.csv", q, d, st, ("A", "B", "C"), rows, cols, positions=positions)


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return load_robot("ur5")  # +-360 deg limits: reversed columns are inside them


def _reversed(robot: Robot, n: int, station: np.ndarray | None = None) -> Dataset:
    """Readings of poses ``q`` written with the joint columns in reverse order."""
    q = _q(robot, n)
    st = np.zeros(n, dtype=np.intp) if station is None else station
    return _dataset(q[:, ::-1].copy(), _distances(robot, q, st), st)


def test_reversed_columns_are_named_from_twice_the_fewest_poses(ur5: Robot) -> None:
    with pytest.raises(DataError, match="the joint columns look reversed"):
        check_joint_order(_reversed(ur5, 2 * MIN_POSES), ur5)
    check_joint_order(_reversed(ur5, 2 * MIN_POSES - 1), ur5)  # too few to judge


def test_reversed_columns_of_a_two_joint_robot_are_named() -> None:
    two = Robot(
        name="pan-tilt", alpha=np.array([0.0, np.pi / 2]), a=np.array([0.0, 50.0]),
        theta=np.zeros(2), d=np.array([300.0, 0.0]), q_min=np.full(2, -np.pi),
        q_max=np.full(2, np.pi), tool=np.array([400.0, 0.0, 100.0]),
    )  # fmt: skip
    with pytest.raises(DataError, match=r"--joints j2,j1"):
        check_joint_order(_reversed(two, 40), two)


def test_each_station_with_enough_poses_is_fitted(ur5: Robot) -> None:
    # five poses at each of two stations: both fitted (anchor and offset from five each)
    station = np.repeat(np.arange(2, dtype=np.intp), MIN_POSES)
    with pytest.raises(DataError, match="reversed"):
        check_joint_order(_reversed(ur5, 2 * MIN_POSES, station), ur5)
    # a first station too small to fit is passed over, the next one still fitted
    station = np.r_[np.zeros(3, dtype=np.intp), np.ones(20, dtype=np.intp)]
    with pytest.raises(DataError, match="reversed"):
        check_joint_order(_reversed(ur5, 23, station), ur5)


def test_no_station_with_enough_poses_means_no_verdict(ur5: Robot) -> None:
    station = np.arange(12, dtype=np.intp) % 3  # four poses at each of three stations
    check_joint_order(_reversed(ur5, 12, station), ur5)


def test_the_distance_misfit_is_zero_for_exact_readings_with_an_offset(ur5: Robot) -> None:
    q = _q(ur5, 30)
    st = np.zeros(30, dtype=np.intp)
    p = tool_points(ur5, q)
    assert _distance_misfit(p, _distances(ur5, q, st, offset=250.0), st) < 1e-6
    assert _distance_misfit(p, _distances(ur5, q, st, offset=-250.0), st) < 1e-6
    # five poses per station are enough; the median of the absolute residuals is reported
    noisy = _distances(ur5, q, st) + np.random.default_rng(1).normal(0.0, 1.0, 30)
    assert 0.2 < _distance_misfit(p[:MIN_POSES], noisy[:MIN_POSES], st[:MIN_POSES]) < 3.0


def test_the_rigid_misfit_is_the_median_distance_per_point() -> None:
    cloud = np.concatenate([np.eye(3), -np.eye(3)]) * 100.0
    # a cloud 1.5 times larger: the best rotation is the identity, each point 50 mm off
    assert _rigid_misfit(cloud, 1.5 * cloud, mirror=False) == pytest.approx(50.0, rel=1e-12)
    # moved and turned: fitted exactly, whatever the translation
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved = cloud @ turn.T + np.array([3000.0, -2000.0, 500.0])
    assert _rigid_misfit(cloud, moved, mirror=False) < 1e-9


def test_a_mirrored_frame_is_named_from_the_fewest_poses(ur5: Robot) -> None:
    q = _q(ur5, 40)
    p = tool_points(ur5, q) * np.array([1.0, -1.0, 1.0]) + np.array([1500.0, -300.0, 200.0])
    with pytest.raises(DataError, match="left-handed"):
        check_handedness(_dataset(q[:MIN_POSES], positions=p[:MIN_POSES]), ur5)
    check_handedness(_dataset(q[: MIN_POSES - 1], positions=p[: MIN_POSES - 1]), ur5)
    check_handedness(_dataset(q, positions=tool_points(ur5, q) + 1000.0), ur5)  # proper


def test_reversed_tracker_columns_are_named(ur5: Robot) -> None:
    q = _q(ur5, 30)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    p = tool_points(ur5, q) @ turn.T + np.array([2000.0, 500.0, -100.0])
    check_joint_order(_dataset(q, positions=p), ur5)  # as written: fine
    with pytest.raises(DataError, match=r"--joints j6,j5,j4,j3,j2,j1"):
        check_joint_order(_dataset(q[:, ::-1].copy(), positions=p), ur5)


@pytest.mark.parametrize("side", ["min", "max"])
def test_reversed_columns_are_judged_only_inside_the_limits(ur5: Robot, side: str) -> None:
    """Read in reverse order, the joints must lie within the limits (1e-12 rad of slack): a
    pose exactly at the slack is inside, one ulp beyond it is not, and nothing is said."""
    n = 30
    q = _q(ur5, n)
    st = np.zeros(n, dtype=np.intp)
    bound = ur5.q_min[2] - 1e-12 if side == "min" else ur5.q_max[2] + 1e-12
    beyond = np.nextafter(bound, -np.inf if side == "min" else np.inf)
    for value, named in ((bound, True), (beyond, False), (bound * (1 + 1e-9), False)):
        qq = q.copy()
        qq[0, 2] = value
        data = _dataset(qq[:, ::-1].copy(), _distances(ur5, qq, st), st)
        if named:
            with pytest.raises(DataError, match="reversed"):
                check_joint_order(data, ur5)
        else:
            check_joint_order(data, ur5)
    for limit in (ur5.q_min[2], ur5.q_max[2]):  # exactly at a limit: inside
        qq = q.copy()
        qq[0, 2] = limit
        with pytest.raises(DataError, match="reversed"):
            check_joint_order(_dataset(qq[:, ::-1].copy(), _distances(ur5, qq, st), st), ur5)


def _boundary_pair(written: float, reversed_: float) -> tuple[float, float]:
    """MUCH_BETTER values with ``reversed_ * m == written`` exactly and one ulp above."""
    m = written / reversed_
    for _ in range(64):
        if reversed_ * m == written:
            return m, np.nextafter(m, np.inf)
        m = np.nextafter(m, np.inf if reversed_ * m < written else -np.inf)
    raise AssertionError("no exact factor")


def test_joint_order_verdict_at_its_two_limits(ur5: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    import robcal.sanity as sanity

    n = 30
    q = _q(ur5, n)
    st = np.zeros(n, dtype=np.intp)
    d = _distances(ur5, q, st) + np.random.default_rng(2).normal(0.0, 0.5, n)
    data = _dataset(q[:, ::-1].copy(), d, st)
    written = _distance_misfit(tool_points(ur5, data.q), d, st)
    reversed_ = _distance_misfit(tool_points(ur5, q), d, st)
    assert written > 10 * sanity.MUCH_BETTER * reversed_
    monkeypatch.setattr(sanity, "BAD_FIT_MM", written)  # as bad as allowed: no verdict
    check_joint_order(data, ur5)
    monkeypatch.setattr(sanity, "BAD_FIT_MM", np.nextafter(written, -np.inf))
    with pytest.raises(DataError, match="reversed"):
        check_joint_order(data, ur5)
    at, above = _boundary_pair(written, reversed_)
    monkeypatch.setattr(sanity, "MUCH_BETTER", at)  # exactly that much better: not enough
    check_joint_order(data, ur5)
    monkeypatch.setattr(sanity, "MUCH_BETTER", np.nextafter(at, -np.inf))
    with pytest.raises(DataError, match="reversed"):
        check_joint_order(data, ur5)
    assert above > at


def test_a_small_robot_read_backwards_fits_well_enough_to_say_nothing() -> None:
    tiny = Robot(
        name="tiny", alpha=np.array([0.0, np.pi / 2]), a=np.array([0.0, 0.5]),
        theta=np.zeros(2), d=np.array([3.0, 0.0]), q_min=np.full(2, -np.pi),
        q_max=np.full(2, np.pi), tool=np.array([4.0, 0.0, 1.0]),
    )  # fmt: skip
    data = _reversed(tiny, 40)
    assert _distance_misfit(tool_points(tiny, data.q), data.distance, data.station) < 5.0
    check_joint_order(data, tiny)  # reversed, but every fit is within BAD_FIT_MM


def test_handedness_verdict_at_its_two_limits(ur5: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    import robcal.sanity as sanity

    q = _q(ur5, 40)
    p = tool_points(ur5, q) * np.array([1.0, -1.0, 1.0]) + 300.0
    p += np.random.default_rng(3).normal(0.0, 0.3, p.shape)
    data = _dataset(q, positions=p)
    rotated = _rigid_misfit(tool_points(ur5, q), p, mirror=False)
    mirrored = _rigid_misfit(tool_points(ur5, q), p, mirror=True)
    assert rotated > 10 * sanity.MUCH_BETTER * mirrored
    monkeypatch.setattr(sanity, "BAD_FIT_MM", rotated)
    check_handedness(data, ur5)
    monkeypatch.setattr(sanity, "BAD_FIT_MM", np.nextafter(rotated, -np.inf))
    with pytest.raises(DataError, match="left-handed"):
        check_handedness(data, ur5)
    at, _ = _boundary_pair(rotated, mirrored)
    monkeypatch.setattr(sanity, "MUCH_BETTER", at)
    check_handedness(data, ur5)
    monkeypatch.setattr(sanity, "MUCH_BETTER", np.nextafter(at, -np.inf))
    with pytest.raises(DataError, match="left-handed"):
        check_handedness(data, ur5)


def test_the_two_messages_word_for_word(ur5: Robot) -> None:
    q = _q(ur5, 40)
    p = tool_points(ur5, q) * np.array([1.0, -1.0, 1.0])
    data = _dataset(q, positions=p)
    rotated = _rigid_misfit(tool_points(ur5, q), p, mirror=False)
    mirrored = _rigid_misfit(tool_points(ur5, q), p, mirror=True)
    with pytest.raises(DataError) as err:
        check_handedness(data, ur5)
    assert str(err.value) == (
        f"d.csv, columns x, y, z: the measured positions are a mirror image of the nominal tool "
        f"points (through a reflection they fit to {mirrored:.3g} mm, median; through any "
        f"rotation to {rotated:.3g} mm): the tracker frame is left-handed; flip the sign of one "
        "axis (e.g. y) or export the positions in a right-handed frame"
    )
    back = _reversed(ur5, 30)
    written = _distance_misfit(tool_points(ur5, back.q), back.distance, back.station)
    right = _distance_misfit(tool_points(ur5, back.q[:, ::-1]), back.distance, back.station)
    with pytest.raises(DataError) as err:
        check_joint_order(back, ur5)
    assert str(err.value) == (
        "d.csv, columns j1, j2, j3, j4, j5, j6: the joint columns look reversed: read in reverse "
        f"order they fit the readings to {right:.3g} mm (median), as written to {written:.3g} "
        "mm; if joint 1 is in column 'j6', name the columns in joint order with --joints "
        "j6,j5,j4,j3,j2,j1"
    )
