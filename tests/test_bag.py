"""ROS 2 bags written by the tests themselves with rosbags: pairing, drops, and the round trip
to the same calibration as the CSV the bag came from."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("rosbags")
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from robcal.calibration import CalibrationOptions, calibrate
from robcal.cli import app
from robcal.errors import DataError
from robcal.io import load_robot, read_dataset, write_dataset
from robcal.io.bag import BEFORE, pair, read_bag, write_bag_csv
from robcal.io.dataset import ColumnMap
from robcal.io.pose_file import PoseColumns, read_pose_file
from robcal.simulation import SEED_ERRORS, simulate_stations

TS = get_typestore(Stores.ROS2_HUMBLE)
T0 = 1_700_000_000 * 10**9  # ns: the bag's clock, as a robot's
DT = 10_000_000  # joint states at 100 Hz
DWELL, MOVE = 30, 50  # joint-state periods standing at a pose, moving to the next
runner = CliRunner()


def _header(t: int) -> Any:
    return TS.types["std_msgs/msg/Header"](
        stamp=TS.types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9),
        frame_id="base",
    )


def _joint_state(t: int, names: Sequence[str], q: np.ndarray, stamp: int | None = None) -> bytes:
    msg = TS.types["sensor_msgs/msg/JointState"](
        header=_header(t if stamp is None else stamp), name=list(names),
        position=np.asarray(q, dtype=np.float64), velocity=np.zeros(0), effort=np.zeros(0),
    )  # fmt: skip
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _length(t: int, metres: float, kind: str) -> bytes:
    if kind == "std_msgs/msg/Float64":
        return bytes(TS.serialize_cdr(TS.types[kind](data=metres), kind))
    msg = TS.types[kind](header=_header(t), radiation_type=0, field_of_view=0.1,
                         min_range=0.05, max_range=5.0, range=metres)  # fmt: skip
    return bytes(TS.serialize_cdr(msg, kind))


def _write_bag(
    path: Path,
    joint_msgs: list[tuple[int, bytes]],
    measure_msgs: list[tuple[int, bytes]],
    measure_type: str,
    storage: StoragePlugin = StoragePlugin.SQLITE3,
) -> Path:
    with Writer(path, version=9, storage_plugin=storage) as writer:
        cj = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        cm = writer.add_connection("/measure", measure_type, typestore=TS)
        merged = [(t, cj, raw) for t, raw in joint_msgs] + [(t, cm, raw) for t, raw in
                                                          measure_msgs]  # fmt: skip
        for t, conn, raw in sorted(merged, key=lambda m: m[0]):
            writer.write(conn, int(t), raw)
    return path


def _trajectory(q_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stop and measure: stand DWELL periods at each pose, move linearly to the next in MOVE.

    Returns the joint-state stamps (ns), the joints there (rad) and the start of each dwell.
    """
    t, q, starts = [], [], []
    k = 0
    for i, pose in enumerate(q_poses):
        starts.append(T0 + k * DT)
        for _ in range(DWELL):
            t.append(T0 + k * DT)
            q.append(pose)
            k += 1
        if i + 1 < len(q_poses):
            for s in range(MOVE):
                t.append(T0 + k * DT)
                q.append(pose + (s / MOVE) * (q_poses[i + 1] - pose))
                k += 1
    return np.array(t, dtype=np.int64), np.array(q), np.array(starts, dtype=np.int64)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A simulated draw-wire campaign (the paper's errors on the ER20-C10), its CSV, and a bag of
    the same campaign with joint states at 100 Hz along a stop-and-measure trajectory."""
    folder = tmp_path_factory.mktemp("bag")
    nominal = load_robot("er20_c10")
    sim = simulate_stations(nominal, dict(SEED_ERRORS), 40, np.random.default_rng(4))
    # Round to what a CSV holds exactly, so both files carry the same numbers.
    q_deg = np.round(np.degrees(sim.q), 6)
    original = write_dataset(folder / "original.csv", np.radians(q_deg),
                             np.round(sim.measured, 6))  # fmt: skip
    data = read_dataset(original, 6)
    names = [f"joint_{k + 1}" for k in range(6)]
    t, q, starts = _trajectory(data.q)
    at = starts + 153_700_000  # inside each dwell, between joint-state stamps
    keep = np.ones(t.size, dtype=bool)
    keep[(t > at[10] - 60_000_000) & (t < at[10] + 60_000_000)] = False  # a 120 ms hole, still
    moving = starts[5] + (DWELL + 25) * DT + 3_000_000  # halfway along the move after pose 5
    keep[(t > moving - 20_000_000) & (t < moving + 20_000_000)] = False  # a hole while moving
    rows = zip(t[keep], q[keep], strict=True)
    joints = [(int(ti), _joint_state(int(ti), names, qi)) for ti, qi in rows]
    kind = "std_msgs/msg/Float64"
    measures = [(int(ti), _length(int(ti), d / 1000.0, kind)) for ti, d in
                zip(at, data.distance, strict=True)]  # fmt: skip
    measures += [(T0 - 10**9, _length(0, 1.0, kind)), (int(t[-1]) + 10**9, _length(0, 1.0, kind)),
                 (moving, _length(0, 1.0, kind))]  # fmt: skip
    bag = _write_bag(folder / "campaign", joints, measures, kind)
    return {"folder": folder, "original": original, "data": data, "bag": bag, "names": names,
            "nominal": nominal, "moving": moving, "t": t, "q": q}  # fmt: skip


def test_pairing_counts_drops_and_the_joints_at_each_measurement(campaign: dict[str, Any]) -> None:
    result = read_bag(campaign["bag"], "/joint_states", "/measure", tolerance_ms=5.0)
    assert (result.n_measurements, result.n_paired) == (43, 40)
    assert result.dropped == {BEFORE: 1, "after the last joint state": 1,
                              "beyond the 5 ms tolerance while moving": 1}  # fmt: skip
    assert result.summary() == (
        "paired 40 of 43 measurements; dropped 3: 1 before the first joint state, 1 after the "
        "last joint state, 1 beyond the 5 ms tolerance while moving"
    )
    data = campaign["data"]
    assert np.array_equal(result.q, data.q)  # standing still: the interpolation is exact
    np.testing.assert_allclose(result.values[:, 0], data.distance, rtol=1e-14)
    assert result.gap_s[10] == pytest.approx(0.0637)  # the 120 ms hole: kept, the robot stood
    assert np.all(result.gap_s[np.arange(40) != 10] == pytest.approx(0.0037))
    assert result.joint_names == tuple(campaign["names"])
    notes = " ".join(result.notes)
    assert "the robot file names none" in notes
    assert "/measure timed by the bag's receive time (its messages have no header)" in notes
    assert "/joint_states timed by its header stamps" in notes
    assert "a length in m (REP 103), written in mm" in notes


def test_interpolation_while_moving_is_exact_on_a_linear_segment() -> None:
    t = np.arange(0, 210, 10, dtype=np.int64) * 1_000_000
    rng = np.random.default_rng(0)
    q0, q1 = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6)
    q = q0 + (t[:, None] / t[-1]) * (q1 - q0)
    tm = np.array([23, 57, 120, 184], dtype=np.int64) * 1_000_000 + 1234
    pairs = pair(t, q, tm, tolerance_ms=5.0)
    np.testing.assert_allclose(pairs.q, q0 + (tm[:, None] / t[-1]) * (q1 - q0), atol=1e-12)
    assert pairs.dropped == {}
    # a wide hole: beyond the tolerance while moving, but not when the joints stand still
    sparse = t[::5]
    assert pair(sparse, q[::5], tm, 5.0).dropped == {"beyond the 5 ms tolerance while moving": 4}
    still = pair(sparse, np.repeat(q0[None], sparse.size, 0), tm, 5.0)
    assert still.index.tolist() == [0, 1, 2, 3] and np.array_equal(still.q[2], q0)
    assert pair(t, q, np.array([t[-1] + 1]), 5.0).dropped == {"after the last joint state": 1}


@pytest.mark.slow
def test_a_bag_round_trips_to_the_same_calibration_as_the_csv_it_came_from(
    campaign: dict[str, Any],
) -> None:
    folder = campaign["folder"]
    cli = runner.invoke(app, ["import-bag", str(campaign["bag"]), "--joints", "/joint_states",
                              "--measure", "/measure", "--tolerance-ms", "5", "--robot",
                              "er20_c10", "--out", str(folder / "from_bag.csv")])  # fmt: skip
    assert cli.exit_code == 0, cli.output
    assert "paired 40 of 43 measurements; dropped 3: 1 before the first joint state" in cli.output
    assert "robcal calibrate --robot er20_c10 --data" in cli.output
    from_bag = read_dataset(folder / "from_bag.csv", 6)
    original = campaign["data"]
    assert set(from_bag.ignored) == {"time_s", "joint_gap_ms"}
    assert np.array_equal(from_bag.q, original.q)
    assert np.array_equal(from_bag.distance, original.distance)
    assert np.all(np.diff(from_bag.others["time_s"].astype(float)) > 0)
    opts = CalibrationOptions(curve=False, split="blocked")
    a = calibrate(campaign["nominal"], original, opts)
    b = calibrate(campaign["nominal"], from_bag, opts)
    np.testing.assert_allclose(b.estimate.full, a.estimate.full, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.validation.after, a.validation.after, rtol=0, atol=1e-9)


def _points_bag(path: Path, storage: StoragePlugin, stamp_header: bool) -> tuple[Path, Any]:
    """A UR5 with ROS driver joint names in a shuffled order plus a gripper joint; tracker points
    (or 6D poses) at joint-state stamps."""
    ur5 = load_robot("ur5")
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, size=(8, 6))
    names = [f"{n}_joint" for n in ur5.joint_names]
    order = [3, 0, 5, "gripper", 1, 4, 2]
    msg_names = [names[i] if isinstance(i, int) else "gripper_finger" for i in order]
    joints, points, poses = [], [], []
    for k, qk in enumerate(q):
        t = T0 + k * 100 * DT
        values = [qk[i] if isinstance(i, int) else 0.01 for i in order]
        joints.append((t, _joint_state(t, msg_names, np.array(values),
                                       stamp=t if stamp_header else 0)))  # fmt: skip
        point = TS.types["geometry_msgs/msg/Point"](x=0.1 * k, y=-0.2, z=1.5)
        header = _header(t if stamp_header else 0)
        points.append((t, bytes(TS.serialize_cdr(
            TS.types["geometry_msgs/msg/PointStamped"](header=header, point=point),
            "geometry_msgs/msg/PointStamped"))))  # fmt: skip
        quat = TS.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(k / 10),
                                                        w=np.cos(k / 10))  # fmt: skip
        pose = TS.types["geometry_msgs/msg/Pose"](position=point, orientation=quat)
        poses.append((t, bytes(TS.serialize_cdr(
            TS.types["geometry_msgs/msg/PoseStamped"](header=header, pose=pose),
            "geometry_msgs/msg/PoseStamped"))))  # fmt: skip
    _write_bag(path / "points", joints, points, "geometry_msgs/msg/PointStamped", storage)
    _write_bag(path / "poses", joints, poses, "geometry_msgs/msg/PoseStamped", storage)
    return path, q


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_points_and_poses_in_mm_joints_in_the_robot_order(
    tmp_path: Path, storage: StoragePlugin
) -> None:
    folder, q = _points_bag(tmp_path, storage, stamp_header=False)
    ur5 = load_robot("ur5")
    result = read_bag(folder / "points", "/joint_states", "/measure",
                      joint_names=ur5.joint_names)  # fmt: skip
    assert result.n_paired == 8 and result.dropped == {}
    assert np.array_equal(result.q, q)
    np.testing.assert_allclose(result.values[3], [300.0, -200.0, 1500.0], atol=1e-9)
    notes = " ".join(result.notes)
    assert "j1 = shoulder_pan_joint" in notes and "left out gripper_finger" in notes
    assert "timed by the bag's receive time (its header stamps are all zero)" in notes
    write_bag_csv(result, tmp_path / "points.csv")
    data = read_dataset(tmp_path / "points.csv", 6, ColumnMap(position=("x_mm", "y_mm", "z_mm")))
    np.testing.assert_allclose(data.positions[3], [300.0, -200.0, 1500.0], atol=1e-9)
    poses = read_bag(folder / "poses", "/joint_states", "/measure", joint_names=ur5.joint_names)
    write_bag_csv(poses, tmp_path / "poses.csv")
    six = read_pose_file(tmp_path / "poses.csv", 6, PoseColumns("quat-xyzw", 0.02, 0.01))
    angle = np.arctan2(six.rotations[:, 1, 0], six.rotations[:, 0, 0])
    np.testing.assert_allclose(angle, 2 * np.arange(8) / 10, atol=1e-12)


def test_a_missing_topic_lists_the_bags_topics_and_exits_2(tmp_path: Path) -> None:
    folder, _ = _points_bag(tmp_path, StoragePlugin.SQLITE3, stamp_header=True)
    args = ["--measure", "/measure", "--out", str(tmp_path / "x.csv")]
    cli = runner.invoke(app, ["import-bag", str(folder / "points"), "--joints", "/joints", *args])
    assert cli.exit_code == 2
    line = cli.output.strip()
    assert "\n" not in line
    assert ("no topic '/joints' (--joints); the bag has /joint_states "
            "(sensor_msgs/msg/JointState, 8 messages), /measure "
            "(geometry_msgs/msg/PointStamped, 8 messages)") in line  # fmt: skip
    with pytest.raises(DataError, match=r"topic /measure .--joints. is geometry_msgs/msg/Point"):
        read_bag(folder / "points", "/measure", "/measure")
    with pytest.raises(DataError, match="the joint states name no joint 'elbow_x'"):
        read_bag(folder / "points", "/joint_states", "/measure", joint_names=["elbow_x", "elbow"])
    with pytest.raises(DataError, match=r"the joint states name 7 joints .* robot has 6"):
        read_bag(folder / "points", "/joint_states", "/measure", n_joints=6)
    assert not (tmp_path / "x.csv").exists()


def test_bad_joint_states_and_readings_are_errors_or_counted_drops(tmp_path: Path) -> None:
    names = ["a", "b"]
    kind = "sensor_msgs/msg/Range"
    joints = [(T0 + k * DT, _joint_state(T0 + k * DT, names, np.array([0.1 * k, 0.0])))
              for k in range(10)]  # fmt: skip
    # a message naming other joints
    renamed = [*joints[:5], (T0 + 5 * DT + 1, _joint_state(T0 + 5 * DT + 1, ["a", "c"],
                                                            np.zeros(2)))]  # fmt: skip
    _write_bag(tmp_path / "renamed", renamed, [(T0 + 2 * DT, _length(T0 + 2 * DT, 1.0, kind))],
               kind)  # fmt: skip
    with pytest.raises(DataError, match="joint state 6 on /joint_states names a, c, without b"):
        read_bag(tmp_path / "renamed", "/joint_states", "/measure")
    # two joint states at one stamp that disagree
    clash = [*joints, (T0 + 3 * DT, _joint_state(T0 + 3 * DT, names, np.array([9.0, 9.0])))]
    _write_bag(tmp_path / "clash", clash, [(T0 + 2 * DT, _length(T0 + 2 * DT, 1.0, kind))], kind)
    with pytest.raises(DataError, match="1 pairs of joint states on /joint_states share a stamp"):
        read_bag(tmp_path / "clash", "/joint_states", "/measure")
    # header stamps out of receive order, a repeated joint state, readings out of range or
    # repeated: sorted, merged, counted
    late = [(t + (3 * DT if k == 4 else 0), raw) for k, (t, raw) in enumerate(joints)]
    late.append((T0 + 9 * DT + 5, joints[9][1]))
    readings = [(T0 + k * DT + 2_000_000, _length(T0 + k * DT + 2_000_000, r, kind))
                for k, r in enumerate([1.0, 9.0, 1.2, 0.01, 1.3])]  # fmt: skip
    readings.append((T0 + 4 * DT + 3_000_000, _length(T0 + 4 * DT + 2_000_000, 1.4, kind)))
    _write_bag(tmp_path / "messy", late, readings, kind)
    result = read_bag(tmp_path / "messy", "/joint_states", "/measure")
    assert result.dropped == {"outside the Range message's own min_range..max_range": 2,
                              "at the stamp of an earlier measurement": 1}  # fmt: skip
    np.testing.assert_allclose(result.values[:, 0], [1000.0, 1200.0, 1300.0])
    np.testing.assert_allclose(result.q[:, 0], [0.02, 0.22, 0.42], atol=1e-12)
    notes = " ".join(result.notes)
    assert "1 joint states were out of time order in the bag; sorted by stamp" in notes
    assert "1 joint states repeated an earlier one's stamp and positions; merged" in notes
