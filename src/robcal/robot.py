"""The robot model: modified Denavit-Hartenberg (MDH) chain, base transform and tool point.

Convention (Craig; the seed's eq. 1). Joint ``i`` (1-based) is reached from frame ``i-1`` by::

    T[i-1, i] = Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(y, beta[i-1]) Rot(z, theta[i] + q[i])
                Trans(z, d[i])

``beta`` is Hayati's extra rotation about y, zero in the nominal models; it lets a calibration tilt
an axis that is nominally parallel to the one before without the huge ``d`` and ``a`` an MDH
chain would need. Without it the chain is the seed's eq. 1.

so the twist and length that precede joint ``i`` carry the index ``i-1`` and the joint's own offset
and distance carry ``i``. Parameter names follow this indexing exactly, which makes the seed's
subsets readable as written: for a 6-joint robot the names are ``alpha[0]..alpha[5]``,
``a[0]..a[5]``, ``theta[1]..theta[6]`` and ``d[1]..d[6]``.

The world (base) frame is reached from frame 0 through ``base``: a translation ``base.x/y/z`` (mm)
and fixed-axis angles ``base.rx/ry/rz`` (rad), ``R = Rz(rz) Ry(ry) Rx(rx)``. The tool point is
``tool.x/y/z`` (mm) in the flange frame ``n``.

Inside robcal lengths are millimetres and angles radians.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.masses import GRAVITY, LinkMass, Payload
from robcal.parameters import Parameter, default_tolerance, with_tolerances

FloatArray = NDArray[np.float64]

BASE_NAMES = ("base.x", "base.y", "base.z", "base.rx", "base.ry", "base.rz")
BASE_KINDS = ("length", "length", "length", "angle", "angle", "angle")
TOOL_NAMES = ("tool.x", "tool.y", "tool.z")
KINDS = ("alpha", "a", "theta", "d")

#: The plausible range of a robot's reach (sum of |a|, |d| and |tool|), mm: the robot readers
#: (:mod:`robcal.io.robot_file`, :mod:`robcal.io.urdf_import`) refuse a model outside it.
REACH_MM = (20.0, 50_000.0)

#: The geometric blocks, in the order of :meth:`Robot.to_vector`: field of :class:`Robot`,
#: whether it has one entry per joint, and the kind of its entries. Hayati's ``beta`` comes last
#: so that adding it moved no earlier index.
GEOMETRY = (
    ("alpha", True, "angle"),
    ("a", True, "length"),
    ("theta", True, "angle"),
    ("d", True, "length"),
    ("base", False, "length"),
    ("tool", False, "length"),
    ("beta", True, "angle"),
)
_FIXED_SIZES = {"base": 6, "tool": 3}


def geometry_layout(n_joints: int) -> dict[str, slice]:
    """Where each geometric block sits in :meth:`Robot.to_vector` (field -> slice)."""
    out, start = {}, 0
    for field_name, per_joint, _ in GEOMETRY:
        size = n_joints if per_joint else _FIXED_SIZES[field_name]
        out[field_name] = slice(start, start + size)
        start += size
    return out


def _geometry_name(field_name: str, j: int) -> str:
    """Name of entry ``j`` (0-based) of a geometric block, in Craig's MDH indexing."""
    if field_name == "base":
        return BASE_NAMES[j]
    if field_name == "tool":
        return TOOL_NAMES[j]
    return f"{field_name}[{j + 1 if field_name in ('theta', 'd') else j}]"


def _geometry_record(field_name: str, kind: str, j: int, value: float) -> Parameter:
    name = _geometry_name(field_name, j)
    if field_name == "base":
        return Parameter(name, BASE_KINDS[j], "base", None, value)
    if field_name == "tool":
        return Parameter(name, kind, "tool", None, value)
    tol = default_tolerance(field_name, kind)
    return Parameter(name, kind, field_name, j + 1, value, tol)


def _frozen(values: ArrayLike, n: int, what: str) -> FloatArray:
    arr = np.array(values, dtype=np.float64).reshape(-1)
    if arr.shape != (n,):
        raise InputError(f"{what} has {arr.size} values, expected {n}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} holds a value that is not finite: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def mdh_names(n_joints: int) -> list[str]:
    """Names of the ``4 n`` MDH parameters, grouped by kind: alphas, a's, thetas, d's."""
    return [_geometry_name(f, j) for f in KINDS for j in range(n_joints)]


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial chain of revolute joints in MDH form.

    Parameters
    ----------
    name : str
        Short identifier, e.g. ``"er20_c10"``.
    alpha, a, theta, d : array of shape (n_joints,)
        MDH parameters; ``alpha[j]``, ``a[j]`` precede joint ``j+1`` (rad, mm), ``theta[j]`` is
        joint ``j+1``'s angle offset (rad) and ``d[j]`` its offset along its axis (mm).
    q_min, q_max : array of shape (n_joints,)
        Joint limits (rad).
    base : array of shape (6,)
        World-from-frame-0 transform: x, y, z (mm), rx, ry, rz (rad), ``R = Rz Ry Rx``.
    tool : array of shape (3,)
        Tool point in the flange frame (mm).
    joint_names : tuple of str
    source : str
        Where the nominal values come from.
    beta : array of shape (n_joints,), optional
        Hayati's rotation about y before joint ``j+1``'s ``theta`` (rad); default zeros.
    tolerances : tuple of (str, float or None)
        Tolerances stated for this robot (internal units), applied over
        :data:`robcal.parameters.DEFAULT_TOLERANCES` by
        :func:`robcal.parameters.with_tolerances`: keys are parameter names, blocks or kinds.
    masses : tuple of LinkMass, optional
        Each link's mass (kg) and centre of mass (mm, in the link's own MDH frame: ``masses[j]``
        in frame ``j + 1``), one per joint, or empty when unknown (:mod:`robcal.gravity`).
    payload : Payload, optional
        The payload the flange carries (kg; centre of mass in mm, flange frame), if stated.
    gravity : tuple of 3 floats
        Gravity in the world frame (m/s^2); default :data:`robcal.masses.GRAVITY` (``-z``).
    mass_source : str
        Where the link masses come from.
    compliance : array of shape (n_joints,), optional
        Joint compliance under gravity (rad/(N m)), identified by ``--extras compliance``:
        joint ``j`` turns by ``compliance[j] * tau_j(q)`` under the gravity torque of the link
        masses and the payload (:mod:`robcal.problems.compliance`). Zeros by default: a rigid
        robot. Not part of :meth:`to_vector` (the geometry).

    Notes
    -----
    Robots compare by identity (``eq=False``): their fields are arrays.
    """

    name: str
    alpha: FloatArray
    a: FloatArray
    theta: FloatArray
    d: FloatArray
    q_min: FloatArray
    q_max: FloatArray
    base: FloatArray = field(default_factory=lambda: np.zeros(6))
    tool: FloatArray = field(default_factory=lambda: np.zeros(3))
    joint_names: tuple[str, ...] = ()
    source: str = ""
    beta: FloatArray = field(default_factory=lambda: np.zeros(0))
    tolerances: tuple[tuple[str, float | None], ...] = ()
    masses: tuple[LinkMass, ...] = ()
    payload: Payload | None = None
    gravity: tuple[float, float, float] = GRAVITY
    mass_source: str = ""
    compliance: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = np.asarray(self.alpha).size
        if n < 1:
            raise InputError(f"robot {self.name!r} has no joints")
        self._check_masses(n)
        if np.asarray(self.compliance).size == 0:
            object.__setattr__(self, "compliance", np.zeros(n))
        object.__setattr__(
            self, "compliance", _frozen(self.compliance, n, f"robot {self.name!r} compliance")
        )
        if np.asarray(self.beta).size == 0:
            object.__setattr__(self, "beta", np.zeros(n))
        object.__setattr__(self, "beta", _frozen(self.beta, n, f"robot {self.name!r} beta"))
        for kind in ("alpha", "a", "theta", "d", "q_min", "q_max"):
            object.__setattr__(
                self, kind, _frozen(getattr(self, kind), n, f"robot {self.name!r} {kind}")
            )
        object.__setattr__(self, "base", _frozen(self.base, 6, f"robot {self.name!r} base"))
        object.__setattr__(self, "tool", _frozen(self.tool, 3, f"robot {self.name!r} tool"))
        bad = np.flatnonzero(self.q_min > self.q_max)
        if bad.size:
            j = int(bad[0])
            raise InputError(
                f"robot {self.name!r} joint {j + 1}: limit min {np.degrees(self.q_min[j]):g} deg "
                f"is above max {np.degrees(self.q_max[j]):g} deg"
            )
        names = tuple(self.joint_names) or tuple(f"j{j + 1}" for j in range(n))
        if len(names) != n:
            raise InputError(f"robot {self.name!r} has {len(names)} joint names for {n} joints")
        object.__setattr__(self, "joint_names", names)

    def _check_masses(self, n: int) -> None:
        masses = tuple(self.masses)
        if masses and len(masses) != n:
            raise InputError(f"robot {self.name!r} has {len(masses)} link masses for {n} joints")
        if not all(isinstance(m, LinkMass) for m in masses):
            raise InputError(f"robot {self.name!r}: every link mass must be a robcal LinkMass")
        if self.payload is not None and not isinstance(self.payload, Payload):
            raise InputError(f"robot {self.name!r}: the payload must be a robcal Payload or None")
        g = tuple(float(v) for v in np.asarray(self.gravity, dtype=np.float64).reshape(-1))
        if len(g) != 3 or not all(np.isfinite(g)):
            raise InputError(f"robot {self.name!r}: gravity must be 3 finite numbers (m/s^2)")
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "gravity", g)

    # --- sizes and names -------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self.alpha.size)

    def parameters(self) -> list[Parameter]:
        """Every geometric parameter as a record (name, kind, block, joint, value), in the
        order of :meth:`to_vector`: MDH (``4 n``), base (6), tool (3), then ``beta`` (``n``)."""
        records = [
            _geometry_record(f, kind, j, float(v))
            for f, _, kind in GEOMETRY
            for j, v in enumerate(getattr(self, f))
        ]
        return with_tolerances(records, self.tolerances)

    def parameter_names(self) -> list[str]:
        """Names of every geometric parameter, in the order of :meth:`to_vector`."""
        return [p.name for p in self.parameters()]

    def parameter_units(self) -> list[str]:
        """Unit of each parameter of :meth:`parameter_names` (``"rad"`` or ``"mm"``)."""
        return [p.unit for p in self.parameters()]

    @property
    def n_parameters(self) -> int:
        """Length of :meth:`to_vector`."""
        return int(geometry_layout(self.n_joints)["beta"].stop)

    # --- vector view ------------------------------------------------------------------------
    def to_vector(self) -> FloatArray:
        """Every geometric parameter as one vector (rad and mm), blocks in :data:`GEOMETRY`
        order."""
        return np.concatenate([getattr(self, f) for f, _, _ in GEOMETRY])

    def with_vector(self, vector: ArrayLike) -> Robot:
        """A copy whose geometric parameters are ``vector`` (order of :meth:`to_vector`)."""
        v = np.asarray(vector, dtype=np.float64)
        if v.shape != (self.n_parameters,):
            raise InputError(
                f"parameter vector has shape {v.shape}, expected ({self.n_parameters},)"
            )
        parts: dict[str, Any] = {f: v[s] for f, s in geometry_layout(self.n_joints).items()}
        return replace(self, **parts)

    def with_errors(self, errors: Mapping[str, float]) -> Robot:
        """A copy with ``errors`` (name -> value in rad or mm) added to the named parameters."""
        names = self.parameter_names()
        index = {n: i for i, n in enumerate(names)}
        v = self.to_vector().copy()
        for name, value in errors.items():
            if name not in index:
                raise InputError(f"unknown parameter {name!r} for robot {self.name!r}")
            v[index[name]] += value
        return self.with_vector(v)

    def with_tool(self, tool: Sequence[float]) -> Robot:
        """A copy with the tool point ``tool`` (mm, flange frame)."""
        return replace(self, tool=np.asarray(tool, dtype=np.float64))

    def check_configurations(self, q: ArrayLike, what: str = "q") -> FloatArray:
        """Return ``q`` as a float array of shape ``(n_poses, n_joints)`` or raise a clear error."""
        arr = np.asarray(q, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.n_joints:
            raise InputError(
                f"{what} has shape {arr.shape}; "
                f"robot {self.name!r} needs (n_poses, {self.n_joints})"
            )
        if not np.all(np.isfinite(arr)):
            row = int(np.argwhere(~np.isfinite(arr))[0, 0])
            raise InputError(f"{what} row {row} holds a value that is not finite")
        return arr


def parallel_betas(robot: Robot, tol: float = 1e-9) -> list[str]:
    """``beta[j]`` for every joint ``j + 1`` whose axis is nominally parallel to joint ``j``'s.

    Those are the joints where MDH's ``d`` cannot describe a small tilt about ``y`` without
    huge compensating lengths, and where Hayati's ``beta`` can.
    """
    return [f"beta[{j}]" for j in range(1, robot.n_joints) if abs(np.sin(robot.alpha[j])) < tol]
