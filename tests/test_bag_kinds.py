"""What a path given to ``import-bag`` is, before rosbags opens it: each kind of file or folder
that is no rosbag2 bag named in one sentence (robcal.io.bag._not_a_bag)."""

from __future__ import annotations

from pathlib import Path

import pytest

from robcal.io.bag import MCAP_MAGIC, ROS1_MAGIC, SQLITE_MAGIC, _not_a_bag


def test_folders(tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / ".hidden").write_text("x")  # hidden files do not count
    assert _not_a_bag(folder) == (
        "is an empty folder; a rosbag2 bag is a folder holding metadata.yaml and .db3 or .mcap "
        "files"
    )
    (folder / "notes.txt").write_text("x")
    assert _not_a_bag(folder) == (
        "holds no rosbag2 bag (no metadata.yaml, and 0 .db3/.mcap files); give the bag's "
        "folder, or its one .db3 or .mcap file"
    )
    (folder / "a.db3").write_bytes(SQLITE_MAGIC)
    assert _not_a_bag(folder) is None  # one storage file: rosbags may read it
    (folder / "b.mcap").write_bytes(MCAP_MAGIC)
    assert "and 2 .db3/.mcap files" in str(_not_a_bag(folder))
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}")
    assert _not_a_bag(folder) is None


def test_a_folder_of_ros1_bags(tmp_path: Path) -> None:
    folder = tmp_path / "old"
    folder.mkdir()
    for name in ("a.bag", "b.bag", "readme.txt"):
        (folder / name).write_bytes(ROS1_MAGIC)
    why = str(_not_a_bag(folder))
    assert why.startswith("holds ROS 1 bags (") and "no rosbag2 bag" in why
    assert sorted(why.split("(")[1].split(")")[0].split(", ")) == ["a.bag", "b.bag"]
    assert why.endswith("convert each with rosbags-convert (from the rosbags package)")


@pytest.mark.parametrize(
    ("content", "says"),
    [
        (ROS1_MAGIC + b"2.0\n", "is a ROS 1 bag; robcal reads ROS 2 bags (rosbag2): convert it "
         "with rosbags-convert --src {path} --dst FOLDER (from the rosbags package) and import "
         "FOLDER"),
        (SQLITE_MAGIC + b"rest", None),
        (MCAP_MAGIC + b"\r\n", None),
        (b"", "is an empty file, not a bag"),
        (b"SQLite format 2", "is not a bag: a rosbag2 bag is a folder with metadata.yaml, or its "
         ".db3 (SQLite) or .mcap file, and this file is neither"),
    ],
)  # fmt: skip
def test_files(tmp_path: Path, content: bytes, says: str | None) -> None:
    path = tmp_path / "x.db3"
    path.write_bytes(content)
    assert _not_a_bag(path) == (None if says is None else says.format(path=path))


def _result(n: int, dropped: dict[str, int]) -> object:
    import numpy as np

    from robcal.io.bag import BagImport

    return BagImport(
        path="b.db3", joints_topic="/joint_states", measure_topic="/wire",
        measure_type="std_msgs/msg/Float64", kind="length", joint_names=("a", "b"),
        q=np.zeros((n, 2)), time_s=np.arange(n, dtype=float), gap_s=np.zeros(n),
        values=np.full((n, 1), 1000.0), n_measurements=n + sum(dropped.values()),
        n_joint_states=10, dropped=dropped,
    )  # fmt: skip


def test_summaries_and_a_bag_with_nothing_paired(tmp_path: Path) -> None:
    from robcal.errors import DataError
    from robcal.io.bag import _topic_list, write_bag_csv

    assert _result(3, {}).summary() == "paired 3 of 3 measurements; dropped none"  # type: ignore[attr-defined]
    nothing = _result(0, {"before the first joint state": 2})
    with pytest.raises(DataError) as err:
        write_bag_csv(nothing, tmp_path / "o.csv")  # type: ignore[arg-type]
    assert str(err.value) == (
        "b.db3: no measurement was paired (paired 0 of 2 measurements; dropped 2: 2 before the "
        "first joint state); nothing to write"
    )
    assert not (tmp_path / "o.csv").exists()
    one = write_bag_csv(_result(1, {}), tmp_path / "one.csv")  # type: ignore[arg-type]
    assert len(one.read_text().splitlines()) == 2  # the header and the one pose
    assert _topic_list({}) == "none"
    assert (
        _topic_list({"/b": ("t2", 3), "/a": ("t1", 1)})
        == "/a (t1, 1 messages), /b (t2, 3 messages)"
    )


def test_the_written_csv_holds_each_pairs_joints_reading_time_and_gap(tmp_path: Path) -> None:
    import csv
    from dataclasses import replace

    import numpy as np

    from robcal.io.bag import write_bag_csv

    result = replace(_result(2, {}), q=np.radians([[10.0, -20.0], [30.5, 0.25]]),  # type: ignore[type-var]
                     gap_s=np.array([0.0015, 0.000250]), time_s=np.array([0.5, 1.25]),
                     values=np.array([[1000.5], [998.25]]))  # fmt: skip
    path = write_bag_csv(result, tmp_path / "w.csv")
    rows = list(csv.reader(path.open(newline="", encoding="utf-8")))
    assert rows[0] == ["j1", "j2", "distance", "time_s", "joint_gap_ms"]
    assert [[float(c) for c in r] for r in rows[1:]] == [
        [10.0, -20.0, 1000.5, 0.5, 1.5],
        [30.5, 0.25, 998.25, 1.25, 0.25],
    ]


def test_stamps_choose_the_time_source_and_say_which() -> None:
    import numpy as np

    from robcal.errors import DataError, InputError
    from robcal.io.bag import _stamps

    recv, head = [10, 20, 30], [1, 2, 3]
    t, how = _stamps(head, recv, "auto", "b", "/wire")
    assert t.tolist() == head and how == "/wire timed by its header stamps"
    t, how = _stamps(head, recv, "receive", "b", "/wire")
    assert t.tolist() == recv and how == "/wire timed by the bag's receive time (--stamps receive)"
    t, how = _stamps(None, recv, "auto", "b", "/wire")
    assert t.tolist() == recv
    assert how == "/wire timed by the bag's receive time (its messages have no header)"
    t, how = _stamps([0, 0, 0], recv, "auto", "b", "/wire")
    assert t.tolist() == recv and t.dtype == np.int64
    assert how == "/wire timed by the bag's receive time (its header stamps are all zero)"
    with pytest.raises(DataError) as err:
        _stamps(None, recv, "header", "b", "/wire")
    assert str(err.value) == "b: topic /wire has no header stamps (--stamps header)"
    for header in ([0, 5, 0], [0, 0, 0]):
        with pytest.raises(DataError) as err:
            _stamps(header, recv, "header" if header[1] == 0 else "auto", "b", "/wire")
        zeros = header.count(0)
        assert str(err.value) == (
            f"b: topic /wire: {zeros} of 3 header stamps are zero (unset); use --stamps receive "
            "to time the topic by the bag's receive time"
        )
    with pytest.raises(InputError) as err:
        _stamps(head, recv, "both", "b", "/wire")
    assert str(err.value) == "--stamps must be auto, header, receive, got 'both'"


def test_pairing_sorts_the_measurements_keeps_the_first_of_a_stamp_and_names_the_bag() -> None:
    """_paired: measurements out of time order are sorted (and counted in a note), of two at
    one stamp the first in the bag is kept, times are seconds since the first joint state, and
    a joint change below still_deg counts as still even across a long gap."""
    import numpy as np

    from robcal.io.bag import SAME_STAMP, _beyond, _paired

    s = 1_000_000_000
    tj = np.array([10 * s, 11 * s, 12 * s], dtype=np.int64)
    qj = np.radians([[0.0], [0.0], [0.01]])  # 0.01 deg across the second bracket
    tm = np.array([int(11.5 * s), int(10.5 * s), int(10.5 * s)], dtype=np.int64)
    values = np.array([[3.0], [1.0], [2.0]])
    none = np.zeros(3, dtype=bool)

    def paired(still: float) -> object:
        return _paired("b.db3", "/js", "/wire", "std_msgs/msg/Float64", "length", ["j1"], tj, qj,
                       [], tm, values, none, none, [], 5.0, still)  # fmt: skip

    moving = paired(0.001)
    assert moving.path == "b.db3" and moving.joints_topic == "/js"  # type: ignore[attr-defined]
    assert moving.measure_topic == "/wire" and moving.measure_type == "std_msgs/msg/Float64"  # type: ignore[attr-defined]
    assert moving.n_joint_states == 3 and moving.n_measurements == 3  # type: ignore[attr-defined]
    assert moving.notes[0] == (  # type: ignore[attr-defined]
        "1 measurements were out of time order in the bag; sorted by stamp"
    )
    assert moving.dropped == {SAME_STAMP: 1, _beyond(5.0): 1}  # type: ignore[attr-defined]
    assert moving.values.tolist() == [[1.0]] and moving.time_s.tolist() == [0.5]  # type: ignore[attr-defined]
    still = paired(0.02)
    assert still.values.tolist() == [[1.0], [3.0]]  # type: ignore[attr-defined]
    assert still.time_s.tolist() == [0.5, 1.5]  # type: ignore[attr-defined]
    in_order = _paired("b", "/js", "/w", "std_msgs/msg/Float64", "length", ["j1"], tj, qj, [],
                       tm[[1, 2, 0]], values, none, none, [], 5.0, 0.02)  # fmt: skip
    assert not any("out of time order" in n for n in in_order.notes)


def test_pair_at_each_limit() -> None:
    """pair(): strictly increasing joint stamps (1 ns apart is enough), one joint state is
    enough, an exact stamp has no gap, and the wrap (pi), still (still_deg) and tolerance
    limits each hold exactly at the limit and fail one step beyond."""
    import numpy as np

    from robcal.errors import InputError
    from robcal.io.bag import WRAP, _beyond, pair

    ms = 1_000_000
    with pytest.raises(InputError, match=r"^no joint states to pair with$"):
        pair(np.array([], dtype=np.int64), np.zeros((0, 1)), np.array([5]), 5.0)
    with pytest.raises(InputError, match=r"^joint-state stamps must be strictly increasing$"):
        pair(np.array([0, 0]), np.zeros((2, 1)), np.array([0]), 5.0)
    assert pair(np.array([0, 1]), np.zeros((2, 1)), np.array([1]), 5.0).index.tolist() == [0]
    one = pair(np.array([100]), np.array([[0.3]]), np.array([99, 100, 101]), 5.0)
    assert one.index.tolist() == [1] and one.q.tolist() == [[0.3]] and one.gap_s.tolist() == [0.0]

    def kept(change: float, gap_ns: int, still_deg: float = 0.001) -> list[str]:
        tj = np.array([0, 1000 * ms])
        out = pair(tj, np.array([[0.0], [change]]), np.array([gap_ns]), 5.0, still_deg)
        return ["kept"] if out.index.size else list(out.dropped)

    beyond = float(np.nextafter(np.pi, 4))
    assert kept(np.pi, 5 * ms) == ["kept"] and kept(beyond, 5 * ms) == [WRAP]
    assert kept(1.0, 5 * ms) == ["kept"] and kept(1.0, 5 * ms + 1) == [_beyond(5.0)]
    still = float(np.radians(0.001))
    assert kept(still, 500 * ms) == ["kept"]
    assert kept(float(np.nextafter(still, 1)), 500 * ms) == [_beyond(5.0)]
    # an exact stamp at the end of a wrapping bracket is no interpolation: kept, no gap
    end = pair(np.array([0, 1000 * ms]), np.array([[0.0], [4.0]]), np.array([1000 * ms]), 5.0)
    assert end.q.tolist() == [[4.0]] and end.gap_s.tolist() == [0.0]
    half = pair(np.array([0, 1000 * ms]), np.zeros((2, 1)), np.array([ms // 2]), 5.0)
    assert half.gap_s.tolist() == [5e-4]  # 0.5 ms, in s


def test_a_topic_of_another_type_names_the_types_it_may_be() -> None:
    from types import SimpleNamespace

    from robcal.errors import DataError
    from robcal.io.bag import MEASUREMENT_TYPES, _connection

    reader = SimpleNamespace(
        topics={"/imu": SimpleNamespace(msgtype="sensor_msgs/msg/Imu", msgcount=3)},
        connections=[],
    )
    with pytest.raises(DataError) as err:
        _connection(reader, "/imu", "b", "--measure", tuple(MEASUREMENT_TYPES))
    assert str(err.value) == (
        "b: topic /imu (--measure) is sensor_msgs/msg/Imu; expected "
        "geometry_msgs/msg/PointStamped or geometry_msgs/msg/PoseStamped or std_msgs/msg/Float64 "
        "or sensor_msgs/msg/Range"
    )


def test_joints_are_chosen_by_the_robots_names_and_the_notes_say_how() -> None:
    from robcal.errors import DataError
    from robcal.io.bag import _choose_joints

    first = ("shoulder_joint", "elbow_joint", "gripper")
    chosen, note = _choose_joints(first, None, 3, "b")
    assert chosen == list(first)
    assert note == (
        "joints in the message's order (shoulder_joint, elbow_joint, gripper): the robot file "
        "names none"
    )
    with pytest.raises(DataError) as err:
        _choose_joints(first, None, 2, "b")
    assert str(err.value) == (
        "b: the joint states name 3 joints (shoulder_joint, elbow_joint, gripper) but the robot "
        "has 2; give a robot file that names its joints"
    )
    chosen, note = _choose_joints(first, ["elbow", "shoulder_joint"], None, "b")
    assert chosen == ["elbow_joint", "shoulder_joint"]
    assert note == (
        "joints matched to the robot's names: j1 = elbow_joint, j2 = shoulder_joint; left out "
        "gripper (not the robot's)"
    )
    chosen, _ = _choose_joints(("wrist", "base"), ["base_joint", "wrist_joint"], None, "b")
    assert chosen == ["base", "wrist"]  # the robot's name less "_joint"
    with pytest.raises(DataError) as err:
        _choose_joints(first, ["wrist"], None, "b")
    assert str(err.value) == (
        "b: the joint states name no joint 'wrist' (the robot's); they name shoulder_joint, "
        "elbow_joint, gripper"
    )


def test_read_bags_options_are_checked_at_their_limits_before_the_bag(tmp_path: Path) -> None:
    from robcal.errors import DataError, InputError
    from robcal.io.bag import read_bag

    missing = tmp_path / "none.db3"
    for kw, says in (
        ({"tolerance_ms": -0.5}, "--tolerance-ms must be 0 or more ms, got -0.5"),
        ({"tolerance_ms": float("inf")}, "--tolerance-ms must be 0 or more ms, got inf"),
        ({"still_deg": -1e-3}, "--still-deg must be 0 or more deg, got -0.001"),
        ({"still_deg": float("nan")}, "--still-deg must be 0 or more deg, got nan"),
        ({"stamps": "bag"}, "--stamps must be auto, header, receive, got 'bag'"),
        ({"distro": "noetic"}, "--distro must be humble or jazzy, got 'noetic'"),
    ):
        with pytest.raises(InputError) as err:
            read_bag(missing, "/js", "/m", **kw)  # type: ignore[arg-type]
        assert str(err.value) == says
    for kw in ({"tolerance_ms": 0.0}, {"tolerance_ms": 0.5}, {"still_deg": 0.0}):
        with pytest.raises(DataError) as err:  # accepted: on to the (missing) bag
            read_bag(missing, "/js", "/m", **kw)  # type: ignore[arg-type]
        assert str(err.value) == (
            f"{missing}: no such bag (a rosbag2 folder, or its .db3 or .mcap file)"
        )


def _states(stamps: list[int], positions: list[list[float]], names: tuple[str, ...] = ("a", "b")):  # type: ignore[no-untyped-def]
    """A reader and typestore whose joint-state messages are the given ones (stamps in ns)."""
    from types import SimpleNamespace

    def stamp(t: int) -> SimpleNamespace:
        return SimpleNamespace(stamp=SimpleNamespace(sec=t // 10**9, nanosec=t % 10**9))

    msgs = [
        SimpleNamespace(name=list(names), position=p, header=stamp(t))
        for t, p in zip(stamps, positions, strict=True)
    ]
    conn = SimpleNamespace(msgtype="sensor_msgs/msg/JointState")
    reader = SimpleNamespace(
        messages=lambda connections: [(conn, t, m) for t, m in zip(stamps, msgs, strict=True)]
    )
    return reader, SimpleNamespace(deserialize_cdr=lambda raw, msgtype: raw)


def test_joint_states_not_finite_or_disagreeing_at_one_stamp_are_named() -> None:
    from robcal.errors import DataError
    from robcal.io.bag import _joint_states

    s = 10**9
    reader, store = _states([1 * s, 2 * s, 3 * s], [[0.0, 0.1], [0.0, float("nan")], [0.2, 0.3]])
    with pytest.raises(DataError) as err:
        _joint_states(reader, [], store, None, 2, "auto", "b", "/js")
    assert str(err.value) == "b: joint state 2 on /js holds a position that is not finite"
    reader, store = _states([1 * s, 3 * s, 3 * s], [[0.0, 0.1], [0.2, 0.3], [0.2, 0.4]])
    with pytest.raises(DataError) as err:
        _joint_states(reader, [], store, None, 2, "auto", "b", "/js")
    assert str(err.value) == (
        "b: 1 pairs of joint states on /js share a stamp but not their positions (the first at "
        "2.000000 s after the first joint state)"
    )
    reader, store = _states([3 * s, 1 * s, 3 * s], [[0.2, 0.3], [0.0, 0.1], [0.2, 0.3]])
    _, t, q, notes = _joint_states(reader, [], store, None, 2, "auto", "b", "/js")
    assert t.tolist() == [1 * s, 3 * s] and q.tolist() == [[0.0, 0.1], [0.2, 0.3]]
    assert "1 joint states were out of time order in the bag; sorted by stamp" in notes
    assert "1 joint states repeated an earlier one's stamp and positions; merged" in notes
    reader, store = _states([1 * s], [[0.0]])
    with pytest.raises(DataError) as err:
        _joint_states(reader, [], store, None, 2, "auto", "b", "/js")
    assert str(err.value) == "b: joint state 1 on /js names 2 joints but has 1 positions"
