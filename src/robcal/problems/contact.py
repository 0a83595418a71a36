"""Contact calibrations: touches of planes and a ball seated in fixed sockets.

Both read nothing but joint angles and a label: every touch must put the probe's ball centre on
its plane (:class:`~robcal.measurements.plane.Planes`), every seated pose the ball centre at its
socket's point (:class:`~robcal.measurements.fixed_point.FixedPoints`). The readings are the
model's misfit, compared with zero, so they are :class:`~robcal.problems.readings.Problem`'s
readings with the label choosing the plane or point the way a station index chooses a
draw-wire anchor. :func:`plane_problem` and :func:`fixed_point_problem` check what such data
can determine before building the problem: each sentence names what to measure instead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import forward, tool_points
from robcal.measurements.fixed_point import DEFAULT_SIGMA_MM as POINT_SIGMA
from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import DEFAULT_SIGMA_MM as PLANE_SIGMA
from robcal.measurements.plane import RADIUS_NAME, Planes, fit_planes
from robcal.problems.base import MeasuredProblem, check_rows
from robcal.problems.chain import JointBlock, PoseData
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: Smallest angle (deg) between the normals of two planes that counts as another orientation.
MIN_PLANE_ANGLE_DEG = 10.0
#: Smallest turn of the tool (deg) over a socket's poses that lets the socket see the robot.
MIN_TURN_DEG = 10.0


class ContactProblem(MeasuredProblem):
    """Readings of a contact instrument: each pose's misfit, compared with ``measured``.

    Residuals are ``predicted - measured`` (mm), ``model.n_outputs`` rows per pose, as in
    :class:`~robcal.problems.readings.Problem`; the label plays the station's part.

    Parameters
    ----------
    robot : Robot
    model : Planes or FixedPoints
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    label : array of shape (n_poses,)
        Index of each pose's plane or point in ``model.labels``.
    free : sequence of str
    measured : array, optional
        What each reading should be (mm); zeros (an exact contact) by default. A simulation
        passes the true misfit to fit noise-free data.
    blocks, pose_data : optional
        Joint blocks and their per-pose data, as in :class:`~robcal.problems.readings.Problem`.
    """

    model: Planes | FixedPoints

    def __init__(
        self,
        robot: Robot,
        model: Planes | FixedPoints,
        q: ArrayLike,
        label: ArrayLike,
        free: Sequence[str],
        measured: ArrayLike | None = None,
        *,
        blocks: Sequence[JointBlock] = (),
        pose_data: PoseData | None = None,
    ) -> None:
        self.q = robot.check_configurations(q)
        n, k = self.q.shape[0], model.n_outputs
        m = np.zeros(k * n) if measured is None else np.asarray(measured, np.float64).reshape(-1)
        if m.shape != (k * n,):
            raise InputError(f"{n} poses but {m.size} readings (expected {k} per pose)")
        st = np.asarray(label, dtype=np.intp).reshape(-1)
        if st.shape != (n,) or (n and (st.min() < 0 or st.max() >= len(model.labels))):
            raise InputError(f"give one label index in 0..{len(model.labels) - 1} per pose")
        self.measured = m
        self.station = st
        self._bind(robot, model, free, blocks, pose_data)
        p = tool_points(robot, self.q)
        spread = float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1)))) if n else 0.0
        self._length = max(1.0, spread)

    @property
    def n_poses(self) -> int:
        """Number of configurations."""
        return int(self.q.shape[0])

    @property
    def pose_of_row(self) -> NDArray[np.intp]:
        """The configuration each scalar reading belongs to, shape (n_measurements,)."""
        return np.repeat(np.arange(self.n_poses), self.model.n_outputs)

    @property
    def characteristic_length(self) -> float:
        """The RMS spread of the nominal tool points about their centroid (mm), at least 1 mm
        (the readings themselves are near zero)."""
        return self._length

    def subset(self, poses: ArrayLike) -> ContactProblem:
        """The same problem restricted to the configurations ``poses``."""
        idx = np.asarray(poses)
        k = self.model.n_outputs
        readings = self.measured.reshape(self.n_poses, k)[idx].reshape(-1)
        data = self.chain.with_poses(idx).pose_data
        return ContactProblem(self.robot, self.model, self.q[idx], self.station[idx], self.free,
                              readings, blocks=self.chain.blocks, pose_data=data)  # fmt: skip

    def split(self, full: ArrayLike) -> tuple[Robot, Planes | FixedPoints]:
        """The robot and the planes or points a full parameter vector describes."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.chain.split(x[:k])[0], self.model.with_vector(x[k:])

    def predict(self, full: ArrayLike) -> FloatArray:
        """Predicted readings (mm) at the problem's poses for a full parameter vector."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        return self.model.with_vector(x[k:]).predict(self.chain.points(x[:k], self.q),
                                                     self.station)  # fmt: skip

    def predict_with_jacobian(self, full: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Readings (n_measurements,) and their Jacobian (n_measurements, n_total)."""
        x = np.asarray(full, dtype=np.float64)
        k = self.chain.n_parameters
        model = self.model.with_vector(x[k:])
        points, dp = self.chain.points_and_jacobian(x[:k], self.q)
        readings, d_point, d_own = model.jacobians(points, self.station)
        m = model.n_outputs
        chain = np.matmul(d_point.reshape(-1, m, 3), dp).reshape(readings.size, -1)
        return readings, np.concatenate([chain, d_own], axis=1)

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Residuals of many full vectors (n_sets, n_total) as a function of rows."""
        k = self.chain.n_parameters
        chains = self.chain.many(full[:, :k])
        own = np.ascontiguousarray(full[:, k:])

        def residuals(rows: ArrayLike | None = None) -> FloatArray:
            idx = check_rows(rows, self.n_measurements)
            m = self.model.n_outputs
            poses = idx // m
            points = chains.tool_points(self.q, poses)
            pred = self.model.predict_many(points, own, self.station[poses])
            if m > 1:  # every output of each pose was predicted: keep the asked-for one
                pred = pred.reshape(pred.shape[0], idx.size, m)[:, np.arange(idx.size), idx % m]
            return np.asarray(pred - self.measured[idx])

        return residuals


def label_indices(
    labels: Sequence[str] | ArrayLike, known: Sequence[str] | None = None
) -> tuple[tuple[str, ...], NDArray[np.intp]]:
    """Labels in order of first appearance (or ``known``) and each pose's index into them."""
    raw = [str(x) for x in np.asarray(labels).reshape(-1)]
    names = tuple(dict.fromkeys(raw)) if known is None else tuple(known)
    index = {n: i for i, n in enumerate(names)}
    unknown = sorted(set(raw) - set(index))
    if unknown:
        raise InputError(f"labels {unknown} name no plane or point; known: {list(names)}")
    return names, np.array([index[x] for x in raw], dtype=np.intp)


def check_plane_orientations(planes: Planes) -> None:
    """Refuse planes that are all parallel: they see the tool point along one direction only."""
    n = np.asarray(planes.normals)
    cross = np.linalg.norm(np.cross(n[:, None, :], n[None, :, :]), axis=2)
    if float(cross.max()) < np.sin(np.radians(MIN_PLANE_ANGLE_DEG)):
        which = "the one plane sees" if len(n) == 1 else f"all {len(n)} planes are parallel and see"
        raise InputError(
            f"{which} the probe only along one direction (a plane does not see motion "
            "within it), so most link lengths and angles are unseen; touch three planes of "
            "different orientations, e.g. the table and two faces of a fixture at right angles"
        )


def describe_planes(planes: Planes) -> str:
    """What ``planes``' orientations fix, in a sentence: the directions in which the touches
    see the tool point (the rank of the normals), and what no set of planes fixes."""
    n = np.asarray(planes.normals)
    s = np.linalg.svd(n, compute_uv=False)
    rank = int(np.sum(s > np.sin(np.radians(MIN_PLANE_ANGLE_DEG)) * s[0]))
    k = len(planes.labels)
    never = ("the base (every motion of the whole robot tilts or shifts the planes) and the "
             "robot's overall size stay unseen")  # fmt: skip
    if rank >= 3:
        return (f"{k} planes of three independent orientations see the tool point in every "
                f"direction; {never}")  # fmt: skip
    if rank == 2:
        line = np.cross(n[0], n[int(np.argmax(np.linalg.norm(np.cross(n[0], n), axis=1)))])
        line = line * np.sign(line[int(np.argmax(np.abs(line)))])  # its larger end positive
        along = (np.round(line / np.linalg.norm(line), 2) + 0.0).tolist()  # no -0.0
        return (f"{k} planes of two orientations see the tool point only across the line they "
                f"meet along ({along}): motion along it is unseen, a plane does not see motion "
                f"within it; add a plane facing along that line; and {never}")  # fmt: skip
    return (f"{k} parallel plane(s) see the tool point along one direction only: a plane does "
            f"not see motion within it, and one plane cannot fix the scale of the links "
            f"parallel to it; {never}")  # fmt: skip


def plane_problem(
    robot: Robot,
    q: ArrayLike,
    labels: Sequence[str] | ArrayLike,
    free: Sequence[str],
    *,
    planes: Planes | None = None,
    radius: float = 0.0,
    sigma: float = PLANE_SIGMA,
    towards: ArrayLike | None = None,
    blocks: Sequence[JointBlock] = (),
    pose_data: PoseData | None = None,
) -> ContactProblem:
    """A touch-probe calibration: every touch's ball centre lies ``radius`` from its plane.

    Parameters
    ----------
    robot : Robot
        The reference (nominal) robot; its tool point is the probe's ball centre.
    q : array of shape (n_poses, n_joints)
        Joint angles of each touch (rad).
    labels : sequence of str, one per touch
        Which plane each touch is on.
    free : sequence of str
        Parameters to identify (robot and ``plane[L].*``; ``tip.radius`` is refused).
    planes : Planes, optional
        Start planes; by default each label's least-squares plane of the nominal touches
        (:func:`~robcal.measurements.plane.fit_planes`, normals towards ``towards``).
    radius : float
        The stated ball radius (mm).

    Raises
    ------
    InputError
        A plane with fewer than 3 touches or touches on one line, planes all parallel, or
        ``tip.radius`` among ``free`` (its effect is every plane offset's).
    """
    qa = robot.check_configurations(q)
    names, index = label_indices(labels, None if planes is None else planes.labels)
    if planes is None:
        planes = fit_planes(tool_points(robot, qa), index, names, radius, sigma, towards)
    counts = np.bincount(index, minlength=len(names))
    for lab, c in zip(names, counts, strict=True):
        if c < 3:
            raise InputError(
                f"plane {lab!r} has {c} touches; a plane has 3 unknowns (two tilts and an "
                "offset): touch it at least 3 times, better 10 or more"
            )
    check_plane_orientations(planes)
    if RADIUS_NAME in free:
        raise InputError(
            "the probe radius cannot be told from the plane offsets: a larger ball moves every "
            "touch away from its plane alike, as moving each plane does; state the radius "
            "(measure the ball with a micrometer) instead of identifying it"
        )
    return ContactProblem(robot, planes, qa, index, free, blocks=blocks, pose_data=pose_data)


def turn_angles(robot: Robot, q: FloatArray, index: NDArray[np.intp], k: int) -> FloatArray:
    """The largest angle (deg) between the flange orientations of each of ``k`` groups."""
    R = forward(robot, q)[:, :3, :3]
    out = np.zeros(k)
    for g in range(k):
        Rg = R[index == g]
        if Rg.shape[0] < 2:
            continue
        cos = (np.einsum("aij,bij->ab", Rg, Rg) - 1.0) / 2.0
        out[g] = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max())
    return out


def fixed_point_problem(
    robot: Robot,
    q: ArrayLike,
    labels: Sequence[str] | ArrayLike,
    free: Sequence[str],
    *,
    distances: Mapping[tuple[str, str], float] | None = None,
    points: FixedPoints | None = None,
    sigma: float = POINT_SIGMA,
    blocks: Sequence[JointBlock] = (),
    pose_data: PoseData | None = None,
) -> ContactProblem:
    """A ball-in-socket calibration: every pose of a group puts the ball centre at one point.

    Parameters
    ----------
    robot : Robot
        The reference robot; its tool point is the ball centre.
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    labels : sequence of str, one per pose
        Which socket each pose is seated in.
    free : sequence of str
        Parameters to identify (robot and ``point[L].*``).
    distances : mapping of (str, str) to float, optional
        Known distances between sockets (mm), e.g. ``{("A", "B"): 300.0}``: they fix the scale.
    points : FixedPoints, optional
        Start points; by default each group's mean nominal ball centre.

    Raises
    ------
    InputError
        A socket with fewer than 3 poses, or whose poses turn the tool by less than
        :data:`MIN_TURN_DEG`.
    """
    qa = robot.check_configurations(q)
    names, index = label_indices(labels, None if points is None else points.labels)
    counts = np.bincount(index, minlength=len(names))
    for lab, c in zip(names, counts, strict=True):
        if c < 3:
            raise InputError(f"socket {lab!r} has {c} poses; its point has 3 unknowns and one "
                             "pose shows nothing of the robot: seat the ball at least 3 times "
                             "(better 20) with the tool turned differently each time")  # fmt: skip
    turns = turn_angles(robot, qa, index, len(names))
    for lab, t in zip(names, turns, strict=True):
        if t < MIN_TURN_DEG:
            raise InputError(
                f"the poses of socket {lab!r} turn the tool by at most {t:.1f} deg: a socket "
                "sees the robot only through how the tool turns about it; pivot the ball "
                "through at least 30 deg about two axes"
            )
    if points is None:
        p = tool_points(robot, qa)
        start = tuple(tuple(map(float, p[index == g].mean(axis=0))) for g in range(len(names)))
        tied = tuple((a, b, float(d)) for (a, b), d in (distances or {}).items())
        points = FixedPoints(names, start, tied, sigma=sigma)  # type: ignore[arg-type]
    return ContactProblem(robot, points, qa, index, free, blocks=blocks, pose_data=pose_data)


def scale_fixed(problem: ContactProblem) -> bool:
    """Whether the data can fix the robot's overall size: only a known distance between two
    fixed points does; planes of unknown position never do."""
    return isinstance(problem.model, FixedPoints) and bool(problem.model.distances)


def scale_held(problem: ContactProblem, candidates: Sequence[str]) -> tuple[str, str] | None:
    """The link length held at its drawing to fix the robot's size, and why; None when a known
    distance fixes it.

    A robot scaled about any point moves every touch along its plane's normal and every socket
    as a whole, which the planes' offsets and the sockets' unknown positions absorb: the scale
    is a null direction of the data. At the nominal model it does not show as one (the nominal
    touches are not exactly planar, so the direction has a small first-order effect), and a
    free fit can shrink the robot towards a point that touches every plane; so one length, the
    longest link among ``candidates``, is left out before the analysis.
    """
    if scale_fixed(problem):
        return None
    links = [r for r in problem.space.records if r.name in candidates and r.block in ("a", "d")
             and r.joint != 1]  # fmt: skip
    if not links:
        return None
    longest = max(links, key=lambda r: abs(r.nominal))
    name = longest.name
    if isinstance(problem.model, Planes):
        why = (
            f"{name} is held at its drawing to fix the robot's size: no number of planes of "
            "unknown position fixes it (a robot scaled about any point moves every touch along "
            "its plane's normal, which the offsets absorb; one plane cannot even fix the scale "
            "of the links parallel to it); add a known length, e.g. a gauge's two faces of "
            "known thickness or a draw-wire or ballbar part"
        )
    else:
        why = (
            f"{name} is held at its drawing to fix the robot's size: one point, or several of "
            "unknown position, cannot fix the scale (a robot scaled about any point moves the "
            "sockets, which their unknown positions absorb); give the known distance between "
            "two sockets"
        )
    return name, why
