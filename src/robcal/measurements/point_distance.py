"""Distance from the tool point to a fixed anchor: a draw-wire (pull-wire) sensor (seed eq. 7).

The sensor reads ``L = (1 + scale) * |p - anchor| + offset``, where ``p`` is the tool point in the
world frame (mm), ``anchor`` the wire's exit point (mm, world frame, unknown and identified),
``offset`` the cable length at the sensor's zero (mm) and ``scale`` a relative scale error
(dimensionless). A plain distance is ``offset = scale = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, block_records

FloatArray = NDArray[np.float64]

NAMES = ("anchor.x", "anchor.y", "anchor.z", "sensor.offset", "sensor.scale")
KINDS = ("length", "length", "length", "length", "scale")
UNITS = ("mm", "mm", "mm", "mm", "1")
#: The paper's reading variance R = 1e-4 mm^2, as a standard deviation (mm).
DEFAULT_SIGMA_MM = 0.01
INSTRUMENT = "draw-wire sensor"
FRAME_NOTE = "distances to a fixed anchor do not see where the base frame is"


def _station_records(values: FloatArray, label: str | None) -> list[Parameter]:
    """anchor.x/y/z (block ``anchor``) and sensor.offset/scale (block ``sensor``)."""
    names = (
        list(NAMES)
        if label is None
        else [f"{n.split('.')[0]}[{label}].{n.split('.')[1]}" for n in NAMES]
    )
    return (block_records(names[:3], KINDS[:3], "anchor", values[:3])
            + block_records(names[3:], KINDS[3:], "sensor", values[3:]))  # fmt: skip


@dataclass(frozen=True)
class PointDistance:
    """A draw-wire sensor: distance from the tool point to one anchor.

    Parameters
    ----------
    anchor : array of shape (3,)
        Anchor position in the world frame (mm).
    offset : float
        Reading at zero cable length (mm).
    scale : float
        Relative scale error of the reading (dimensionless).
    sigma : float
        Stated standard deviation of one reading (mm); the paper's 0.01 mm by default.
    """

    anchor: tuple[float, float, float]
    offset: float = 0.0
    scale: float = 0.0
    sigma: float = DEFAULT_SIGMA_MM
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
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "scale", float(self.scale))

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

    def to_vector(self) -> FloatArray:
        """The parameters as a vector, shape (5,)."""
        return np.array([*self.anchor, self.offset, self.scale], dtype=np.float64)

    @staticmethod
    def from_vector(v: ArrayLike) -> PointDistance:
        """The model whose parameters are ``v`` (order of :meth:`parameter_names`)."""
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (5,):
            raise InputError(f"point-distance parameters have shape {a.shape}, expected (5,)")
        return PointDistance((float(a[0]), float(a[1]), float(a[2])), float(a[3]), float(a[4]))

    def with_vector(self, v: ArrayLike) -> PointDistance:
        """The same kind of model with parameters ``v`` (see :meth:`from_vector`)."""
        a = PointDistance.from_vector(v)
        return PointDistance(a.anchor, a.offset, a.scale, self.sigma)

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        """Sensor readings for tool points ``points`` (n_poses, 3), mm; shape (n_poses,).

        ``station`` is accepted for the interface of :class:`DistanceStations`; it must be all 0.
        """
        p = np.asarray(points, dtype=np.float64)
        dist = np.linalg.norm(p - np.asarray(self.anchor), axis=-1)
        return np.asarray((1.0 + self.scale) * dist + self.offset, dtype=np.float64)

    @staticmethod
    def predict_many(points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 5) -> (s, p)."""
        diff = points - own[:, None, 0:3]
        dist = np.sqrt(np.einsum("spc,spc->sp", diff, diff))
        return np.asarray((1.0 + own[:, 4, None]) * dist + own[:, 3, None])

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
        d_own : array of shape (n_poses, 5)
            Derivative with respect to the model's own parameters, order of :meth:`parameter_names`.
        """
        p = np.asarray(points, dtype=np.float64)
        diff = p - np.asarray(self.anchor)
        dist = np.linalg.norm(diff, axis=-1)
        if np.any(dist <= 0.0):
            row = int(np.flatnonzero(dist <= 0.0)[0])
            raise InputError(f"pose {row}: the tool point coincides with the anchor")
        unit = diff / dist[:, None]
        g = 1.0 + self.scale
        d_point = g * unit
        d_own = np.empty((p.shape[0], 5))
        d_own[:, 0:3] = -d_point
        d_own[:, 3] = 1.0
        d_own[:, 4] = dist
        return g * dist + self.offset, d_point, d_own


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
    """Several draw-wire stations, each with its own anchor, offset and scale.

    Parameter names carry the station's label: ``anchor[A].x``, ``sensor[A].offset``,
    ``sensor[A].scale`` (mm, mm, dimensionless). Each measurement names its station by index.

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

    def parameters(self) -> list[Parameter]:
        """Every station's records, station by station (see :meth:`parameter_names`)."""
        return [
            r
            for s, label in zip(self.sensors, self.labels, strict=True)
            for r in _station_records(s.to_vector(), label)
        ]

    def parameter_names(self) -> list[str]:
        """``anchor[L].x/y/z``, ``sensor[L].offset``, ``sensor[L].scale`` for each label L."""
        return [
            f"{n.split('.')[0]}[{label}].{n.split('.')[1]}" for label in self.labels for n in NAMES
        ]

    def parameter_units(self) -> list[str]:
        """Units of :meth:`parameter_names`."""
        return list(UNITS) * len(self.labels)

    def to_vector(self) -> FloatArray:
        """All stations' parameters, shape (5 n_stations,)."""
        return np.concatenate([s.to_vector() for s in self.sensors])

    def with_vector(self, v: ArrayLike) -> DistanceStations:
        """The stations with parameters ``v`` (order of :meth:`parameter_names`)."""
        a = np.asarray(v, dtype=np.float64).reshape(len(self.labels), 5)
        return DistanceStations(
            tuple(s.with_vector(row) for s, row in zip(self.sensors, a, strict=True)), self.labels
        )

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        """Readings (n_poses,) for tool points (n_poses, 3) measured by ``station`` (n_poses,)."""
        return self.jacobians(points, station)[0]

    @staticmethod
    def predict_many(points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 5 S) -> (s, p)."""
        per = own.reshape(own.shape[0], -1, 5)[:, np.asarray(station, dtype=np.intp), :]
        diff = points - per[:, :, 0:3]
        dist = np.sqrt(np.einsum("spc,spc->sp", diff, diff))
        return np.asarray((1.0 + per[:, :, 4]) * dist + per[:, :, 3])

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings, d reading / d point (n_poses, 3) and d reading / d own (n_poses, 5 S)."""
        p = np.asarray(points, dtype=np.float64)
        st = np.zeros(p.shape[0], dtype=np.intp) if station is None else np.asarray(station)
        n = len(self.labels)
        if st.shape != (p.shape[0],) or (st.size and (st.min() < 0 or st.max() >= n)):
            raise InputError(f"station indices must be 0..{len(self.labels) - 1}, one per pose")
        readings = np.empty(p.shape[0])
        d_point = np.empty((p.shape[0], 3))
        d_own = np.zeros((p.shape[0], 5 * len(self.labels)))
        for k, sensor in enumerate(self.sensors):
            rows = np.flatnonzero(st == k)
            if rows.size == 0:
                continue
            r, dp, do = sensor.jacobians(p[rows])
            readings[rows] = r
            d_point[rows] = dp
            d_own[rows, 5 * k : 5 * k + 5] = do
        return readings, d_point, d_own
