"""Tool positions measured by a laser tracker (or any 3D instrument) in its own frame.

The instrument reads ``p_inst = R p + t`` for the tool point ``p`` in the robot's world frame,
with ``R = Rz(rz) Ry(ry) Rx(rx)`` and ``t = (x, y, z)``: the instrument-from-world transform,
unknown and identified along with the robot (parameters ``inst.x/y/z`` in mm and
``inst.rx/ry/rz`` in rad). Each pose gives three readings, in the order x, y, z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, block_records
from robcal.rotations import rpy_derivatives, rpy_matrices, rpy_matrix

FloatArray = NDArray[np.float64]
#: Default stated accuracy of one coordinate (mm, 1 sigma): a laser tracker's point at a few
#: metres, about +-(15 um + 6 um/m) maximum permissible error. The registry's figure
#: (:mod:`robcal.instruments.tracker_position`) is this one.
SIGMA_MM = 0.02

NAMES = ("inst.x", "inst.y", "inst.z", "inst.rx", "inst.ry", "inst.rz")
UNITS = ("mm", "mm", "mm", "rad", "rad", "rad")
KINDS = ("length", "length", "length", "angle", "angle", "angle")


@dataclass(frozen=True)
class Position:
    """A 3D instrument: tool positions in its own frame.

    Parameters
    ----------
    inst : tuple of 6 floats
        Instrument-from-world transform: x, y, z (mm), rx, ry, rz (rad).
    sigma : float
        Stated standard deviation of one coordinate (mm); by default the registry's
        (:mod:`robcal.instruments.tracker_position`).
    """

    inst: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sigma: float = SIGMA_MM
    n_outputs = 3
    instrument = "laser tracker"
    frame_note = (
        "a tracker measures in its own frame, whose pose (inst.*) absorbs where the robot's "
        "base stands"
    )

    def __post_init__(self) -> None:
        a = np.asarray(self.inst, dtype=np.float64).reshape(-1)
        if a.shape != (6,) or not np.all(np.isfinite(a)):
            raise InputError(f"the instrument transform must be 6 finite numbers, got {self.inst}")
        object.__setattr__(self, "inst", tuple(float(v) for v in a))

    def parameters(self) -> list[Parameter]:
        """The tracker pose as records (block ``instrument``)."""
        return block_records(NAMES, KINDS, "instrument", self.to_vector())

    @staticmethod
    def parameter_names() -> list[str]:
        """``inst.x/y/z`` (mm) and ``inst.rx/ry/rz`` (rad)."""
        return list(NAMES)

    @staticmethod
    def parameter_units() -> list[str]:
        """Units of :meth:`parameter_names`."""
        return list(UNITS)

    def to_vector(self) -> FloatArray:
        """The transform as a vector, shape (6,)."""
        return np.array(self.inst, dtype=np.float64)

    def with_vector(self, v: ArrayLike) -> Position:
        """The instrument with transform ``v``."""
        a = np.asarray(v, dtype=np.float64)
        return Position((a[0], a[1], a[2], a[3], a[4], a[5]), self.sigma)

    def predict(self, points: ArrayLike, station: ArrayLike | None = None) -> FloatArray:
        """Readings for tool points (n_poses, 3): shape (3 n_poses,), x, y, z of each pose."""
        p = np.asarray(points, dtype=np.float64)
        R = rpy_matrix(*self.inst[3:])
        return np.asarray((p @ R.T + np.asarray(self.inst[:3])).reshape(-1))

    @staticmethod
    def predict_many(points: FloatArray, own: FloatArray, station: ArrayLike) -> FloatArray:
        """Readings of many parameter sets: ``points`` (s, p, 3), ``own`` (s, 6) -> (s, 3 p)."""
        R = rpy_matrices(own[:, 3:6])
        out = np.einsum("sij,spj->spi", R, points) + own[:, None, 0:3]
        return np.asarray(out.reshape(points.shape[0], -1))

    def jacobians(
        self, points: ArrayLike, station: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Readings (3 n,), d reading / d point (3 n, 3) and d reading / d own (3 n, 6)."""
        p = np.asarray(points, dtype=np.float64)
        n = p.shape[0]
        R = rpy_matrix(*self.inst[3:])
        readings = (p @ R.T + np.asarray(self.inst[:3])).reshape(-1)
        d_point = np.tile(R, (n, 1))
        d_own = np.zeros((3 * n, 6))
        d_own[:, 0:3] = np.tile(np.eye(3), (n, 1))
        dR = rpy_derivatives(*self.inst[3:])
        for k in range(3):
            d_own[:, 3 + k] = (p @ dR[k].T).reshape(-1)
        return readings, d_point, d_own

    def frame_jacobians(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """How a tool point (robot frame) is taken into the tracker's frame, ``R p + t``:
        d point-in-frame / d point (3, 3) and d point-in-frame / d own (n, 3, 6)."""
        p = np.asarray(points, dtype=np.float64)
        _, d_point, d_own = self.jacobians(p)
        return d_point[:3], d_own.reshape(p.shape[0], 3, 6)

    def stands_at(self) -> tuple[FloatArray, str]:
        """Where the tracker stands in the robot's frame (its origin, ``-R^T t``; shape (1, 3),
        mm) and what it is."""
        R = rpy_matrix(*self.inst[3:])
        return (-(R.T @ np.asarray(self.inst[:3]))).reshape(1, 3), "laser tracker"


def fit_instrument(
    points: ArrayLike,
    measured: ArrayLike,
    orientations: tuple[ArrayLike, ArrayLike] | None = None,
) -> Position:
    """The rigid instrument-from-world transform that best maps ``points`` onto ``measured``.

    Least squares over rotations and translations (Kabsch: SVD of the centred cross-covariance,
    with the sign fix that keeps a proper rotation). ``points`` are tool points of the nominal
    model (n, 3), ``measured`` the instrument's readings of them (n, 3), both in mm. Points on
    one line leave the rotation about that line free: then ``orientations`` (the nominal flange
    rotations (n, 3, 3) and the measured ones in the instrument's frame, e.g. a 6D probe's) fix
    it, as the rotation nearest to the mean of ``measured_k @ flange_k.T``; without them it is
    an error that says what would fix it.
    """
    from robcal.rotations import rpy_from_matrix

    P = np.asarray(points, dtype=np.float64)
    M = np.asarray(measured, dtype=np.float64)
    if P.shape != M.shape or P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 3:
        raise InputError(f"fitting an instrument needs matching (n >= 3, 3) arrays, got "
                         f"{P.shape} and {M.shape}")  # fmt: skip
    cp, cm = P.mean(axis=0), M.mean(axis=0)
    U, s, Vt = np.linalg.svd((M - cm).T @ (P - cp))
    if s[1] <= 1e-9 * s[0]:
        if orientations is None:
            raise InputError(
                "the points lie on one line: the instrument's rotation about it is not fixed by "
                "positions; measure at least three poses off that line, or record orientations "
                "too (a 6D probe: instrument tracker-pose)"
            )
        flange = np.asarray(orientations[0], dtype=np.float64)
        seen = np.asarray(orientations[1], dtype=np.float64)
        Um, _, Vm = np.linalg.svd(np.einsum("nij,nkj->ik", seen, flange))
        R = Um @ np.diag([1.0, 1.0, np.sign(np.linalg.det(Um @ Vm))]) @ Vm
        t = cm - R @ cp
        rx, ry, rz = rpy_from_matrix(R)
        return Position((float(t[0]), float(t[1]), float(t[2]), rx, ry, rz))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    t = cm - R @ cp
    rx, ry, rz = rpy_from_matrix(R)
    return Position((float(t[0]), float(t[1]), float(t[2]), rx, ry, rz))
