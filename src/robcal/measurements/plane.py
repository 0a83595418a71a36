"""Touch-probe planes: the probe's ball centre touches one of a few flat surfaces.

Each plane ``L`` is stated roughly by a reference point ``c0`` on it and a reference unit normal
``n0`` (mm, world frame; fixed, not identified) and identified by two tilt angles and an offset
(``plane[L].tilt_u``, ``plane[L].tilt_v`` in rad, ``plane[L].offset`` in mm): with ``(u, v)`` a
fixed orthonormal pair perpendicular to ``n0`` (:func:`tilted`),

    n = cos(b) (cos(a) n0 + sin(a) u) + sin(b) v,

and the surface is ``{x : n . (x - c0) = offset}``. The probe is a ball of radius ``r``
(``tip.radius``, mm) on the side the normal points to, so the tool point ``p`` (the ball
centre) of a touch satisfies ``n . (p - c0) - offset - r = 0``. The reading of a touch is that
left-hand side, the signed distance of the ball centre from where it should be; it is compared
with zero.

The tilt is minimal (two angles, one offset per plane) and is singular only 90 deg away from
``n0``, far from any plane a user states roughly. What the readings cannot see: motion within a
plane, the base (every whole-robot motion tilts or shifts the planes), and the robot's overall
size (a robot scaled about any point moves every plane's touches along its normal, which the
offsets absorb); the radius adds to every offset alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, block_records

FloatArray = NDArray[np.float64]

TERMS = ("tilt_u", "tilt_v", "offset")
KINDS = ("angle", "angle", "length")
RADIUS_NAME = "tip.radius"
INSTRUMENT = "touch probe on planes"
FRAME_NOTE = (
    "planes of unknown position and tilt do not see where the base frame is: every motion of "
    "the whole robot tilts or shifts the planes instead (the base is never seen)"
)
#: Stated accuracy of one touch (mm): a touch-trigger probe's repeatability.
DEFAULT_SIGMA_MM = 0.01


def unit_vector(v: ArrayLike, what: str) -> FloatArray:
    """``v`` (3,) scaled to unit length; an error naming ``what`` when it cannot be."""
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(a)) if a.shape == (3,) and np.all(np.isfinite(a)) else 0.0
    if n == 0.0:
        raise InputError(f"{what} must be three finite numbers, not all zero, got {v!r}")
    return np.asarray(a / n)


def tangent_pair(n0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A fixed orthonormal pair ``(u, v)`` perpendicular to the unit vector ``n0`` (3,)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n0, helper)
    u = u / np.linalg.norm(u)
    return np.asarray(u), np.asarray(np.cross(n0, u))


def tilted(
    frame: FloatArray, a: ArrayLike, b: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The unit vector ``n0`` tilted by angles ``a`` (towards ``u``) and ``b`` (towards ``v``).

    Parameters
    ----------
    frame : array of shape (..., 3, 3)
        Rows ``n0``, ``u``, ``v`` (an orthonormal frame).
    a, b : arrays of shape (...)
        Tilt angles (rad).

    Returns
    -------
    n, dn_da, dn_db : arrays of shape (..., 3)
    """
    a = np.asarray(a, dtype=np.float64)[..., None]
    b = np.asarray(b, dtype=np.float64)[..., None]
    n0, u, v = frame[..., 0, :], frame[..., 1, :], frame[..., 2, :]
    inplane = np.cos(a) * n0 + np.sin(a) * u
    n = np.cos(b) * inplane + np.sin(b) * v
    dn_da = np.cos(b) * (-np.sin(a) * n0 + np.cos(a) * u)
    dn_db = -np.sin(b) * inplane + np.cos(b) * v
    return np.asarray(n), np.asarray(dn_da), np.asarray(dn_db)


def frames(normals: FloatArray) -> FloatArray:
    """``(n0, u, v)`` frames (K, 3, 3) of unit reference normals (K, 3)."""
    return np.stack([np.stack([n, *tangent_pair(n)]) for n in normals]).reshape(-1, 3, 3)


@dataclass(frozen=True)
class Planes:
    """A touch probe and the planes it touches, one label per plane.

    Parameters
    ----------
    labels : tuple of str
        One label per plane, e.g. ``("table", "wall")``.
    points : sequence of K points (mm)
        A reference point on each plane (world frame; fixed).
    normals : sequence of K vectors
        Each plane's reference normal, pointing to the side the probe touches from (any length;
        stored as unit vectors; fixed).
    values : sequence of 3 K floats, optional
        ``tilt_u`` (rad), ``tilt_v`` (rad), ``offset`` (mm) of each plane; zeros by default.
    radius : float
        The probe ball's radius (mm); 0 for a point.
    sigma : float
        Stated standard deviation of one touch (mm).
    """

    labels: tuple[str, ...]
    points: tuple[tuple[float, float, float], ...]
    normals: tuple[tuple[float, float, float], ...]
    values: tuple[float, ...] = ()
    radius: float = 0.0
    sigma: float = DEFAULT_SIGMA_MM
    n_outputs = 1
    instrument = INSTRUMENT
    frame_note = FRAME_NOTE

    def __post_init__(self) -> None:
        k = len(self.labels)
        if k == 0 or len(set(self.labels)) != k:
            raise InputError(f"give at least one plane, each with its own label, got "
                             f"{list(self.labels)}")  # fmt: skip
        if len(self.points) != k or len(self.normals) != k:
            raise InputError(f"{k} planes need {k} reference points and {k} normals")
        pts = np.asarray(self.points, dtype=np.float64).reshape(-1)
        if pts.shape != (3 * k,) or not np.all(np.isfinite(pts)):
            raise InputError(f"each plane's reference point must be three finite numbers (mm), "
                             f"got {self.points}")  # fmt: skip
        ns = [unit_vector(n, f"the normal of plane {lab!r}")
              for n, lab in zip(self.normals, self.labels, strict=True)]  # fmt: skip
        vals = np.zeros(3 * k) if len(self.values) == 0 else np.asarray(self.values, np.float64)
        if vals.shape != (3 * k,) or not np.all(np.isfinite(vals)):
            raise InputError(f"{k} planes have {3 * k} values, got {len(self.values)}")
        if not np.isfinite(self.radius) or not np.isfinite(self.sigma) or self.sigma <= 0:
            raise InputError("the probe radius must be finite and sigma positive (mm)")
        object.__setattr__(self, "points", tuple(tuple(map(float, p)) for p in pts.reshape(k, 3)))
        object.__setattr__(self, "normals", tuple(tuple(map(float, n)) for n in ns))
        object.__setattr__(self, "values", tuple(float(x) for x in vals))
        object.__setattr__(self, "radius", float(self.radius))

    # --- parameters --------------------------------------------------------------------------
    def parameter_names(self) -> list[str]:
        """``plane[L].tilt_u/tilt_v/offset`` for each label, then ``tip.radius``."""
        return [f"plane[{lab}].{t}" for lab in self.labels for t in TERMS] + [RADIUS_NAME]

    def parameters(self) -> list[Parameter]:
        """Tilts and offsets (block ``plane``), then the radius (block ``tip``)."""
        v = self.to_vector()
        names = self.parameter_names()
        kinds = list(KINDS) * len(self.labels)
        return block_records(names[:-1], kinds, "plane", v[:-1]) + block_records(
            names[-1:], ["length"], "tip", v[-1:]
        )

    def to_vector(self) -> FloatArray:
        """Every plane's tilt_u, tilt_v, offset, then the radius, shape (3 K + 1,)."""
        return np.array([*self.values, self.radius], dtype=np.float64)

    def with_vector(self, v: ArrayLike) -> Planes:
        """The same planes (reference points and normals) with parameters ``v``."""
        a = np.asarray(v, dtype=np.float64).reshape(-1)
        if a.shape != (3 * len(self.labels) + 1,):
            raise InputError(f"{len(self.labels)} planes have {3 * len(self.labels) + 1} "
                             f"parameters, got shape {a.shape}")  # fmt: skip
        return Planes(self.labels, self.points, self.normals, tuple(a[:-1]), float(a[-1]),
                      self.sigma)  # fmt: skip

    # --- geometry ----------------------------------------------------------------------------
    def unit_normals(self) -> FloatArray:
        """Each plane's identified unit normal, shape (K, 3)."""
        v = np.asarray(self.values).reshape(-1, 3)
        return tilted(frames(np.asarray(self.normals)), v[:, 0], v[:, 1])[0]

    def _index(self, p: FloatArray, plane: ArrayLike | None) -> NDArray[np.intp]:
        st = np.zeros(p.shape[0], dtype=np.intp) if plane is None else np.asarray(plane)
        k = len(self.labels)
        if st.shape != (p.shape[0],) or (st.size and (st.min() < 0 or st.max() >= k)):
            raise InputError(f"plane indices must be 0..{k - 1}, one per touch")
        return np.asarray(st, dtype=np.intp)

    def predict(self, points: ArrayLike, plane: ArrayLike | None = None) -> FloatArray:
        """Signed distance minus radius (n_poses,) of ball centres ``points`` (n_poses, 3), mm."""
        return self.jacobians(points, plane)[0]

    def predict_many(self, points: FloatArray, own: FloatArray, plane: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 3 K + 1) -> (s, p)."""
        st = np.asarray(plane, dtype=np.intp)
        per = own[:, :-1].reshape(own.shape[0], -1, 3)[:, st, :]
        fr = frames(np.asarray(self.normals))[st]
        n = tilted(fr[None], per[..., 0], per[..., 1])[0]
        c0 = np.asarray(self.points)[st]
        dist = np.einsum("spc,spc->sp", n, points - c0[None])
        return np.asarray(dist - per[..., 2] - own[:, -1:])

    def jacobians(
        self, points: ArrayLike, plane: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (n,), d reading / d point (n, 3) and d reading / d own (n, 3 K + 1)."""
        p = np.asarray(points, dtype=np.float64)
        st = self._index(p, plane)
        v = np.asarray(self.values).reshape(-1, 3)[st]
        n, dn_da, dn_db = tilted(frames(np.asarray(self.normals))[st], v[:, 0], v[:, 1])
        rel = p - np.asarray(self.points)[st]
        readings = np.einsum("nc,nc->n", n, rel) - v[:, 2] - self.radius
        d_own = np.zeros((p.shape[0], 3 * len(self.labels) + 1))
        rows = np.arange(p.shape[0])
        d_own[rows, 3 * st] = np.einsum("nc,nc->n", dn_da, rel)
        d_own[rows, 3 * st + 1] = np.einsum("nc,nc->n", dn_db, rel)
        d_own[rows, 3 * st + 2] = -1.0
        d_own[:, -1] = -1.0
        return np.asarray(readings), np.asarray(n), d_own


def fit_planes(
    points: ArrayLike,
    plane: ArrayLike,
    labels: Sequence[str],
    radius: float = 0.0,
    sigma: float = DEFAULT_SIGMA_MM,
    towards: ArrayLike | None = None,
) -> Planes:
    """Planes through ball centres ``points`` (n, 3, mm) labelled by ``plane`` (n,) indices.

    Each plane is the least-squares plane of its touches (the smallest principal direction of
    their spread), shifted by ``radius`` against its normal; the normal points to the side of
    ``towards`` (mm, one point (3,) or one per plane (K, 3); default the world origin, where
    the robot stands), the side the probe touches from. Needs three touches per plane not on
    one line.
    """
    p = np.asarray(points, dtype=np.float64)
    st = np.asarray(plane, dtype=np.intp)
    side = np.zeros(3) if towards is None else np.asarray(towards, dtype=np.float64)
    sides = np.broadcast_to(side, (len(labels), 3))
    pts, normals = [], []
    for k, lab in enumerate(labels):
        P = p[st == k]
        if P.shape[0] < 3:
            raise InputError(f"plane {lab!r} has {P.shape[0]} touches; a plane has 3 unknowns "
                             "(two tilts and an offset): touch it at least 3 times, better 10 "
                             "or more spread over its face")  # fmt: skip
        c = P.mean(axis=0)
        _, s, Vt = np.linalg.svd(P - c, full_matrices=False)
        if s[1] <= 1e-6 * max(s[0], 1e-300):
            raise InputError(
                f"the touches of plane {lab!r} lie on one line: its tilt about "
                "that line is unseen; touch it at points spread over its face"
            )
        n = Vt[2]
        if np.dot(sides[k] - c, n) < 0:
            n = -n
        pts.append(tuple(c - radius * n))
        normals.append(tuple(n))
    return Planes(tuple(labels), tuple(pts), tuple(normals), radius=radius, sigma=sigma)
