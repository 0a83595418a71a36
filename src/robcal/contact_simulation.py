"""Simulated contact calibrations: touches of planes and a ball seated in sockets, with truth.

The true robot (nominal plus errors) is driven to each contact by damped least squares on its
joints (position only, so the tool's orientation varies from pose to pose with the random start
configuration): a touch puts the ball centre on a random point of its plane's patch, at the
probe radius plus the noise along the normal; a seated pose puts it at the socket plus a noise
vector. The joint angles are then all a calibration sees. The noise is the contact's own (a
probe's trigger repeatability, a ball's seating), in mm, drawn by a
:class:`~robcal.simulation.NoiseModel`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal.compensation import joint_jacobian
from robcal.errors import InputError
from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import Planes, tangent_pair, unit_vector
from robcal.robot import Robot
from robcal.simulation import (
    SEED_JOINT_RANGES_DEG,
    NoiseModel,
    sample_configurations,
)

FloatArray = NDArray[np.float64]

#: Three planes within an ER20-C10's reach over the paper's joint ranges (mm, base frame): a
#: table under the arm, a wall in front and a fixture face to the side, their normals towards
#: the robot; each
#: ``(label, point, normal, half-size of the touched patch)``.
DEFAULT_PLANES: tuple[tuple[str, tuple[float, float, float], tuple[float, float, float], float],
                      ...] = (
    ("table", (1000.0, 300.0, 1100.0), (0.0, 0.0, 1.0), 300.0),
    ("wall", (1100.0, 300.0, 1400.0), (-1.0, 0.0, 0.0), 250.0),
    ("side", (500.0, 800.0, 1300.0), (0.0, -1.0, 0.0), 250.0),
)  # fmt: skip

#: Sockets in front of an ER20-C10 (mm, base frame): A and B 300 mm apart (their distance
#: the known one), C between them and 200 mm further out; the first two are the default.
DEFAULT_SOCKETS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("A", (900.0, 100.0, 1400.0)),
    ("B", (900.0, 400.0, 1400.0)),
    ("C", (1100.0, 250.0, 1400.0)),
)
#: Reach-like length of the ER20-C10 (sum of |a| and |d|, mm), to scale the defaults.
_ER20_LENGTH = 2478.051


@dataclass(frozen=True)
class ContactData:
    """A simulated contact campaign and its truth.

    Attributes
    ----------
    true_robot : Robot
    truth : Planes or FixedPoints
        The true planes (reference values zero: the stated points and normals are the true
        ones) or the true sockets, known distances included.
    q : array (n_poses, n_joints), rad
    label : array (n_poses,) of indices into ``truth.labels``
    noise : array (n_poses,) or (n_poses, 3), mm
        The true misfit of each contact: what ``truth`` reads at ``q`` with ``true_robot``.
    """

    true_robot: Robot
    truth: Planes | FixedPoints
    q: FloatArray
    label: NDArray[np.intp]
    noise: FloatArray

    @property
    def labels(self) -> list[str]:
        """Each pose's label."""
        return [self.truth.labels[i] for i in self.label]


def _scale(robot: Robot) -> float:
    return float((np.sum(np.abs(robot.a)) + np.sum(np.abs(robot.d))) / _ER20_LENGTH)


def _count(count: int, table: tuple[object, ...], what: str, option: str) -> int:
    if not 1 <= count <= len(table):
        raise InputError(f"{option} takes 1 to {len(table)} (robcal's default {what}), got "
                         f"{count}; place others through robcal.contact_simulation")  # fmt: skip
    return count


def default_planes(robot: Robot, radius: float = 3.0, count: int = 3) -> tuple[Planes, FloatArray]:
    """The first ``count`` of :data:`DEFAULT_PLANES` scaled by the robot's size, as true
    planes, and each patch's half-size (K,) in mm."""
    k = _scale(robot)
    rows = DEFAULT_PLANES[: _count(count, DEFAULT_PLANES, "planes", "--planes")]
    planes = Planes(tuple(p[0] for p in rows),
                    tuple(tuple(k * c for c in p[1]) for p in rows),  # type: ignore[misc]
                    tuple(p[2] for p in rows), radius=radius)  # fmt: skip
    return planes, np.array([k * p[3] for p in rows])


def default_sockets(
    robot: Robot, count: int = 2
) -> tuple[FixedPoints, dict[tuple[str, str], float]]:
    """The first ``count`` of :data:`DEFAULT_SOCKETS` scaled by the robot's size, and the
    known distance between the first two (mm; none for one socket)."""
    k = _scale(robot)
    rows = DEFAULT_SOCKETS[: _count(count, DEFAULT_SOCKETS, "sockets", "--points")]
    pts = tuple(tuple(k * c for c in s[1]) for s in rows)
    labels = tuple(s[0] for s in rows)
    if len(rows) < 2:
        return FixedPoints(labels, pts), {}  # type: ignore[arg-type]
    d = float(np.linalg.norm(np.subtract(pts[1], pts[0])))
    return FixedPoints(labels, pts), {(labels[0], labels[1]): d}  # type: ignore[arg-type]


def reach(
    robot: Robot,
    targets: FloatArray,
    rng: np.random.Generator,
    ranges: FloatArray | None = None,
    tol: float = 1e-9,
) -> FloatArray:
    """Joint angles (n, n_joints) that put ``robot``'s tool point at each target (n, 3, mm).

    Damped least squares from random starts in ``ranges`` (default the paper's joint ranges);
    a target not reached within the robot's limits is tried again from another start.

    Raises
    ------
    InputError
        When some target is not reached after 20 starts (it lies outside the workspace).
    """
    if ranges is None:
        ranges = np.radians(np.array(SEED_JOINT_RANGES_DEG, dtype=np.float64))
    n = targets.shape[0]
    q = np.zeros((n, robot.n_joints))
    todo = np.arange(n)
    for _ in range(20):
        start = sample_configurations(rng, ranges, todo.size)
        sol, ok = drive(robot, start, targets[todo], tol)
        q[todo[ok]] = sol[ok]
        todo = todo[~ok]
        if todo.size == 0:
            return q
    raise InputError(f"{todo.size} contact targets are out of the robot's reach, e.g. "
                     f"{np.round(targets[todo[0]], 1).tolist()} mm")  # fmt: skip


def drive(
    robot: Robot,
    q: FloatArray,
    targets: FloatArray,
    tol: float = 1e-9,
    box: FloatArray | None = None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Drive ``robot`` from joint angles ``q`` (n, n_joints, rad) until its tool point is at
    ``targets`` (n, 3, mm): damped least-squares steps on the position only (so the tool turns
    as little as it must), each projected into ``box`` (n_joints, 2, rad; default the robot's
    limits). Returns the joint angles and which rows reached their target within 10 ``tol``."""
    lo, hi = (robot.q_min, robot.q_max) if box is None else (box[:, 0], box[:, 1])
    q = np.clip(np.asarray(q, dtype=np.float64), lo, hi)
    for _ in range(200):
        p, J = joint_jacobian(robot, q)
        err = targets - p
        if np.max(np.abs(err)) < tol:
            break
        Jp = J[:, :3, :]
        lam = 1.0 + np.zeros(q.shape[0])  # mm^2 damping: large steps far away, exact near
        A = Jp @ Jp.transpose(0, 2, 1) + lam[:, None, None] * np.eye(3)
        step = np.einsum("nji,nj->ni", Jp, np.linalg.solve(A, err[..., None])[..., 0])
        q = np.clip(q + np.clip(step, -0.3, 0.3), lo, hi)
    err = np.linalg.norm(targets - joint_jacobian(robot, q)[0], axis=1)
    return q, err < tol * 10


def simulate_planes(
    nominal: Robot,
    errors: Mapping[str, float],
    n_touches: int,
    rng: np.random.Generator,
    planes: Planes | None = None,
    half_sizes: FloatArray | None = None,
    noise: NoiseModel | None = None,
) -> ContactData:
    """Touches of ``planes`` (default :func:`default_planes`) by the true robot, in turn.

    Each touch's target is a point uniform in its plane's square patch (``half_sizes``, mm)
    lifted by the probe radius plus the noise (default uniform +-0.02 mm) along the normal.
    """
    if planes is None:
        planes, half_sizes = default_planes(nominal)
    half = np.full(len(planes.labels), 250.0) if half_sizes is None else np.asarray(half_sizes)
    true_robot = nominal.with_errors(dict(errors))
    label = np.arange(n_touches, dtype=np.intp) % len(planes.labels)
    e = (noise or NoiseModel("uniform", 0.02)).sample(rng, n_touches)
    n = planes.unit_normals()[label]
    c0 = np.asarray(planes.points)[label]
    uv = [tangent_pair(unit_vector(m, "a plane normal")) for m in planes.unit_normals()]
    u = np.array([uv[i][0] for i in label])
    v = np.array([uv[i][1] for i in label])
    off = np.asarray(planes.values).reshape(-1, 3)[label, 2]
    s = rng.uniform(-1.0, 1.0, (n_touches, 2)) * half[label, None]
    targets = c0 + s[:, :1] * u + s[:, 1:] * v + (off + planes.radius + e)[:, None] * n
    q = reach(true_robot, targets, rng)
    return ContactData(true_robot, planes, q, label, np.asarray(e))


def simulate_sockets(
    nominal: Robot,
    errors: Mapping[str, float],
    n_poses: int,
    rng: np.random.Generator,
    sockets: FixedPoints | None = None,
    noise: NoiseModel | None = None,
) -> ContactData:
    """Poses of the true robot with the ball in ``sockets`` (default :func:`default_sockets`,
    with their known distance), in turn; each ball centre is off its socket by a noise vector
    (default uniform +-0.02 mm per coordinate)."""
    if sockets is None:
        free, known = default_sockets(nominal)
        tied = tuple((a, b, d) for (a, b), d in known.items())
        sockets = FixedPoints(free.labels, free.start, tied)
    true_robot = nominal.with_errors(dict(errors))
    label = np.arange(n_poses, dtype=np.intp) % len(sockets.labels)
    e = (noise or NoiseModel("uniform", 0.02)).sample(rng, 3 * n_poses).reshape(n_poses, 3)
    targets = sockets.positions()[0][label] + e
    q = reach(true_robot, targets, rng)
    return ContactData(true_robot, sockets, q, label, np.asarray(e))


def contacts_at(
    nominal: Robot,
    errors: Mapping[str, float],
    q: FloatArray,
    label: NDArray[np.intp],
    truth: Planes | FixedPoints,
    rng: np.random.Generator,
    noise: NoiseModel | None = None,
) -> ContactData:
    """The contacts of planned poses ``q`` (n, n_joints, rad), each on its plane or socket
    ``label`` (n,) of ``truth``, made by the true robot (nominal plus ``errors``): driven from
    the planned pose to the nearest contact (:func:`drive`, so its orientation stays about the
    planned one), as an operator jogs the probe onto the plane or the ball into its socket.

    A touch's ball centre is its planned point moved along the true normal onto the true plane
    at the probe radius plus the noise; a seated ball's is the socket plus a noise vector
    (default uniform +-0.02 mm each).
    """
    true_robot = nominal.with_errors(dict(errors))
    model = noise or NoiseModel("uniform", 0.02)
    n = q.shape[0]
    lab = np.asarray(label, dtype=np.intp)
    if isinstance(truth, Planes):
        e = np.asarray(model.sample(rng, n))
        p = joint_jacobian(true_robot, q)[0]
        normal = truth.unit_normals()[lab]
        targets = p - (truth.predict(p, lab) - e)[:, None] * normal
    else:
        e = np.asarray(model.sample(rng, 3 * n)).reshape(n, 3)
        targets = truth.positions()[0][lab] + e
    out, ok = drive(true_robot, q, targets)
    if not np.all(ok):  # a planned pose at the edge of the limits: any start that reaches it
        out[~ok] = reach(true_robot, targets[~ok], rng)
    return ContactData(true_robot, truth, out, lab, e)
