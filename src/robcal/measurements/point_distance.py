"""Distance from the tool point to a fixed anchor: a draw-wire (pull-wire) sensor (seed eq. 7),
with the sensor's own errors.

A station reads ``offset + (1 + scale) * L + quad * L**2``, where ``L`` is the geometric cable
length (mm) from the anchor ``A`` (mm, world frame, unknown and identified) to the tool point
``p`` (mm, world frame); ``offset`` is the cable length at the sensor's zero (mm), ``scale`` a
relative scale error (dimensionless) and ``quad`` the second-degree term of the sensor's
characteristic (1/mm). A plain distance is ``offset = scale = quad = radius = 0``.

**The pulley exit.** With ``radius = 0`` the cable leaves through a point, ``L = |p - A|``. With
a radius ``r`` it leaves over a guide pulley that swivels about the station's fixed unit
``axis`` ``e`` (default the base z axis): the cable arrives from the drum along ``e`` and meets
the pulley at ``A`` (on the swivel axis, tangent to ``e``); the pulley plane always holds ``e``
and ``p``. With ``d = p - A``, ``h = d.e``, ``rho = |d - h e|`` and ``w = (d - h e) / rho`` (the
unit vector perpendicular to ``e`` towards ``p``), the pulley centre is ``C = A + r w``; in the
pulley plane ``p - C = (h, rho - r)`` along ``(e, w)``, ``D^2 = h^2 + (rho - r)^2``, and

* the straight cable from the tangent point ``T`` to ``p``: ``s = sqrt(D^2 - r^2)
  = sqrt(|d|^2 - 2 r rho)``;
* the wrap angle on the pulley from ``A`` to ``T``: ``phi = atan2(rho - r, h) + atan2(r, s)``,
  i.e. ``cos phi = (h s - (rho - r) r) / D^2``, ``sin phi = ((rho - r) s + h r) / D^2``
  (``phi`` is also the angle between ``e`` and the free cable);
* ``L = r phi + s``.

Its derivatives are ``dL/dp = t = cos(phi) e + sin(phi) w`` (the free cable's unit direction),
``dL/dA = -t`` and ``dL/dr = phi - sin(phi)``; at ``r = 0`` the model is exactly today's
``|p - A|`` (``t`` the unit vector from ``A`` to ``p``, ``phi`` the angle between ``e`` and it).

The model assumes: the swivel axis direction is known and fixed (it is not identified); the
cable arrives along it, so ``A`` lies on it; the pulley turns freely about it, so its plane
holds the tool point; the cable is straight from ``T`` to ``p`` (no sag), inextensible, without
friction on the pulley, and ``r`` is the radius to the cable's centre line; ``p`` lies outside
the pulley (``s > 0``). A negative ``r`` is the same formulas continued through zero (a pulley on
the far side), accepted so that a fit can cross zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, block_records

FloatArray = NDArray[np.float64]

NAMES = (
    "anchor.x", "anchor.y", "anchor.z", "sensor.offset", "sensor.scale", "sensor.quad",
    "sensor.radius",
)  # fmt: skip
KINDS = ("length", "length", "length", "length", "scale", "per_length", "length")
UNITS = ("mm", "mm", "mm", "mm", "1", "1/mm", "mm")
#: Parameters of one station, in the order of :meth:`PointDistance.to_vector`.
N_OWN = len(NAMES)
#: Each sensor term and its position in a station's vector (what ``--extras`` selects).
TERMS = {"offset": 3, "scale": 4, "quad": 5, "radius": 6}
#: The swivel axis of a station's guide pulley unless one is given: the base z axis.
DEFAULT_AXIS = (0.0, 0.0, 1.0)
#: The paper's reading variance R = 1e-4 mm^2, as a standard deviation (mm).
DEFAULT_SIGMA_MM = 0.01
INSTRUMENT = "draw-wire sensor"
FRAME_NOTE = "distances to a fixed anchor do not see where the base frame is"


def _station_names(label: str | None) -> list[str]:
    if label is None:
        return list(NAMES)
    return [f"{n.split('.')[0]}[{label}].{n.split('.')[1]}" for n in NAMES]


def _station_records(values: FloatArray, label: str | None) -> list[Parameter]:
    """anchor.x/y/z (block ``anchor``) and sensor.offset/scale/quad/radius (block ``sensor``)."""
    names = _station_names(label)
    return (block_records(names[:3], KINDS[:3], "anchor", values[:3])
            + block_records(names[3:], KINDS[3:], "sensor", values[3:]))  # fmt: skip


def _term_index(term: str) -> int:
    if term not in TERMS:
        raise InputError(f"unknown sensor term {term!r}; expected {', '.join(TERMS)}")
    return TERMS[term]


def _unit_axis(axis: Sequence[float] | FloatArray) -> tuple[float, float, float]:
    e = np.asarray(axis, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(e)) if e.shape == (3,) and np.all(np.isfinite(e)) else 0.0
    if n == 0.0:
        raise InputError(
            f"the pulley's swivel axis must be three finite numbers, not all zero, got {axis!r}"
        )
    e = e / n
    return float(e[0]), float(e[1]), float(e[2])


def _perpendicular(axis: FloatArray) -> FloatArray:
    """A unit vector perpendicular to each unit vector ``axis`` (..., 3)."""
    helper = np.where(np.abs(axis[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    v = np.cross(axis, helper)
    return np.asarray(v / np.linalg.norm(v, axis=-1, keepdims=True))


def pulley_cable(
    diff: ArrayLike, axis: ArrayLike, radius: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cable length over a swivelling guide pulley, and its derivatives (see the module notes).

    Parameters
    ----------
    diff : array of shape (..., 3)
        Tool point minus anchor, ``p - A`` (mm).
    axis : array of shape (3,) or (..., 3)
        Unit swivel axis ``e`` of the pulley (where the cable arrives from the drum).
    radius : float or array of shape (...)
        Pulley radius ``r`` (mm); 0 gives ``|p - A|``.

    Returns
    -------
    length : array of shape (...)
        ``L = r phi + s`` (mm).
    direction : array of shape (..., 3)
        ``dL/dp = t = cos(phi) e + sin(phi) w``, the free cable's unit direction (mm/mm);
        ``dL/dA = -t``.
    d_radius : array of shape (...)
        ``dL/dr = phi - sin(phi)`` (mm/mm).

    Raises
    ------
    InputError
        When a tool point lies within the pulley's radius of its centre (``s <= 0``, ``r != 0``).
    """
    d = np.asarray(diff, dtype=np.float64)
    e = np.asarray(axis, dtype=np.float64)
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), d.shape[:-1])
    h = np.einsum("...c,...c->...", d, np.broadcast_to(e, d.shape))
    perp = d - h[..., None] * e
    rho = np.sqrt(np.einsum("...c,...c->...", perp, perp))
    on_axis = rho == 0.0
    w = np.where(on_axis[..., None], _perpendicular(np.broadcast_to(e, d.shape)),
                 perp / np.where(on_axis, 1.0, rho)[..., None])  # fmt: skip
    s2 = np.einsum("...c,...c->...", d, d) - 2.0 * rho * r
    inside = (s2 <= 0.0) & (r != 0.0)
    if np.any(inside):
        i = np.unravel_index(int(np.flatnonzero(inside)[0]), inside.shape)[-1]
        raise InputError(
            f"pose {int(i)}: the tool point lies within the pulley's radius of its centre"
        )
    s = np.sqrt(np.maximum(s2, 0.0))
    u = rho - r
    D2 = h * h + u * u
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.where(D2 > 0.0, (h * s - u * r) / D2, 1.0)
        sin = np.where(D2 > 0.0, (u * s + h * r) / D2, 0.0)
    phi = np.arctan2(sin, cos)
    phi = np.where(phi < -0.5 * np.pi, phi + 2.0 * np.pi, phi)
    length = s + np.where(r == 0.0, 0.0, r * phi)
    direction = cos[..., None] * e + sin[..., None] * w
    return np.asarray(length), np.asarray(direction), np.asarray(phi - sin)


def _radius_slope(diff: FloatArray, length: FloatArray, axis: FloatArray) -> FloatArray:
    """``dL/dr = phi - sin(phi)`` at radius 0 (as :func:`pulley_cable` gives it): the cable then
    points along ``diff``, at the angle ``phi`` from the swivel axis."""
    h = diff @ axis
    rho = np.linalg.norm(diff - h[:, None] * axis, axis=1)
    return np.asarray(np.arctan2(rho, h) - rho / length)


def _readings_many(points: FloatArray, per: FloatArray, axis: FloatArray) -> FloatArray:
    """Readings of station parameters ``per`` (s, p, 7) at ``points`` (s, p, 3) -> (s, p)."""
    diff = points - per[..., 0:3]
    r = per[..., 6]
    if np.any(r != 0.0):
        L = pulley_cable(diff, axis, r)[0]
    else:
        L = np.sqrt(np.einsum("spc,spc->sp", diff, diff))
    return np.asarray((1.0 + per[..., 4]) * L + per[..., 3] + per[..., 5] * L * L)


def _anchor_frame(n_points: int, n_own: int) -> tuple[FloatArray, FloatArray]:
    """A tool point relative to the first station's anchor, ``p - anchor``: d / d point (the
    identity, 3 x 3) and d / d own (n, 3, n_own), -1 on that anchor's x, y, z."""
    d_own = np.zeros((n_points, 3, n_own))
    for c in range(3):
        d_own[:, c, c] = -1.0
    return np.eye(3), d_own


@dataclass(frozen=True)
class PointDistance:
    """A draw-wire sensor: the cable length from one anchor to the tool point, as read.

    Parameters
    ----------
    anchor : array of shape (3,)
        Anchor position in the world frame (mm): where the cable leaves the sensor (with a
        pulley: where it meets the pulley, on the swivel axis).
    offset : float
        Reading at zero cable length (mm).
    scale : float
        Relative scale error of the reading (dimensionless).
    sigma : float
        Stated standard deviation of one reading (mm); the paper's 0.01 mm by default.
    quad : float, keyword only
        Second-degree term of the reading, ``quad * L**2`` (1/mm).
    radius : float, keyword only
        Radius of the guide pulley the cable leaves over (mm); 0 for a point exit.
    axis : 3 floats, keyword only
        Swivel axis of the pulley, the direction the cable arrives from the drum in (world
        frame, any length; stored as a unit vector). Known and fixed: not identified.
    """

    anchor: tuple[float, float, float]
    offset: float = 0.0
    scale: float = 0.0
    sigma: float = DEFAULT_SIGMA_MM
    quad: float = field(default=0.0, kw_only=True)
    radius: float = field(default=0.0, kw_only=True)
    axis: tuple[float, float, float] = field(default=DEFAULT_AXIS, kw_only=True)
    n_outputs = 1
    instrument = INSTRUMENT
    frame_note = FRAME_NOTE

    def __post_init__(self) -> None:
        a = np.asarray(self.anchor, dtype=np.float64).reshape(-1)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise InputError(
                f"the anchor must be three finite numbers x, y, z (mm), got {self.anchor}"
            )
        object.__setattr__(self, "anchor", (float(a[0]), float(a[1]), float(a[2])))
        for name in ("offset", "scale", "quad", "radius"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "axis", _unit_axis(self.axis))

    def parameters(self) -> list[Parameter]:
        """The model's own parameters as records, in the order of :meth:`to_vector`."""
        return _station_records(self.to_vector(), None)

    @staticmethod
    def parameter_names() -> list[str]:
        """Names of the model's own parameters, in the order of :meth:`to_vector`."""
        return list(NAMES)

    @staticmethod
    def parameter_units() -> list[str]:
        """Units of the model's own parameters."""
        return list(UNITS)

    @staticmethod
    def term_names(term: str) -> list[str]:
        """The name of one sensor term's record: ``offset``, ``scale``, ``quad`` or ``radius``."""
        return [NAMES[_term_index(term)]]

    def to_vector(self) -> FloatArray:
        """The parameters as a vector, shape (7,): anchor x, y, z, offset, scale, quad, radius."""
        return np.array(
            [*self.anchor, self.offset, self.scale, self.quad, self.radius], dtype=np.float64
        )

    @staticmethod
    def from_vector(v: ArrayLike) -> PointDistance:
        """The model whose parameters are ``v`` (order of :meth:`parameter_names`)."""
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (N_OWN,):
            raise InputError(f"point-distance parameters have shape {a.shape}, expected ({N_OWN},)")
        return PointDistance((float(a[0]), float(a[1]), float(a[2])), float(a[3]), float(a[4]),
                             quad=float(a[5]), radius=float(a[6]))  # fmt: skip

    def with_vector(self, v: ArrayLike) -> PointDistance:
        """The same station (sigma, axis) with parameters ``v`` (see :meth:`from_vector`)."""
        a = PointDistance.from_vector(v)
        return replace(self, anchor=a.anchor, offset=a.offset, scale=a.scale, quad=a.quad,
                       radius=a.radius)  # fmt: skip

    def frame_jacobians(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """How a tool point is taken into the station's frame (the point relative to the
        anchor): d / d point (3, 3) and d / d own (n, 3, 7)."""
        return _anchor_frame(np.asarray(points).shape[0], N_OWN)

    def stands_at(self) -> tuple[FloatArray, str]:
        """Where the anchor stands in the robot's frame (shape (1, 3), mm) and what it is."""
        return np.asarray(self.anchor, dtype=np.float64).reshape(1, 3), "draw-wire anchor"

    def length(self, points: ArrayLike) -> FloatArray:
        """The geometric cable length ``L`` (mm) to tool points ``points`` (n_poses, 3)."""
        diff = np.asarray(points, dtype=np.float64) - np.asarray(self.anchor)
        if self.radius == 0.0:
            return np.asarray(np.linalg.norm(diff, axis=-1))
        return pulley_cable(diff, self.axis, self.radius)[0]

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        """Sensor readings for tool points ``points`` (n_poses, 3), mm; shape (n_poses,).

        ``station`` is accepted for the interface of :class:`DistanceStations`; it must be all 0.
        """
        L = self.length(points)
        return np.asarray((1.0 + self.scale) * L + self.offset + self.quad * L * L)

    def predict_many(self, points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 7) -> (s, p)."""
        return _readings_many(points, own[:, None, :], np.asarray(self.axis))

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings and their derivatives.

        Returns
        -------
        readings : array of shape (n_poses,)
            Predicted readings (mm).
        d_point : array of shape (n_poses, 3)
            Derivative of each reading with respect to its tool point (mm/mm).
        d_own : array of shape (n_poses, 7)
            Derivative with respect to the model's own parameters, order of :meth:`parameter_names`.
        """
        p = np.asarray(points, dtype=np.float64)
        diff = p - np.asarray(self.anchor)
        if self.radius == 0.0:
            L = np.linalg.norm(diff, axis=-1)
            if np.any(L <= 0.0):
                row = int(np.flatnonzero(L <= 0.0)[0])
                raise InputError(f"pose {row}: the tool point coincides with the anchor")
            unit = diff / L[:, None]
            d_radius = _radius_slope(diff, L, np.asarray(self.axis))
        else:
            L, unit, d_radius = pulley_cable(diff, self.axis, self.radius)
        g = 1.0 + self.scale + 2.0 * self.quad * L
        d_point = g[:, None] * unit
        d_own = np.empty((p.shape[0], N_OWN))
        d_own[:, 0:3] = -d_point
        d_own[:, 3] = 1.0
        d_own[:, 4] = L
        d_own[:, 5] = L * L
        d_own[:, 6] = g * d_radius
        return (1.0 + self.scale) * L + self.offset + self.quad * L * L, d_point, d_own


def fit_anchor_and_offset(points: ArrayLike, distances: ArrayLike) -> tuple[FloatArray, float]:
    """Anchor and sensor offset that best explain ``distances`` (mm): Gauss-Newton from
    :func:`fit_anchor`'s zero-offset sphere fit. Needs five points not in one plane."""
    p = np.asarray(points, dtype=np.float64)
    L = np.asarray(distances, dtype=np.float64)
    if p.shape[0] < 5:
        raise InputError(
            f"fitting an anchor and an offset needs at least 5 poses, got {p.shape[0]}"
        )
    x = np.append(fit_anchor(p, L), 0.0)
    for _ in range(50):
        diff = p - x[:3]
        dist = np.linalg.norm(diff, axis=1)
        r = dist + x[3] - L
        J = np.column_stack([-diff / dist[:, None], np.ones(p.shape[0])])
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        x = x + step
        if np.linalg.norm(step) < 1e-12 * (1.0 + np.linalg.norm(x)):
            break
    return np.asarray(x[:3]), float(x[3])


def fit_anchor(points: ArrayLike, distances: ArrayLike) -> FloatArray:
    """The anchor that best explains ``distances`` from ``points``: trilateration, Gauss-Newton.

    Parameters
    ----------
    points : array of shape (n_poses, 3)
        Tool points (mm), e.g. from the nominal model.
    distances : array of shape (n_poses,)
        Measured distances (mm).

    Returns
    -------
    anchor : array of shape (3,)
        Least-squares anchor (mm).

    Notes
    -----
    ``|p - c|^2 = L^2`` is linear in ``(c, |c|^2)``; its solution starts a few Gauss-Newton steps
    on ``|p - c| - L``. Needs four points that do not lie in one plane.
    """
    p = np.asarray(points, dtype=np.float64)
    L = np.asarray(distances, dtype=np.float64)
    if p.shape[0] < 4:
        raise InputError(f"fitting an anchor needs at least 4 poses, got {p.shape[0]}")
    A = np.hstack([2.0 * p, -np.ones((p.shape[0], 1))])
    b = np.einsum("ij,ij->i", p, p) - L**2
    sol, _, rank, _ = np.linalg.lstsq(A, b, rcond=None)
    if rank < 4:
        raise InputError("the tool points lie in one plane or on one line: the anchor is ambiguous")
    c = sol[:3]
    for _ in range(20):
        diff = p - c
        dist = np.linalg.norm(diff, axis=1)
        r = dist - L
        Jc = -diff / dist[:, None]
        step = np.linalg.lstsq(Jc, -r, rcond=None)[0]
        c = c + step
        if np.linalg.norm(step) < 1e-12 * (1.0 + np.linalg.norm(c)):
            break
    return np.asarray(c)


@dataclass(frozen=True)
class DistanceStations:
    """Several draw-wire stations, each with its own anchor and sensor errors.

    Parameter names carry the station's label: ``anchor[A].x``, ``sensor[A].offset``,
    ``sensor[A].scale``, ``sensor[A].quad``, ``sensor[A].radius`` (mm, mm, dimensionless, 1/mm,
    mm). Each measurement names its station by index; each station keeps its own pulley axis.

    Parameters
    ----------
    sensors : tuple of PointDistance
    labels : tuple of str
        One label per sensor, e.g. ``("A", "B")``.
    """

    sensors: tuple[PointDistance, ...]
    labels: tuple[str, ...]
    n_outputs = 1
    instrument = INSTRUMENT
    frame_note = FRAME_NOTE

    def __post_init__(self) -> None:
        if len(self.sensors) != len(self.labels) or not self.sensors:
            raise InputError("give one label per station, and at least one station")
        if len(set(self.labels)) != len(self.labels):
            raise InputError(f"station labels must be unique, got {list(self.labels)}")

    @property
    def sigma(self) -> float:
        """Stated standard deviation of one reading (mm): the first station's."""
        return self.sensors[0].sigma

    def frame_jacobians(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The tool point relative to the first station's anchor (see
        :meth:`PointDistance.frame_jacobians`; d / d own has every station's columns)."""
        return _anchor_frame(np.asarray(points).shape[0], N_OWN * len(self.labels))

    def stands_at(self) -> tuple[FloatArray, str]:
        """Every station's anchor in the robot's frame (shape (k, 3), mm)."""
        return np.array([s.anchor for s in self.sensors], dtype=np.float64), "draw-wire anchors"

    def parameters(self) -> list[Parameter]:
        """Every station's records, station by station (see :meth:`parameter_names`)."""
        return [
            r
            for s, label in zip(self.sensors, self.labels, strict=True)
            for r in _station_records(s.to_vector(), label)
        ]

    def parameter_names(self) -> list[str]:
        """``anchor[L].x/y/z``, ``sensor[L].offset/scale/quad/radius`` for each label L."""
        return [n for label in self.labels for n in _station_names(label)]

    def parameter_units(self) -> list[str]:
        """Units of :meth:`parameter_names`."""
        return list(UNITS) * len(self.labels)

    def term_names(self, term: str) -> list[str]:
        """Every station's record of one sensor term (``offset``, ``scale``, ``quad``,
        ``radius``), station by station."""
        k = _term_index(term)
        return [_station_names(label)[k] for label in self.labels]

    def to_vector(self) -> FloatArray:
        """All stations' parameters, shape (7 n_stations,)."""
        return np.concatenate([s.to_vector() for s in self.sensors])

    def with_vector(self, v: ArrayLike) -> DistanceStations:
        """The stations with parameters ``v`` (order of :meth:`parameter_names`)."""
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (N_OWN * len(self.labels),):
            raise InputError(f"{len(self.labels)} stations have {N_OWN * len(self.labels)} "
                             f"parameters, got shape {a.shape}")  # fmt: skip
        rows = a.reshape(len(self.labels), N_OWN)
        return DistanceStations(
            tuple(s.with_vector(row) for s, row in zip(self.sensors, rows, strict=True)),
            self.labels,
        )

    def _stations(self, p: FloatArray, station: ArrayLike | None) -> NDArray[np.intp]:
        st = np.zeros(p.shape[0], dtype=np.intp) if station is None else np.asarray(station)
        n = len(self.labels)
        if st.shape != (p.shape[0],) or (st.size and (st.min() < 0 or st.max() >= n)):
            raise InputError(f"station indices must be 0..{len(self.labels) - 1}, one per pose")
        return np.asarray(st, dtype=np.intp)

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        """Readings (n_poses,) for tool points (n_poses, 3) measured by ``station`` (n_poses,)."""
        p = np.asarray(points, dtype=np.float64)
        st = self._stations(p, station)
        if len(self.labels) == 1:
            return self.sensors[0].predict(p)
        out = np.empty(p.shape[0])
        for k, sensor in enumerate(self.sensors):
            rows = np.flatnonzero(st == k)
            if rows.size:
                out[rows] = sensor.predict(p[rows])
        return out

    def predict_many(self, points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 7 S) -> (s, p)."""
        st = np.asarray(station, dtype=np.intp)
        per = own.reshape(own.shape[0], -1, N_OWN)[:, st, :]
        axes = np.array([s.axis for s in self.sensors], dtype=np.float64)[st]
        return _readings_many(points, per, axes)

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings, d reading / d point (n_poses, 3) and d reading / d own (n_poses, 7 S)."""
        p = np.asarray(points, dtype=np.float64)
        st = self._stations(p, station)
        if len(self.labels) == 1:  # one station: no rows to pick out
            return self.sensors[0].jacobians(p)
        readings = np.empty(p.shape[0])
        d_point = np.empty((p.shape[0], 3))
        d_own = np.zeros((p.shape[0], N_OWN * len(self.labels)))
        for k, sensor in enumerate(self.sensors):
            rows = np.flatnonzero(st == k)
            if rows.size == 0:
                continue
            r, dp, do = sensor.jacobians(p[rows])
            readings[rows] = r
            d_point[rows] = dp
            d_own[rows, N_OWN * k : N_OWN * (k + 1)] = do
        return readings, d_point, d_own
