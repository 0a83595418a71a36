"""Candidate poses for a measurement campaign: uniform in a joint box, inside the constraints.

A campaign planner chooses the poses to measure from a *pool* of candidates. The pool is drawn
uniformly in a joint box (rad) and keeps the poses that satisfy every active constraint of a
:class:`Constraints`:

* ``workspace``: the tool point (``robot.tool`` included, world frame) inside a box (mm);
* ``floor``: no joint frame origin (frames 1..n of the MDH chain, each on its joint's axis) and
  not the tool point below a height ``z`` (mm, world frame);
* ``singularity``: the :func:`singularity_margin` at least this value.

The draw-wire ``cable`` range is checked per anchor by :func:`cable_mask`: the pool does not
know where the anchors will be.

Rejections are counted under the *first* constraint that refuses a pose, in the order of
:data:`REASONS`: ``"workspace"``, then ``"floor"``, then ``"singularity"`` (the costly check
runs only on the poses the others kept). So ``pool.drawn == len(pool.q) + sum(pool.rejected
.values())``; the counts stop at the draw that completed the pool.

The singularity margin
----------------------
The smallest singular value of the scaled joint Jacobian ``[J_v / L; J_w]`` (6 x n; ``J_v`` in
mm/rad, ``L`` = :func:`robcal.compensation.length_scale`, ``J_w`` in rad/rad): the least task
motion (rad, or mm per ``L`` mm) one radian of joint motion can produce, dimensionless. With
fewer than six joints the 6 x n matrix has only ``n`` singular values and the margin is the
``n``-th, the smallest of those. Near a singularity it is about ``c |sin(distance)|``.

Why :data:`DEFAULT_SINGULARITY` ``= 0.0025`` (measured on the ER20-C10, L = 2478 mm, joints
uniform within its limits). Near its wrist singularity (``q5 = 0``, axes 4 and 6 aligned) the
margin is ``c |sin q5|`` with ``c`` about 0.1 to 0.4 depending on the other joints (0.24 at
the zero pose), so 0.0025 refuses poses within a median 0.8 deg of the straight wrist (10 %:
0.55 deg, 90 %: 2.3 deg; at the zero pose 0.6 deg). It also refuses a band of median width
2.4 deg (90 %: 3.5 deg) around the elbow singularity (arm stretched, ``q3`` = 79.7 deg) and the
poses whose wrist centre is near axis 1 (shoulder). In all it rejects 4.2 % of uniform poses.
For comparison: 0.003 refuses 1.0 deg of wrist (median) and 4.9 % of uniform poses; 0.005,
1.5 deg and 7.8 %; 0.007, 2.1 deg and 10.3 %: a wider wrist band widens the elbow band with it.
``robcal.compensation`` refuses corrections below 0.02 (about 5.5 deg of wrist, 25 % of
uniform poses); a planner that will compensate its poses may want that value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.compensation import joint_jacobian, length_scale
from robcal.errors import InputError
from robcal.gravity import frames
from robcal.kinematics import tool_points
from robcal.robot import Robot
from robcal.sizes import candidate_bytes, require

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = [
    "DEFAULT_SINGULARITY",
    "REASONS",
    "Constraints",
    "Pool",
    "box_from_text",
    "cable_mask",
    "check_constraints",
    "default_constraints",
    "joint_box_from_text",
    "joint_origins",
    "sample_pool",
    "singularity_margin",
]

#: Default minimum of :func:`singularity_margin`. Measured on the ER20-C10 (other joints uniform
#: in its limits, 4,000 poses): it refuses poses within a median 0.8 deg of the straight wrist
#: (q5 = 0; 90 % of poses: within 2.3 deg) and a median 2.4 deg band around the stretched elbow;
#: 4.2 % of 10^6 uniform poses in all. See the module docstring for other values.
DEFAULT_SINGULARITY = 0.0025

#: The constraints :func:`sample_pool` applies, in the order a rejected pose is counted.
REASONS: tuple[str, ...] = ("workspace", "floor", "singularity")

_AXES = ("x", "y", "z")
_BATCH = 65_536  # poses drawn at most at once
_CHUNK = 16_384  # poses per joint Jacobian (its parameter Jacobian is 1.2 kB per pose)
_LIMIT_TOL_DEG = 1e-9  # text in deg that rounds onto a limit is on it
_PHRASES = {
    "workspace": "the workspace",
    "floor": "the floor",
    "singularity": "the singularity margin",
}
_HINTS = {
    "workspace": "widen --workspace or the joint box",
    "floor": "lower --floor or narrow the joint box to poses above it",
    "singularity": "lower --singularity or move the joint box away from the singular poses",
}


# --- the constraints ---------------------------------------------------------------------


def _read_only(values: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {values!r}") from None
    if arr.shape != shape:
        raise InputError(f"{what} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} holds a value that is not finite: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _check_box(box: FloatArray, what: str, unit: str) -> None:
    """Refuse a box (k, 2) with a low at or above its high."""
    bad = np.flatnonzero(box[:, 0] >= box[:, 1])
    if bad.size:
        i = int(bad[0])
        axis = _AXES[i] if what == "workspace" else f"joint {i + 1}"
        lo, hi = box[i]
        if unit == "deg":
            lo, hi = math.degrees(lo), math.degrees(hi)
        raise InputError(f"{what} {axis}: min {lo:g} {unit} must be below max {hi:g} {unit}")


@dataclass(frozen=True, eq=False)
class Constraints:
    """Where candidate poses may lie. All internal units: rad, mm.

    Attributes
    ----------
    joint_box : array of shape (n_joints, 2)
        ``[low, high]`` per joint (rad), ``low < high``; poses are drawn uniformly in it.
    workspace : array of shape (3, 2) or None
        Box for the tool point in the world (base) frame (mm): rows x, y, z, each ``[min, max]``.
    floor : float or None
        Height (mm, world ``z``) below which no joint frame origin and not the tool point may go.
    singularity : float or None
        Minimum of :func:`singularity_margin` (dimensionless); None or 0 switches it off.
    cable : (float, float) or None
        Draw-wire cable length range ``(min, max)`` (mm), ``0 < min < max``; checked per anchor
        by :func:`cable_mask`, not by :func:`sample_pool`.
    """

    joint_box: FloatArray
    workspace: FloatArray | None = None
    floor: float | None = None
    singularity: float | None = DEFAULT_SINGULARITY
    cable: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        try:
            jb = np.array(self.joint_box, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"joint box must be numbers, got {self.joint_box!r}") from None
        if jb.ndim != 2 or jb.shape[1] != 2 or jb.shape[0] < 1:
            raise InputError(f"joint box has shape {jb.shape}, expected (n_joints, 2)")
        object.__setattr__(self, "joint_box", _read_only(jb, jb.shape, "joint box"))
        _check_box(self.joint_box, "joint box", "deg")
        if self.workspace is not None:
            ws = _read_only(self.workspace, (3, 2), "workspace")
            _check_box(ws, "workspace", "mm")
            object.__setattr__(self, "workspace", ws)
        if self.floor is not None:
            object.__setattr__(self, "floor", _finite(self.floor, "floor"))
        if self.singularity is not None:
            s = _finite(self.singularity, "singularity margin")
            if s < 0:
                raise InputError(f"singularity margin must be at least 0, got {s:g}")
            object.__setattr__(self, "singularity", s)
        if self.cable is not None:
            c = _read_only(self.cable, (2,), "cable length range")
            if not 0 < c[0] < c[1]:
                raise InputError(
                    f"cable length range must be min > 0 and min < max (mm), got {c[0]:g}:{c[1]:g}"
                )
            object.__setattr__(self, "cable", (float(c[0]), float(c[1])))

    @property
    def n_joints(self) -> int:
        """Number of joints of the box."""
        return int(self.joint_box.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """The constraints in display units, for ``plan.json``: deg, mm, inactive ones None."""
        return {
            "joint_box_deg": _rounded(np.degrees(self.joint_box)),
            "workspace_mm": None if self.workspace is None else _rounded(self.workspace),
            "floor_mm": self.floor,
            "singularity_margin": self.singularity,
            "cable_mm": None if self.cable is None else list(self.cable),
        }


def _finite(value: float, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, got {v}")
    return v


def _rounded(arr: FloatArray) -> list[list[float]]:
    """Nested lists with the round-off of a unit conversion removed (12 significant digits)."""
    return [[float(f"{v:.12g}") for v in row] for row in arr]


def default_constraints(
    robot: Robot,
    *,
    workspace: ArrayLike | None = None,
    floor: float | None = None,
    singularity: float | None = DEFAULT_SINGULARITY,
    cable: tuple[float, float] | None = None,
) -> Constraints:
    """The robot's joint limits as the joint box, :data:`DEFAULT_SINGULARITY`, nothing else.

    The keywords set the other constraints (internal units, see :class:`Constraints`).
    """
    box = np.stack([robot.q_min, robot.q_max], axis=1)
    ws = None if workspace is None else np.asarray(workspace, dtype=np.float64)
    return Constraints(box, ws, floor, singularity, cable)


def check_constraints(robot: Robot, constraints: Constraints) -> None:
    """Refuse constraints whose joint box does not fit ``robot``'s joints or limits."""
    box = constraints.joint_box
    if box.shape[0] != robot.n_joints:
        raise InputError(
            f"joint box has {box.shape[0]} joints; robot {robot.name!r} has {robot.n_joints}"
        )
    tol = math.radians(_LIMIT_TOL_DEG)
    bad = np.flatnonzero((box[:, 0] < robot.q_min - tol) | (box[:, 1] > robot.q_max + tol))
    if bad.size:
        j = int(bad[0])
        raise InputError(
            f"joint box joint {j + 1}: {_deg_range(box[j, 0], box[j, 1])} is outside the "
            f"limits of robot {robot.name!r}, {_deg_range(robot.q_min[j], robot.q_max[j])}"
        )


def _deg_range(lo: float, hi: float) -> str:
    return f"{math.degrees(lo):.6g}:{math.degrees(hi):.6g} deg"


# --- parsing option text -------------------------------------------------------------------


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def joint_box_from_text(robot: Robot, text: str) -> FloatArray:
    """Parse a ``--joint-box`` value: ``joint:low:high`` in deg, comma-separated.

    E.g. ``"1:-30:90,2:-50:50,4:-4:4"``. Joints are numbered from 1; joints not named keep the
    robot's limits. Each range must have ``low < high`` and lie within the robot's limits.

    Returns
    -------
    array of shape (n_joints, 2)
        ``[low, high]`` per joint (rad).
    """
    opt = "--joint-box"
    n = robot.n_joints
    box = np.stack([robot.q_min, robot.q_max], axis=1)
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise InputError(f"{opt}: {text!r} has an empty entry; expected joint:low:high (deg), ...")
    seen: set[int] = set()
    for item in items:
        fields = item.split(":")
        if len(fields) != 3:
            raise InputError(f"{opt}: {item!r} must be joint:low:high (deg), e.g. 1:-30:90")
        try:
            joint = int(fields[0])
        except ValueError:
            raise InputError(f"{opt}: joint {fields[0].strip()!r} in {item!r} is not a "
                             f"joint number 1..{n}") from None  # fmt: skip
        if not 1 <= joint <= n:
            raise InputError(f"{opt}: joint {joint} in {item!r} is unknown; robot "
                             f"{robot.name!r} has joints 1..{n}")  # fmt: skip
        if joint in seen:
            raise InputError(f"{opt}: joint {joint} is given twice")
        seen.add(joint)
        lo, hi = (_number(f, f"{opt} {item!r}") for f in fields[1:])
        if lo >= hi:
            raise InputError(f"{opt}: joint {joint} low {lo:g} deg must be below high {hi:g} deg")
        j = joint - 1
        lim_lo, lim_hi = math.degrees(robot.q_min[j]), math.degrees(robot.q_max[j])
        if lo < lim_lo - _LIMIT_TOL_DEG or hi > lim_hi + _LIMIT_TOL_DEG:
            raise InputError(
                f"{opt}: joint {joint} range {lo:g}:{hi:g} deg is outside the robot's limits "
                f"{lim_lo:g}:{lim_hi:g} deg"
            )
        # A value typed as the limit itself is the limit, not the round-off of its conversion.
        box[j, 0] = robot.q_min[j] if abs(lo - lim_lo) <= _LIMIT_TOL_DEG else math.radians(lo)
        box[j, 1] = robot.q_max[j] if abs(hi - lim_hi) <= _LIMIT_TOL_DEG else math.radians(hi)
    return box


def box_from_text(text: str, option: str) -> FloatArray:
    """Parse a box ``"xmin,xmax,ymin,ymax,zmin,zmax"`` (mm), e.g. for ``--workspace``.

    Parameters
    ----------
    text : str
        Six comma-separated numbers (mm).
    option : str
        The option's name for error messages, e.g. ``"--workspace"``.

    Returns
    -------
    array of shape (3, 2)
        Rows x, y, z, each ``[min, max]`` (mm).
    """
    fields = text.split(",")
    if len(fields) != 6:
        raise InputError(
            f"{option}: {text!r} has {len(fields)} value{'s' if len(fields) > 1 else ''}; "
            "expected 6, "
            "xmin,xmax,ymin,ymax,zmin,zmax (mm)"
        )
    box = np.array([_number(f, option) for f in fields]).reshape(3, 2)
    for i, axis in enumerate(_AXES):
        if box[i, 0] >= box[i, 1]:
            raise InputError(f"{option}: {axis}min {box[i, 0]:g} mm must be below "
                             f"{axis}max {box[i, 1]:g} mm")  # fmt: skip
    return box


# --- geometry of the candidates -----------------------------------------------------------


def joint_origins(robot: Robot, q: ArrayLike) -> FloatArray:
    """World coordinates of the origins of the MDH frames 1..n, shape (n_poses, n_joints, 3), mm.

    Frame ``i``'s origin lies on joint ``i``'s axis; frame ``n``'s is the flange
    (``kinematics.forward(robot, q)[:, :3, 3]``). Composed as :mod:`robcal.robot` states,
    ``Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(y, beta[i-1]) Rot(z, theta[i] + q[i])
    Trans(z, d[i])`` after the base transform, vectorized over poses, looping over joints.
    """
    qa = robot.check_configurations(q)
    return _origins(robot, qa, slice(0, 3))


def _origins(robot: Robot, q: FloatArray, rows: slice) -> FloatArray:
    """The ``rows`` (world coordinates) of the frame origins 1..n: (n_poses, n_joints, k)."""
    return np.ascontiguousarray(frames(robot, q)[1][:, :, rows])


def singularity_margin(robot: Robot, q: ArrayLike) -> FloatArray:
    """The smallest singular value of the scaled joint Jacobian ``[J_v / L; J_w]``, shape (n,).

    ``J_v`` (mm/rad) and ``J_w`` (rad/rad) are :func:`robcal.compensation.joint_jacobian`'s
    rows, ``L`` (mm) is :func:`robcal.compensation.length_scale`. Dimensionless; 0 at a
    singularity. For fewer than six joints, the ``n``-th (smallest) of the ``n`` singular
    values. See the module docstring for what values mean on the ER20-C10.

    Parameters
    ----------
    robot : Robot
    q : array of shape (n_poses, n_joints)
        Joint angles (rad).
    """
    qa = robot.check_configurations(q)
    scale = length_scale(robot)
    out = np.empty(qa.shape[0])
    for start in range(0, qa.shape[0], _CHUNK):  # bounds the parameter Jacobian's memory
        _, J = joint_jacobian(robot, qa[start : start + _CHUNK])
        J[:, :3] /= scale
        out[start : start + _CHUNK] = np.linalg.svd(J, compute_uv=False)[:, -1]
    return out


def cable_mask(points: ArrayLike, anchor: ArrayLike, cable: tuple[float, float]) -> BoolArray:
    """Which points an anchor's cable reaches: ``min <= |point - anchor| <= max``.

    Parameters
    ----------
    points : array of shape (n_poses, 3)
        Tool points (mm, world frame).
    anchor : array of shape (3,)
        Anchor position (mm, world frame).
    cable : (float, float)
        Cable length range ``(min, max)`` (mm).

    Returns
    -------
    array of shape (n_poses,), bool
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"points have shape {p.shape}, expected (n_poses, 3)")
    a = _read_only(anchor, (3,), "anchor")
    lo, hi = _read_only(cable, (2,), "cable length range")
    if not 0 < lo < hi:
        raise InputError(
            f"cable length range must be min > 0 and min < max (mm), got {lo:g}:{hi:g}"
        )
    length = np.linalg.norm(p - a, axis=1)
    return np.asarray((length >= lo) & (length <= hi))


# --- sampling -----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Pool:
    """Accepted candidate poses and how many were drawn to find them.

    Attributes
    ----------
    q : array of shape (n, n_joints)
        Accepted configurations (rad), in the order they were drawn.
    points : array of shape (n, 3)
        Their tool points (mm, world frame).
    drawn : int
        Poses drawn up to and including the last accepted one.
    rejected : dict of str to int
        Rejected poses per active constraint (keys from :data:`REASONS`, in that order), each
        pose counted under the first constraint that refused it:
        ``drawn == n + sum(rejected.values())``.
    label : array of shape (n,) or None
        For contact candidates (:mod:`robcal.planning.contact`): each pose's plane or socket
        (an index into the plan's labels); None for free poses.
    """

    q: FloatArray
    points: FloatArray
    drawn: int
    rejected: dict[str, int] = field(default_factory=dict)
    label: NDArray[np.intp] | None = None

    def __post_init__(self) -> None:
        self.q.setflags(write=False)
        self.points.setflags(write=False)


def _active(constraints: Constraints) -> tuple[str, ...]:
    on = {
        "workspace": constraints.workspace is not None,
        "floor": constraints.floor is not None,
        "singularity": bool(constraints.singularity),
    }
    return tuple(r for r in REASONS if on[r])


def _first_refusal(
    robot: Robot, constraints: Constraints, q: FloatArray, points: FloatArray
) -> NDArray[np.int64]:
    """Index into :data:`REASONS` of the first constraint refusing each pose, -1 if none."""
    reason = np.full(q.shape[0], -1, dtype=np.int64)
    ws = constraints.workspace
    if ws is not None:
        inside = np.all((points >= ws[:, 0]) & (points <= ws[:, 1]), axis=1)
        reason[~inside] = REASONS.index("workspace")
    if constraints.floor is not None:
        todo = np.flatnonzero(reason < 0)
        z = _origins(robot, q[todo], slice(2, 3))[:, :, 0]
        low = (z.min(axis=1) < constraints.floor) | (points[todo, 2] < constraints.floor)
        reason[todo[low]] = REASONS.index("floor")
    if constraints.singularity:
        todo = np.flatnonzero(reason < 0)
        singular = singularity_margin(robot, q[todo]) < constraints.singularity
        reason[todo[singular]] = REASONS.index("singularity")
    return reason


def sample_pool(
    robot: Robot,
    constraints: Constraints,
    n: int,
    rng: np.random.Generator,
    max_draws: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Pool:
    """Draw poses uniformly in the joint box until ``n`` satisfy the constraints.

    Parameters
    ----------
    robot : Robot
    constraints : Constraints
        Its joint box must lie within the robot's limits. ``cable`` is not applied here (see
        :func:`cable_mask`).
    n : int
        Candidates wanted, at least 1.
    rng : numpy.random.Generator
    max_draws : int, optional
        Most poses to draw (default ``50 n``); if they hold fewer than ``n`` acceptable poses,
        an :class:`~robcal.errors.InputError` says which constraints rejected them.
    progress : callable, optional
        Called with (accepted, n) after each batch of draws, for a caller to show; a Ctrl-C
        (``KeyboardInterrupt``) between batches ends the draws.

    Returns
    -------
    Pool
        The first ``n`` acceptable poses of the draws, their tool points and the counts.

    Raises
    ------
    robcal.sizes.SizeError
        Before any draw, when ``n`` candidates and the rows a plan keeps of each
        (:func:`robcal.sizes.candidate_bytes`) will not fit in memory.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"number of candidates must be a whole number of at least 1, got {n!r}")
    n = int(n)
    require(n, candidate_bytes(robot.n_joints), "--candidates", "candidates")
    limit = 50 * n if max_draws is None else max_draws
    if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < n:
        raise InputError(f"max_draws must be a whole number of at least n = {n}, got {limit!r}")
    check_constraints(robot, constraints)
    active = _active(constraints)
    low, high = constraints.joint_box[:, 0], constraints.joint_box[:, 1]
    counts = np.zeros(len(REASONS), dtype=np.int64)
    kept_q: list[FloatArray] = []
    kept_p: list[FloatArray] = []
    accepted = drawn = 0
    while accepted < n and drawn < limit:
        rate = (accepted + 1) / (drawn + 2)  # acceptance so far, a pessimistic start
        size = min(limit - drawn, _BATCH, math.ceil(1.1 * (n - accepted) / rate) + 64)
        q = rng.uniform(low, high, (size, robot.n_joints))
        points = tool_points(robot, q)
        reason = _first_refusal(robot, constraints, q, points)
        ok = np.flatnonzero(reason < 0)
        if accepted + ok.size >= n:  # stop the counts at the draw that completes the pool
            size = int(ok[n - accepted - 1]) + 1
            ok, reason = ok[: n - accepted], reason[:size]
        counts += np.bincount(reason[reason >= 0], minlength=len(REASONS))
        kept_q.append(q[ok])
        kept_p.append(points[ok])
        accepted += ok.size
        drawn += size
        if progress is not None:
            progress(accepted, n)
    rejected = {r: int(counts[REASONS.index(r)]) for r in active}
    if accepted < n:
        raise InputError(_too_few(accepted, drawn, n, rejected))
    return Pool(np.concatenate(kept_q), np.concatenate(kept_p), drawn, rejected)


def _too_few(accepted: int, drawn: int, n: int, rejected: dict[str, int]) -> str:
    """The sentence for a pool that ``max_draws`` could not fill."""
    ranked = sorted(((c, r) for r, c in rejected.items() if c > 0), key=lambda cr: -cr[0])
    why = ", ".join(
        f"{_PHRASES[r]} rejected {c:,}" if i == 0 else f"{_PHRASES[r]} {c:,}"
        for i, (c, r) in enumerate(ranked)
    )
    hint = _HINTS[ranked[0][1]] if ranked else "widen the joint box"
    return (
        f"only {accepted:,} of {drawn:,} drawn poses satisfy the constraints, {n:,} are needed "
        f"({why}): {hint}"
    )


def satisfied(
    robot: Robot, constraints: Constraints, q: ArrayLike, points: ArrayLike
) -> NDArray[np.bool_]:
    """Which poses ``q`` (with tool points ``points``) pass the joint box and every constraint
    but the cable (that one depends on the anchor: :func:`cable_mask`)."""
    qa = np.asarray(q, dtype=np.float64)
    box = constraints.joint_box
    inside = np.all((qa >= box[:, 0]) & (qa <= box[:, 1]), axis=1)
    out = np.zeros(qa.shape[0], dtype=bool)
    idx = np.flatnonzero(inside)
    if idx.size:
        p = np.asarray(points, dtype=np.float64)[idx]
        out[idx] = _first_refusal(robot, constraints, qa[idx], p) < 0
    return out
