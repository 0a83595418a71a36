"""ROS 2 bags: joint states paired with measurements, into a file ``robcal calibrate`` reads.

A bag (a rosbag2 folder, sqlite3 or mcap storage, read with ``rosbags``; no ROS installation)
holds a joint-state topic (``sensor_msgs/msg/JointState``: ``name[]``, ``position[]`` in rad) and
a measurement topic:

- ``geometry_msgs/msg/PointStamped``: a tracker point; metres in ROS (REP 103), written in mm as
  ``x_mm, y_mm, z_mm``;
- ``geometry_msgs/msg/PoseStamped``: a 6D probe; the position in mm as above and the quaternion
  as ``qx, qy, qz, qw`` (read it with :mod:`robcal.io.pose_file`, convention ``quat-xyzw``);
- ``std_msgs/msg/Float64`` or ``sensor_msgs/msg/Range``: a draw-wire length in metres, written
  in mm as ``distance``. A ``Range`` outside its own ``min_range..max_range`` is no reading.

**Time.** A message is timed by its header stamp when its type has one and the topic's stamps
are not all zero (unset), else by the bag's receive time; :attr:`BagImport.notes` says which.
Joint states out of time order are sorted (counted in a note); two at the same stamp are
merged when they agree and refused when they do not.

**Pairing.** A measurement at time ``t`` gets the joints interpolated linearly between the two
joint states bracketing ``t`` (those of a state stamped exactly ``t`` if there is one). It is
dropped, and counted with its reason, when it lies before the first or after the last joint
state, or when the nearer bracketing state is farther than the tolerance in time *while the
robot moves*: the robot counts as still across a bracket when no joint differs between the two
states by more than ``still_deg`` (default :data:`STILL_DEG`), and then interpolating across a
longer gap cannot err by more than that angle. A bracket across which a joint turns by more than
180 deg (a continuous joint wrapping) is dropped too.

**Joint order.** With the robot's joint names, each robot joint takes the message's joint of the
same name (or that name plus ``_joint``, as ROS drivers call them); joints the robot lacks are
left out and named. Without names, the first message's order is kept. Every message must name
the joints chosen; one that does not is an error naming it.

Nothing here prints; :func:`read_bag` returns the pairs, the counts and the notes.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError, InputError
from robcal.outputs import output_file

FloatArray = NDArray[np.float64]

JOINT_STATE = "sensor_msgs/msg/JointState"
#: Measurement message types and what they measure.
MEASUREMENT_TYPES = {
    "geometry_msgs/msg/PointStamped": "point",
    "geometry_msgs/msg/PoseStamped": "pose",
    "std_msgs/msg/Float64": "length",
    "sensor_msgs/msg/Range": "length",
}
#: The columns written for each kind of measurement (mm; the quaternion is unitless).
COLUMNS = {
    "point": ("x_mm", "y_mm", "z_mm"),
    "pose": ("x_mm", "y_mm", "z_mm", "qx", "qy", "qz", "qw"),
    "length": ("distance",),
}
#: ROS distributions whose message types robcal reads with rosbags' typestores.
DISTROS = ("humble", "jazzy")
STAMPS = ("auto", "header", "receive")
#: Largest joint change (deg) across a bracket for which the robot counts as still.
STILL_DEG = 0.001

BEFORE = "before the first joint state"
AFTER = "after the last joint state"
WRAP = "a joint turns more than 180 deg between the bracketing joint states"
NOT_FINITE = "not a finite number"
OUT_OF_RANGE = "outside the Range message's own min_range..max_range"
SAME_STAMP = "at the stamp of an earlier measurement"


def _beyond(tolerance_ms: float) -> str:
    return f"beyond the {tolerance_ms:g} ms tolerance while moving"


@dataclass(frozen=True)
class Pairs:
    """Measurements paired with interpolated joints (:func:`pair`).

    Attributes
    ----------
    index : array (n,) of int
        The paired measurements' indices.
    q : array (n, n_joints)
        Their joints (rad).
    gap_s : array (n,)
        Time from each to its nearer bracketing joint state (s; 0 for an exact stamp).
    dropped : dict of str to int
        Reason -> how many measurements were dropped for it (only reasons that occurred).
    """

    index: NDArray[np.intp]
    q: FloatArray
    gap_s: FloatArray
    dropped: dict[str, int]


def pair(
    t_joints: NDArray[np.int64],
    q_joints: FloatArray,
    t_measure: NDArray[np.int64],
    tolerance_ms: float,
    still_deg: float = STILL_DEG,
) -> Pairs:
    """Pair each measurement with the joints interpolated at its time.

    Parameters
    ----------
    t_joints : array (m,) of int
        Joint-state stamps (ns), strictly increasing.
    q_joints : array (m, n_joints)
        Joint positions (rad).
    t_measure : array (k,) of int
        Measurement stamps (ns).
    tolerance_ms : float
        Largest time to the nearer bracketing joint state while the robot moves (ms).
    still_deg : float
        Largest joint change across a bracket for which the robot counts as still (deg).

    Returns
    -------
    Pairs
    """
    tj = np.asarray(t_joints, dtype=np.int64)
    qj = np.asarray(q_joints, dtype=np.float64)
    tm = np.asarray(t_measure, dtype=np.int64)
    if tj.size == 0:
        raise InputError("no joint states to pair with")
    if np.any(np.diff(tj) <= 0):
        raise InputError("joint-state stamps must be strictly increasing")
    idx = np.searchsorted(tj, tm, side="left")
    inside = idx < tj.size
    exact = inside & (tj[np.minimum(idx, tj.size - 1)] == tm)
    before = tm < tj[0]
    after = tm > tj[-1]
    between = ~(exact | before | after)
    i1 = np.clip(idx, 1, tj.size - 1)
    i0 = i1 - 1
    gap = np.where(exact, 0, np.minimum(tm - tj[i0], tj[i1] - tm))
    change = np.max(np.abs(qj[i1] - qj[i0]), axis=1) if tj.size > 1 else np.zeros(tm.size)
    wrap = between & (change > np.pi)
    moving = change > np.radians(still_deg)
    beyond = between & ~wrap & moving & (gap > tolerance_ms * 1e6)
    keep = exact | (between & ~wrap & ~beyond)
    w = (tm - tj[i0]).astype(np.float64) / np.maximum(tj[i1] - tj[i0], 1).astype(np.float64)
    q = qj[i0] + w[:, None] * (qj[i1] - qj[i0])
    q[exact] = qj[np.minimum(idx, tj.size - 1)][exact]
    counts = ((BEFORE, before), (AFTER, after), (_beyond(tolerance_ms), beyond), (WRAP, wrap))
    dropped = {reason: int(mask.sum()) for reason, mask in counts if mask.any()}
    index = np.flatnonzero(keep).astype(np.intp)
    return Pairs(index, q[keep], gap[keep].astype(np.float64) / 1e9, dropped)


@dataclass(frozen=True)
class BagImport:
    """What :func:`read_bag` found and paired.

    Attributes
    ----------
    path : str
    joints_topic, measure_topic : str
    measure_type : str
        The measurement topic's message type.
    kind : {"point", "pose", "length"}
    joint_names : tuple of str
        The message's joint names, in the order of the columns of ``q``.
    q : array (n, n_joints)
        Interpolated joints of each paired measurement (rad).
    time_s : array (n,)
        Each paired measurement's time (s since the first joint state).
    gap_s : array (n,)
        Time to the nearer bracketing joint state (s).
    values : array (n, k)
        The readings in mm (and the quaternion ``qx, qy, qz, qw`` of a pose), columns
        :data:`COLUMNS` ``[kind]``.
    n_measurements : int
        Measurement messages in the bag.
    n_joint_states : int
    dropped : dict of str to int
        Reason -> number of measurements dropped for it.
    notes : list of str
        What was assumed: units, time source, joint order, sorting, merged duplicates.
    """

    path: str
    joints_topic: str
    measure_topic: str
    measure_type: str
    kind: str
    joint_names: tuple[str, ...]
    q: FloatArray
    time_s: FloatArray
    gap_s: FloatArray
    values: FloatArray
    n_measurements: int
    n_joint_states: int
    dropped: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def n_paired(self) -> int:
        """Number of measurements paired with joints."""
        return int(self.q.shape[0])

    @property
    def columns(self) -> tuple[str, ...]:
        """The reading columns written."""
        return COLUMNS[self.kind]

    def summary(self) -> str:
        """``paired N of M measurements; dropped K: a before the first joint state, ...``."""
        n_drop = sum(self.dropped.values())
        head = f"paired {self.n_paired} of {self.n_measurements} measurements"
        if not n_drop:
            return head + "; dropped none"
        why = ", ".join(f"{n} {reason}" for reason, n in self.dropped.items())
        return f"{head}; dropped {n_drop}: {why}"


#: The first bytes of the files a bag may be: rosbag2's storages, and a ROS 1 bag.
SQLITE_MAGIC = b"SQLite format 3\x00"
MCAP_MAGIC = b"\x89MCAP"
ROS1_MAGIC = b"#ROSBAG V"


def _not_a_bag(path: Path) -> str | None:
    """Why ``path`` is no rosbag2 bag, in one sentence, or None when it may be one: a ROS 1 bag,
    an empty folder or one without bag files, a file of another kind."""
    ros1 = ("is a ROS 1 bag; robcal reads ROS 2 bags (rosbag2): convert it with rosbags-convert "
            f"--src {path} --dst FOLDER (from the rosbags package) and import FOLDER")  # fmt: skip
    if path.is_dir():
        files = [f for f in path.iterdir() if not f.name.startswith(".")]
        if not files:
            return ("is an empty folder; a rosbag2 bag is a folder holding metadata.yaml and "
                    ".db3 or .mcap files")  # fmt: skip
        if any(f.name == "metadata.yaml" for f in files):
            return None
        stores = [f for f in files if f.suffix in (".db3", ".mcap")]
        if len(stores) == 1:
            return None
        if any(f.suffix == ".bag" for f in files):
            old = ", ".join(f.name for f in files if f.suffix == ".bag")
            return (f"holds ROS 1 bags ({old}) and no rosbag2 bag; robcal reads ROS 2 bags: "
                    "convert each with rosbags-convert (from the rosbags package)")  # fmt: skip
        return (f"holds no rosbag2 bag (no metadata.yaml, and {len(stores)} .db3/.mcap files); "
                "give the bag's folder, or its one .db3 or .mcap file")  # fmt: skip
    with path.open("rb") as f:
        head = f.read(16)
    if head.startswith(ROS1_MAGIC):
        return ros1
    if head.startswith(SQLITE_MAGIC) or head.startswith(MCAP_MAGIC):
        return None
    if not head:
        return "is an empty file, not a bag"
    return ("is not a bag: a rosbag2 bag is a folder with metadata.yaml, or its .db3 (SQLite) "
            "or .mcap file, and this file is neither")  # fmt: skip


def _open(path: Path) -> Any:
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise DataError(f"{path}: no such bag (a rosbag2 folder, or its .db3 or .mcap file)")
    why = _not_a_bag(path)
    if why is not None:
        raise DataError(f"{path} {why}")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags' own message, on one line
        raise DataError(f"{path}: cannot read the bag ({exc})".replace("\n", " ")) from None
    return reader


def _typestore(distro: str) -> Any:
    from rosbags.typesys import Stores, get_typestore

    if distro not in DISTROS:
        raise InputError(f"--distro must be {' or '.join(DISTROS)}, got {distro!r}")
    return get_typestore(Stores.ROS2_HUMBLE if distro == "humble" else Stores.ROS2_JAZZY)


def _topic_list(topics: dict[str, tuple[str, int]]) -> str:
    return ", ".join(f"{n} ({t}, {c} messages)" for n, (t, c) in sorted(topics.items())) or "none"


def _connection(reader: Any, topic: str, where: str, option: str, types: Sequence[str]) -> Any:
    topics = {n: (str(i.msgtype), int(i.msgcount)) for n, i in reader.topics.items()}
    if topic not in topics:
        raise DataError(f"{where}: no topic {topic!r} ({option}); the bag has "
                        f"{_topic_list(topics)}")  # fmt: skip
    msgtype = topics[topic][0]
    if msgtype not in types:
        raise DataError(f"{where}: topic {topic} ({option}) is {msgtype}; expected "
                        f"{' or '.join(types)}")  # fmt: skip
    return [c for c in reader.connections if c.topic == topic]


def _stamps(
    header: list[int] | None, receive: list[int], stamps: str, where: str, topic: str
) -> tuple[NDArray[np.int64], str]:
    """The stamps to use (ns) and a sentence saying which."""
    recv = np.asarray(receive, dtype=np.int64)
    if stamps not in STAMPS:
        raise InputError(f"--stamps must be {', '.join(STAMPS)}, got {stamps!r}")
    if header is None:
        if stamps == "header":
            raise DataError(f"{where}: topic {topic} has no header stamps (--stamps header)")
        return recv, f"{topic} timed by the bag's receive time (its messages have no header)"
    head = np.asarray(header, dtype=np.int64)
    if stamps == "receive":
        return recv, f"{topic} timed by the bag's receive time (--stamps receive)"
    unset = head == 0
    if unset.all() and stamps == "auto":
        return recv, f"{topic} timed by the bag's receive time (its header stamps are all zero)"
    if unset.any():
        raise DataError(f"{where}: topic {topic}: {int(unset.sum())} of {head.size} header "
                        "stamps are zero (unset); use --stamps receive to time the topic "
                        "by the bag's receive time")  # fmt: skip
    return head, f"{topic} timed by its header stamps"


def _header_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _choose_joints(
    first: Sequence[str], names: Sequence[str] | None, n_joints: int | None, where: str
) -> tuple[list[str], str]:
    """The message's joints in the robot's order, and a sentence saying how they were chosen."""
    if names is None:
        if n_joints is not None and len(first) != n_joints:
            raise DataError(f"{where}: the joint states name {len(first)} joints "
                            f"({', '.join(first)}) but the robot has {n_joints}; give a robot "
                            "file that names its joints")  # fmt: skip
        return list(first), ("joints in the message's order (" + ", ".join(first)
                             + "): the robot file names none")  # fmt: skip
    chosen: list[str] = []
    for name in names:
        match = [m for m in first if m == name] or [
            m for m in first if m in (f"{name}_joint", name.removesuffix("_joint"))
        ]
        if len(match) != 1:
            raise DataError(f"{where}: the joint states name no joint {name!r} (the robot's); "
                            f"they name {', '.join(first)}")  # fmt: skip
        chosen.append(match[0])
    extra = [m for m in first if m not in chosen]
    note = "joints matched to the robot's names: " + ", ".join(
        f"j{k + 1} = {m}" for k, m in enumerate(chosen)
    )
    if extra:
        note += f"; left out {', '.join(extra)} (not the robot's)"
    return chosen, note


def _joint_states(
    reader: Any,
    connections: Any,
    typestore: Any,
    names: Sequence[str] | None,
    n_joints: int | None,
    stamps: str,
    where: str,
    topic: str,
) -> tuple[list[str], NDArray[np.int64], FloatArray, list[str]]:
    header: list[int] = []
    receive: list[int] = []
    rows: list[FloatArray] = []
    chosen: list[str] | None = None
    take: dict[tuple[str, ...], NDArray[np.intp]] = {}
    notes: list[str] = []
    for k, (conn, t_recv, raw) in enumerate(reader.messages(connections=connections)):
        msg = typestore.deserialize_cdr(raw, conn.msgtype)
        msg_names = tuple(str(n) for n in msg.name)
        position = np.asarray(msg.position, dtype=np.float64)
        if position.shape != (len(msg_names),):
            raise DataError(f"{where}: joint state {k + 1} on {topic} names {len(msg_names)} "
                            f"joints but has {position.size} positions")  # fmt: skip
        if chosen is None:
            chosen, note = _choose_joints(msg_names, names, n_joints, where)
            notes.append(note)
        if msg_names not in take:
            missing = [c for c in chosen if c not in msg_names]
            if missing:
                raise DataError(f"{where}: joint state {k + 1} on {topic} names "
                                f"{', '.join(msg_names) or 'no joints'}, without "
                                f"{', '.join(missing)} that the first one named")  # fmt: skip
            take[msg_names] = np.array([msg_names.index(c) for c in chosen], dtype=np.intp)
        rows.append(position[take[msg_names]])
        header.append(_header_ns(msg))
        receive.append(int(t_recv))
    if chosen is None:
        raise DataError(f"{where}: topic {topic} holds no messages")
    t, how = _stamps(header, receive, stamps, where, topic)
    notes.append(how)
    q = np.stack(rows)
    if not np.all(np.isfinite(q)):
        k = int(np.flatnonzero(~np.all(np.isfinite(q), axis=1))[0])
        raise DataError(f"{where}: joint state {k + 1} on {topic} holds a position that is not "
                        "finite")  # fmt: skip
    order = np.argsort(t, kind="stable")
    late = int(np.sum(np.diff(t) < 0))
    if late:
        notes.append(f"{late} joint states were out of time order in the bag; sorted by stamp")
    t, q = t[order], q[order]
    same = np.flatnonzero(np.diff(t) == 0)
    if same.size:
        differ = same[np.any(q[same] != q[same + 1], axis=1)]
        if differ.size:
            at = (t[differ[0]] - t[0]) / 1e9
            raise DataError(f"{where}: {differ.size} pairs of joint states on {topic} share a "
                            f"stamp but not their positions (the first at {at:.6f} s after the "
                            "first joint state)")  # fmt: skip
        keep = np.ones(t.size, dtype=bool)
        keep[same + 1] = False
        t, q = t[keep], q[keep]
        notes.append(f"{same.size} joint states repeated an earlier one's stamp and positions; "
                     "merged")  # fmt: skip
    return chosen, t, q, notes


Mask = NDArray[np.bool_]


def _measurements(
    reader: Any,
    connections: Any,
    typestore: Any,
    kind: str,
    msgtype: str,
    stamps: str,
    where: str,
    topic: str,
) -> tuple[NDArray[np.int64], FloatArray, Mask, Mask, list[str]]:
    """Stamps, values (mm), a mask of readings that are not finite and one of readings out of
    the sensor's range, and notes."""
    header: list[int] = []
    receive: list[int] = []
    values: list[list[float]] = []
    in_range: list[bool] = []
    has_header = msgtype != "std_msgs/msg/Float64"
    for conn, t_recv, raw in reader.messages(connections=connections):
        msg = typestore.deserialize_cdr(raw, conn.msgtype)
        receive.append(int(t_recv))
        if has_header:
            header.append(_header_ns(msg))
        if kind == "point":
            p = msg.point
            values.append([1000.0 * p.x, 1000.0 * p.y, 1000.0 * p.z])
        elif kind == "pose":
            p, o = msg.pose.position, msg.pose.orientation
            values.append([1000.0 * p.x, 1000.0 * p.y, 1000.0 * p.z, o.x, o.y, o.z, o.w])
        elif msgtype == "sensor_msgs/msg/Range":
            values.append([1000.0 * msg.range])
            in_range.append(bool(msg.min_range <= msg.range <= msg.max_range))
        else:
            values.append([1000.0 * msg.data])
    if not values:
        raise DataError(f"{where}: topic {topic} holds no messages")
    t, how = _stamps(header if has_header else None, receive, stamps, where, topic)
    v = np.asarray(values, dtype=np.float64)
    bad = ~np.all(np.isfinite(v), axis=1)
    out = ~np.asarray(in_range, dtype=bool) if in_range else np.zeros(len(values), dtype=bool)
    out &= ~bad
    unit = {"point": "a point in m (REP 103), written in mm",
            "pose": "a position in m (REP 103), written in mm, and a quaternion (x, y, z, w)",
            "length": "a length in m (REP 103), written in mm"}[kind]  # fmt: skip
    return t, v, bad, out, [how, f"{topic} ({msgtype}) read as {unit}"]


def read_bag(
    path: str | Path,
    joints: str,
    measure: str,
    *,
    tolerance_ms: float = 5.0,
    still_deg: float = STILL_DEG,
    joint_names: Sequence[str] | None = None,
    n_joints: int | None = None,
    distro: str = "humble",
    stamps: str = "auto",
) -> BagImport:
    """Read a ROS 2 bag and pair each measurement with the joints at its time.

    Parameters
    ----------
    path : path of a rosbag2 folder (sqlite3 or mcap storage)
    joints : str
        The ``sensor_msgs/msg/JointState`` topic.
    measure : str
        The measurement topic (:data:`MEASUREMENT_TYPES`).
    tolerance_ms : float
        Largest time from a measurement to its nearer bracketing joint state while the robot
        moves (ms).
    still_deg : float
        Largest joint change across a bracket for which the robot counts as still (deg).
    joint_names : sequence of str, optional
        The robot's joint names, to order and check the message's joints.
    n_joints : int, optional
        The robot's joint count, checked when ``joint_names`` is not given.
    distro : {"humble", "jazzy"}
        Whose message definitions to read the bag with.
    stamps : {"auto", "header", "receive"}
        How to time messages (see the module's notes).

    Returns
    -------
    BagImport

    Raises
    ------
    DataError
        A bag that cannot be read, a missing topic (listing the bag's topics and types), a
        topic of another type, a joint-state message without the chosen joints or with
        positions that are not finite, two joint states at one stamp that disagree, or
        header stamps of which only some are set.
    InputError
        A bad ``tolerance_ms``, ``still_deg``, ``distro`` or ``stamps``.
    """
    if not (np.isfinite(tolerance_ms) and tolerance_ms >= 0):
        raise InputError(f"--tolerance-ms must be 0 or more ms, got {tolerance_ms:g}")
    if not (np.isfinite(still_deg) and still_deg >= 0):
        raise InputError(f"--still-deg must be 0 or more deg, got {still_deg:g}")
    if stamps not in STAMPS:
        raise InputError(f"--stamps must be {', '.join(STAMPS)}, got {stamps!r}")
    typestore = _typestore(distro)
    p = Path(path)
    where = str(p)
    reader = _open(p)
    try:
        jconn = _connection(reader, joints, where, "--joints", (JOINT_STATE,))
        mconn = _connection(reader, measure, where, "--measure", tuple(MEASUREMENT_TYPES))
        msgtype = str(mconn[0].msgtype)
        kind = MEASUREMENT_TYPES[msgtype]
        names, tj, qj, notes = _joint_states(reader, jconn, typestore, joint_names, n_joints,
                                             stamps, where, joints)  # fmt: skip
        tm, values, bad, out, mnotes = _measurements(reader, mconn, typestore, kind, msgtype,
                                                     stamps, where, measure)  # fmt: skip
    finally:
        reader.close()
    return _paired(where, joints, measure, msgtype, kind, names, tj, qj, notes, tm, values, bad,
                   out, mnotes, tolerance_ms, still_deg)  # fmt: skip


def _paired(
    where: str, joints: str, measure: str, msgtype: str, kind: str, names: Sequence[str],
    tj: NDArray[np.int64], qj: FloatArray, notes: list[str], tm: NDArray[np.int64],
    values: FloatArray, bad: NDArray[np.bool_], out: NDArray[np.bool_], mnotes: list[str],
    tolerance_ms: float, still_deg: float,
) -> BagImport:  # fmt: skip
    """The measurements in time order, the unusable ones counted, the rest paired with the
    interpolated joints (:func:`pair`)."""
    order = np.argsort(tm, kind="stable")
    if np.any(np.diff(tm) < 0):
        mnotes.append(f"{int(np.sum(np.diff(tm) < 0))} measurements were out of time order in "
                      "the bag; sorted by stamp")  # fmt: skip
    tm, values, bad, out = tm[order], values[order], bad[order], out[order]
    repeat = np.zeros(tm.size, dtype=bool)
    repeat[1:] = tm[1:] == tm[:-1]
    usable = ~(bad | out | repeat)
    pairs = pair(tj, qj, tm[usable], tolerance_ms, still_deg)
    dropped = {reason: int(mask.sum()) for reason, mask in
               ((NOT_FINITE, bad), (OUT_OF_RANGE, out), (SAME_STAMP, repeat & ~bad & ~out))
               if mask.any()}  # fmt: skip
    dropped |= pairs.dropped
    kept = np.flatnonzero(usable)[pairs.index]
    mnotes.append(f"joints interpolated linearly between the bracketing joint states; the "
                  f"{tolerance_ms:g} ms tolerance applies while any joint changes by more than "
                  f"{still_deg:g} deg across the bracket")  # fmt: skip
    return BagImport(
        path=where,
        joints_topic=joints,
        measure_topic=measure,
        measure_type=msgtype,
        kind=kind,
        joint_names=tuple(names),
        q=pairs.q,
        time_s=(tm[kept] - tj[0]).astype(np.float64) / 1e9,
        gap_s=pairs.gap_s,
        values=values[kept],
        n_measurements=int(tm.size),
        n_joint_states=int(tj.size),
        dropped=dropped,
        notes=notes + mnotes,
    )


def write_bag_csv(result: BagImport, path: str | Path) -> Path:
    """Write the paired measurements as a CSV ``robcal calibrate --data`` reads.

    Columns: ``j1..jN`` (deg), the readings (:data:`COLUMNS`: ``distance`` in mm, or
    ``x_mm, y_mm, z_mm`` for ``--position x_mm,y_mm,z_mm``, and ``qx, qy, qz, qw`` for a pose),
    ``time_s`` (s since the first joint state, for ``--split blocked``) and ``joint_gap_ms``
    (time to the nearer bracketing joint state); rows in time order. Written atomically
    (:func:`robcal.outputs.output_file`).
    """
    if result.n_paired == 0:
        raise DataError(f"{result.path}: no measurement was paired ({result.summary()}); "
                        "nothing to write")  # fmt: skip
    header = [f"j{k + 1}" for k in range(result.q.shape[1])]
    header += [*result.columns, "time_s", "joint_gap_ms"]
    deg = np.degrees(result.q)
    with output_file(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for i in range(result.n_paired):
            cells = [f"{v:.12g}" for v in deg[i]] + [f"{v:.12g}" for v in result.values[i]]
            cells += [f"{result.time_s[i]:.9f}", f"{1000.0 * result.gap_s[i]:.6f}"]
            writer.writerow(cells)
    return Path(path)
