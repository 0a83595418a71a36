"""Distances between the tool points of two configurations: a ballbar, or ISO 9283 distance
accuracy from any instrument (seed eq. 6).

Measurement ``r`` reads ``(1 + scale) |p(q[i_r]) - p(q[j_r])| + offset`` for the pair
``(i_r, j_r)`` of configurations; ``pair.offset`` (mm) and ``pair.scale`` (dimensionless) are the
instrument's own parameters (a ballbar's length error and a scale error), zero by default.
Distances do not depend on where the robot's base is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, block_records

FloatArray = NDArray[np.float64]
#: Default stated accuracy of one length (mm, 1 sigma): a ballbar's transducer reads to about a
#: micrometre, but setting the bar's cups on the tool repeats to about 0.01 mm. The registry's
#: figure (:mod:`robcal.instruments.ballbar`) and :data:`robcal.io.pair_file.PAIR_SIGMA`.
SIGMA_MM = 0.01

NAMES = ("pair.offset", "pair.scale")
UNITS = ("mm", "1")
KINDS = ("length", "scale")


def consecutive_pairs(n_poses: int) -> NDArray[np.intp]:
    """Pairs ``(0, 1), (1, 2), ...`` of ``n_poses`` configurations, shape (n_poses - 1, 2)."""
    i = np.arange(n_poses - 1, dtype=np.intp)
    return np.stack([i, i + 1], axis=1)


@dataclass(frozen=True)
class PairDistance:
    """A length measured between the tool points of two poses.

    Parameters
    ----------
    offset : float
        Added to every reading (mm).
    scale : float
        Relative scale error of the readings.
    sigma : float
        Stated standard deviation of one reading (mm); :data:`SIGMA_MM` by default.
    """

    offset: float = 0.0
    scale: float = 0.0
    sigma: float = SIGMA_MM
    n_outputs = 1
    instrument = "ballbar"
    frame_note = "pair distances do not change when the whole robot moves or turns"

    def parameters(self) -> list[Parameter]:
        """``pair.offset`` and ``pair.scale`` as records (block ``pair``)."""
        return block_records(NAMES, KINDS, "pair", self.to_vector())

    @staticmethod
    def parameter_names() -> list[str]:
        """``pair.offset`` (mm) and ``pair.scale`` (1)."""
        return list(NAMES)

    @staticmethod
    def parameter_units() -> list[str]:
        """Units of :meth:`parameter_names`."""
        return list(UNITS)

    def to_vector(self) -> FloatArray:
        """The parameters as a vector, shape (2,)."""
        return np.array([self.offset, self.scale], dtype=np.float64)

    def with_vector(self, v: ArrayLike) -> PairDistance:
        """The model with parameters ``v``."""
        a = np.asarray(v, dtype=np.float64)
        return PairDistance(float(a[0]), float(a[1]), self.sigma)

    def predict(self, points: ArrayLike, pairs: ArrayLike) -> FloatArray:
        """Readings for the ``pairs`` (m, 2) of tool points ``points`` (n_poses, 3), mm."""
        p = np.asarray(points, dtype=np.float64)
        ij = np.asarray(pairs, dtype=np.intp)
        dist = np.linalg.norm(p[ij[:, 0]] - p[ij[:, 1]], axis=1)
        return np.asarray((1.0 + self.scale) * dist + self.offset)

    def jacobians(
        self, points: ArrayLike, pairs: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (m,), d reading / d first point (m, 3) (the second is its negative), and
        d reading / d own (m, 2)."""
        p = np.asarray(points, dtype=np.float64)
        ij = np.asarray(pairs, dtype=np.intp)
        diff = p[ij[:, 0]] - p[ij[:, 1]]
        dist = np.linalg.norm(diff, axis=1)
        if np.any(dist <= 0.0):
            r = int(np.flatnonzero(dist <= 0.0)[0])
            raise InputError(f"pair {r}: both poses put the tool at the same point")
        g = 1.0 + self.scale
        d_own = np.column_stack([np.ones(ij.shape[0]), dist])
        return g * dist + self.offset, g * diff / dist[:, None], d_own

    @staticmethod
    def frame_jacobians(points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """A bar has no frame of its own: the tool point as the robot's frame sees it
        (identity, and no dependence on the bar's two terms; shape (n, 3, 2))."""
        n = np.asarray(points).shape[0]
        return np.eye(3), np.zeros((n, 3, 2))

    @staticmethod
    def stands_at() -> tuple[FloatArray, str]:
        """A bar stands nowhere: no point (shape (0, 3))."""
        return np.zeros((0, 3)), "ballbar"
