"""Fixed points: a ball on the flange sits in a socket while the robot turns about it.

Every pose of a group ``L`` puts the tool point ``p`` (the ball centre) at the group's unknown
point ``P_L`` (mm, world frame); the three readings of a pose are ``p - P_L``, compared with
zero. A known distance between two points (``distances``: ``(A, B, D)``, mm) fixes the scale
that unknown points cannot: ``B`` is then ``A`` plus ``D`` along a direction tilted from a fixed
reference (:func:`robcal.measurements.plane.tilted`), with two angles
``point[B].tilt_u/tilt_v`` (rad) as its parameters instead of ``point[B].x/y/z``. Each point is
tied to at most one earlier point, so the known distances form a forest (no loops).

What the readings cannot see: the base (a whole-robot motion moves every point alike), and,
without a known distance, the robot's overall size (a robot scaled about any point moves the
points, which their positions absorb).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.measurements.plane import frames, tilted, unit_vector
from robcal.parameters import Parameter, block_records

FloatArray = NDArray[np.float64]

INSTRUMENT = "ball in fixed sockets"
FRAME_NOTE = (
    "fixed points of unknown position do not see where the base frame is: every motion of the "
    "whole robot moves the points instead (the base is never seen)"
)
#: Stated accuracy of one coordinate of a seated ball (mm).
DEFAULT_SIGMA_MM = 0.02


def _tree(
    labels: Sequence[str], distances: Sequence[tuple[str, str, float]]
) -> dict[int, tuple[int, float]]:
    """Each tied point's (parent, distance); parents come before their children in ``labels``
    order after :func:`_order`."""
    index = {lab: i for i, lab in enumerate(labels)}
    parent: dict[int, tuple[int, float]] = {}
    for a, b, d in distances:
        if a not in index or b not in index:
            raise InputError(f"known distance {a}-{b}: both points must be among "
                             f"{list(labels)}")  # fmt: skip
        if not np.isfinite(d) or d <= 0:
            raise InputError(f"known distance {a}-{b} must be a positive number (mm), got {d}")
        if index[b] in parent:
            raise InputError(f"point {b!r} has two known distances; give each point at most one "
                             "(a chain or a star of distances, without loops)")  # fmt: skip
        parent[index[b]] = (index[a], float(d))
    for start in parent:  # no loops
        seen, k = {start}, start
        while k in parent:
            k = parent[k][0]
            if k in seen:
                raise InputError("the known distances close a loop; leave one out")
            seen.add(k)
    return parent


@dataclass(frozen=True)
class FixedPoints:
    """Fixed points the tool point is held at, one label per point.

    Parameters
    ----------
    labels : tuple of str
    start : sequence of K points (mm)
        Each point's reference position (world frame). For a point tied to another by a known
        distance only its direction from that one is used (the tilt reference, fixed).
    distances : sequence of (str, str, float)
        Known distances ``(A, B, D)`` (mm): point B lies D from point A.
    values : sequence of floats, optional
        The parameters (order of :meth:`parameter_names`); default the reference.
    sigma : float
        Stated standard deviation of one coordinate (mm).
    """

    labels: tuple[str, ...]
    start: tuple[tuple[float, float, float], ...]
    distances: tuple[tuple[str, str, float], ...] = ()
    values: tuple[float, ...] = ()
    sigma: float = DEFAULT_SIGMA_MM
    _parent: dict[int, tuple[int, float]] = field(init=False, repr=False, compare=False)
    _frames: dict[int, FloatArray] = field(init=False, repr=False, compare=False)
    n_outputs = 3
    instrument = INSTRUMENT
    frame_note = FRAME_NOTE

    def __post_init__(self) -> None:
        k = len(self.labels)
        if k == 0 or len(set(self.labels)) != k:
            raise InputError(f"give at least one point, each with its own label, got "
                             f"{list(self.labels)}")  # fmt: skip
        s = np.asarray(self.start, dtype=np.float64).reshape(-1)
        if s.shape != (3 * k,) or not np.all(np.isfinite(s)):
            raise InputError(f"{k} points need {k} finite start positions x, y, z (mm)")
        object.__setattr__(self, "start", tuple(tuple(map(float, p)) for p in s.reshape(k, 3)))
        dist = tuple((str(a), str(b), float(d)) for a, b, d in self.distances)
        object.__setattr__(self, "distances", dist)
        parent = _tree(self.labels, dist)
        object.__setattr__(self, "_parent", parent)
        ref = np.zeros((k, 3))
        for b, (a, _) in parent.items():
            ref[b] = unit_vector(s.reshape(k, 3)[b] - s.reshape(k, 3)[a],
                                 f"the start direction from {self.labels[a]!r} to "
                                 f"{self.labels[b]!r}")  # fmt: skip
        object.__setattr__(self, "_frames", {b: frames(ref[b][None])[0] for b in parent})
        n_own = 3 * k - len(parent)
        if len(self.values) == 0:
            vals = np.concatenate([s.reshape(k, 3)[i] if i not in parent else np.zeros(2)
                                   for i in range(k)])  # fmt: skip
        else:
            vals = np.asarray(self.values, dtype=np.float64)
        if vals.shape != (n_own,) or not np.all(np.isfinite(vals)):
            raise InputError(f"{k} points with {len(parent)} known distances have {n_own} "
                             f"parameters, got {len(self.values)}")  # fmt: skip
        object.__setattr__(self, "values", tuple(float(x) for x in vals))
        if not np.isfinite(self.sigma) or self.sigma <= 0:
            raise InputError(f"sigma must be a positive number (mm), got {self.sigma}")

    # --- parameters --------------------------------------------------------------------------
    def _slots(self) -> list[tuple[int, int]]:
        """Each point's (first column, number of columns) in the parameter vector."""
        out, col = [], 0
        for i in range(len(self.labels)):
            m = 2 if i in self._parent else 3
            out.append((col, m))
            col += m
        return out

    def parameter_names(self) -> list[str]:
        """``point[L].x/y/z`` of free points, ``point[L].tilt_u/tilt_v`` of tied ones."""
        out = []
        for i, lab in enumerate(self.labels):
            terms = ("tilt_u", "tilt_v") if i in self._parent else ("x", "y", "z")
            out += [f"point[{lab}].{t}" for t in terms]
        return out

    def parameters(self) -> list[Parameter]:
        """The points' records (block ``point``)."""
        names = self.parameter_names()
        kinds = ["angle" if n.rsplit(".", 1)[1].startswith("tilt") else "length" for n in names]
        return block_records(names, kinds, "point", self.to_vector())

    def to_vector(self) -> FloatArray:
        """The parameters, shape (3 K - number of known distances,)."""
        return np.array(self.values, dtype=np.float64)

    def with_vector(self, v: ArrayLike) -> FixedPoints:
        """The same points (and tilt references) with parameters ``v``."""
        a = np.asarray(v, dtype=np.float64).reshape(-1)
        if a.shape != (len(self.values),):
            raise InputError(f"the points have {len(self.values)} parameters, got {a.shape}")
        return FixedPoints(self.labels, self.start, self.distances, tuple(a), self.sigma)

    # --- geometry ----------------------------------------------------------------------------
    def positions_many(self, own: FloatArray) -> FloatArray:
        """Point positions (s, K, 3) of many parameter sets ``own`` (s, n_own), mm."""
        parent = self._parent
        out = np.zeros((own.shape[0], len(self.labels), 3))
        done: set[int] = set()
        while len(done) < len(self.labels):
            for i, (col, _) in enumerate(self._slots()):
                if i in done or (i in parent and parent[i][0] not in done):
                    continue
                if i in parent:
                    a, d = parent[i]
                    fr = self._frames[i]
                    n = tilted(fr, own[:, col], own[:, col + 1])[0]
                    out[:, i] = out[:, a] + d * n
                else:
                    out[:, i] = own[:, col : col + 3]
                done.add(i)
        return out

    def positions(self) -> tuple[FloatArray, FloatArray]:
        """Point positions (K, 3, mm) and their derivative by the parameters (K, 3, n_own)."""
        parent = self._parent
        own = self.to_vector()
        pos = self.positions_many(own[None])[0]
        jac = np.zeros((len(self.labels), 3, own.size))
        done: set[int] = set()
        slots = self._slots()
        while len(done) < len(self.labels):
            for i, (col, _) in enumerate(slots):
                if i in done or (i in parent and parent[i][0] not in done):
                    continue
                if i in parent:
                    a, d = parent[i]
                    fr = self._frames[i]
                    _, dn_a, dn_b = tilted(fr, own[col], own[col + 1])
                    jac[i] = jac[a]
                    jac[i, :, col] += d * dn_a
                    jac[i, :, col + 1] += d * dn_b
                else:
                    jac[i, :, col : col + 3] = np.eye(3)
                done.add(i)
        return pos, jac

    def _index(self, p: FloatArray, point: ArrayLike | None) -> NDArray[np.intp]:
        st = np.zeros(p.shape[0], dtype=np.intp) if point is None else np.asarray(point)
        k = len(self.labels)
        if st.shape != (p.shape[0],) or (st.size and (st.min() < 0 or st.max() >= k)):
            raise InputError(f"point indices must be 0..{k - 1}, one per pose")
        return np.asarray(st, dtype=np.intp)

    def predict(self, points: ArrayLike, point: ArrayLike | None = None) -> FloatArray:
        """``p - P_L`` of each pose, flat (3 n_poses,), mm."""
        p = np.asarray(points, dtype=np.float64)
        st = self._index(p, point)
        pos = self.positions_many(self.to_vector()[None])[0]
        return np.asarray((p - pos[st]).reshape(-1))

    def predict_many(self, points: FloatArray, own: FloatArray, point: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, n_own) -> (s, 3 p)."""
        st = np.asarray(point, dtype=np.intp)
        pos = self.positions_many(own)[:, st, :]
        return np.asarray((points - pos).reshape(points.shape[0], -1))

    def jacobians(
        self, points: ArrayLike, point: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (3 n,), d reading / d point (3 n, 3) and d reading / d own (3 n, n_own)."""
        p = np.asarray(points, dtype=np.float64)
        st = self._index(p, point)
        pos, jac = self.positions()
        readings = (p - pos[st]).reshape(-1)
        d_point = np.tile(np.eye(3), (p.shape[0], 1))
        d_own = -jac[st].reshape(3 * p.shape[0], -1)
        return np.asarray(readings), d_point, np.asarray(d_own)

    def known_distances(self) -> list[tuple[str, str, float, float]]:
        """Each known distance ``(A, B, stated, as the positions give it)`` (mm)."""
        pos = self.positions()[0]
        index = {lab: i for i, lab in enumerate(self.labels)}
        return [(a, b, d, float(np.linalg.norm(pos[index[b]] - pos[index[a]])))
                for a, b, d in self.distances]  # fmt: skip
