"""Orientation conventions of measurement files: their names, and rotation matrices from them.

A 6D instrument states an orientation in one of many conventions. robcal names each one by a
short text, case-sensitive in the axes only:

``quat-wxyz``, ``quat-xyzw``
    A unit quaternion, scalar first or last. Either sign is the same rotation. A norm off 1 by
    more than :data:`QUAT_NORM_TOL` is refused (the row is named); a smaller error is
    normalised away.
``rotvec-rad``, ``rotvec-deg``
    A rotation vector: the unit axis times the angle.
``euler-AXES-UNIT`` (``rpy-AXES-UNIT`` is the same)
    Three angles about the three axes ``AXES``, in the order written, in ``deg`` or ``rad``.
    Lower case means **extrinsic** (fixed axes): ``euler-xyz-deg`` turns about the fixed x, then
    the fixed y, then the fixed z axis, ``R = Rz(c) Ry(b) Rx(a)`` for columns ``(a, b, c)`` (URDF's
    roll-pitch-yaw). Upper case means **intrinsic** (moving axes): ``euler-ZYX-deg`` turns
    about z, then the new y, then the newest x, ``R = Rz(a) Ry(b) Rx(c)`` for columns
    ``(a, b, c)``: the same rotation as ``euler-xyz`` with the columns reversed (yaw, pitch,
    roll). These are scipy's ``Rotation.from_euler`` conventions. Any three axes with no two
    neighbours equal are accepted (``ZYZ`` too); mixed case is refused.

Everything returned is a rotation matrix (n, 3, 3) that takes vectors from the rotated frame to
the reference frame. Pure functions; no file reading.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import DataError, InputError

FloatArray = NDArray[np.float64]

#: Largest |norm - 1| of a quaternion that is normalised rather than refused.
QUAT_NORM_TOL = 1e-3

#: The accepted forms, as the error message lists them.
ACCEPTED = (
    "quat-wxyz, quat-xyzw, rotvec-rad, rotvec-deg, euler-xyz-deg (extrinsic, fixed axes: "
    "lower case) or euler-ZYX-deg (intrinsic, moving axes: upper case), any three axes, "
    "deg or rad; rpy-... is the same as euler-..."
)

_ANGLE = {"deg": math.pi / 180.0, "rad": 1.0}
_EULER = re.compile(r"(?:euler|rpy)-([xyzXYZ]{3})-(\w+)", re.IGNORECASE)


@dataclass(frozen=True)
class Convention:
    """A parsed orientation convention.

    Attributes
    ----------
    kind : {"quat", "rotvec", "euler"}
    order : str
        ``"wxyz"`` or ``"xyzw"`` for a quaternion, ``"xyz"`` for a rotation vector, the axes for
        Euler angles (lower case extrinsic, upper case intrinsic).
    unit : {"deg", "rad", "1"}
        The unit of the values (``"1"`` for a quaternion).
    """

    kind: str
    order: str
    unit: str

    @property
    def text(self) -> str:
        """The canonical name, e.g. ``quat-wxyz``, ``rotvec-deg``, ``euler-ZYX-rad``."""
        if self.kind == "quat":
            return f"quat-{self.order}"
        if self.kind == "rotvec":
            return f"rotvec-{self.unit}"
        return f"euler-{self.order}-{self.unit}"

    @property
    def n_values(self) -> int:
        """Number of values per orientation: 4 for a quaternion, else 3."""
        return 4 if self.kind == "quat" else 3

    @property
    def intrinsic(self) -> bool:
        """Euler angles about moving axes (upper case)."""
        return self.kind == "euler" and self.order.isupper()

    @property
    def components(self) -> tuple[str, ...]:
        """Default column names, in the order of the values: ``qw, qx, qy, qz`` (or
        ``qx, qy, qz, qw``), ``rx, ry, rz`` for a rotation vector, ``e1, e2, e3`` for Euler angles
        (the angles about the axes in the order the convention names them)."""
        if self.kind == "quat":
            return tuple(f"q{c}" for c in self.order)
        if self.kind == "rotvec":
            return ("rx", "ry", "rz")
        return ("e1", "e2", "e3")

    def describe(self) -> str:
        """The convention in words."""
        if self.kind == "quat":
            first = "scalar first" if self.order == "wxyz" else "scalar last"
            return f"unit quaternion ({self.order}, {first})"
        if self.kind == "rotvec":
            return f"rotation vector (axis times angle, {self.unit})"
        axes = ", then ".join(self.order.lower())
        how = "moving axes (intrinsic)" if self.intrinsic else "fixed axes (extrinsic)"
        return f"Euler angles about {how} {axes}, {self.unit}"


def parse_convention(text: str) -> Convention:
    """The :class:`Convention` named by ``text`` (see the module's grammar).

    Raises
    ------
    InputError
        One line listing the accepted forms, for anything else.
    """
    raw = str(text).strip()
    low = raw.lower()
    if low in ("quat-wxyz", "quat-xyzw"):
        return Convention("quat", low[5:], "1")
    if low in ("rotvec-rad", "rotvec-deg"):
        return Convention("rotvec", "xyz", low[7:])
    match = _EULER.fullmatch(raw)
    if match is not None:
        axes, unit = match.group(1), match.group(2).lower()
        if not (axes.islower() or axes.isupper()):
            raise InputError(f"orientation convention {raw!r}: axes {axes!r} mix upper case "
                             "(intrinsic) and lower case (extrinsic); expected one of "
                             f"{ACCEPTED}")  # fmt: skip
        if axes[0].lower() == axes[1].lower() or axes[1].lower() == axes[2].lower():
            raise InputError(f"orientation convention {raw!r}: two neighbouring axes are the "
                             f"same; expected one of {ACCEPTED}")  # fmt: skip
        if unit in _ANGLE:
            return Convention("euler", axes, unit)
    raise InputError(f"unknown orientation convention {raw!r}; expected {ACCEPTED}")


def _axis_matrices(axis: str, angles: FloatArray) -> FloatArray:
    """Elementary rotations about ``axis`` (x, y or z) by ``angles`` (n,), rad; (n, 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    i = "xyz".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R = np.zeros((angles.shape[0], 3, 3))
    R[:, i, i] = 1.0
    R[:, j, j] = c
    R[:, k, k] = c
    R[:, j, k] = -s
    R[:, k, j] = s
    return R


def _quat_matrices(wxyz: FloatArray) -> FloatArray:
    w, x, y, z = wxyz.T
    R = np.empty((wxyz.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _rotvec_matrices(v: FloatArray) -> FloatArray:
    """Rodrigues' formula, with its series near zero."""
    theta = np.linalg.norm(v, axis=1)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    K = np.zeros((v.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return np.asarray(np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K))


def to_matrix(
    values: ArrayLike,
    convention: Convention | str,
    *,
    where: str = "orientation",
    rows: ArrayLike | None = None,
) -> FloatArray:
    """Rotation matrices from orientations in ``convention``.

    Parameters
    ----------
    values : array (n, k)
        One orientation per row; ``k`` is 4 for a quaternion, else 3; angles in the
        convention's unit.
    convention : Convention or str
        A :class:`Convention` or its text (:func:`parse_convention`).
    where : str
        What to name in an error (a file).
    rows : array (n,) of int, optional
        The row number of each orientation in its file, for errors; default ``1..n``.

    Returns
    -------
    array (n, 3, 3)

    Raises
    ------
    DataError
        A value that is not finite, or a quaternion whose norm is off 1 by more than
        :data:`QUAT_NORM_TOL` (naming the row).
    InputError
        Values of the wrong shape or an unknown convention.
    """
    conv = parse_convention(convention) if isinstance(convention, str) else convention
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != conv.n_values:
        raise InputError(f"{where}: a {conv.text} orientation has {conv.n_values} values per "
                         f"row; got an array of shape {v.shape}")  # fmt: skip
    row_numbers = np.arange(1, v.shape[0] + 1) if rows is None else np.asarray(rows)
    bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1))
    if bad.size:
        raise DataError(f"{where} row {int(row_numbers[bad[0]])}: an orientation value is not "
                        "finite")  # fmt: skip
    if conv.kind == "quat":
        wxyz = v if conv.order == "wxyz" else v[:, [3, 0, 1, 2]]
        norm = np.linalg.norm(wxyz, axis=1)
        off = np.flatnonzero(np.abs(norm - 1.0) > QUAT_NORM_TOL)
        if off.size:
            i = off[0]
            raise DataError(f"{where} row {int(row_numbers[i])}: the quaternion "
                            f"({', '.join(f'{c:g}' for c in v[i])}, {conv.order}) has norm "
                            f"{norm[i]:.6g}; a unit quaternion is expected (off by at most "
                            f"{QUAT_NORM_TOL:g})")  # fmt: skip
        return _quat_matrices(wxyz / norm[:, None])
    factor = _ANGLE[conv.unit]
    if conv.kind == "rotvec":
        return _rotvec_matrices(v * factor)
    angles = v * factor
    mats = [_axis_matrices(a.lower(), angles[:, i]) for i, a in enumerate(conv.order)]
    # Intrinsic: R = R1 R2 R3; extrinsic: R = R3 R2 R1.
    first, second, third = mats if conv.intrinsic else mats[::-1]
    return np.asarray(first @ second @ third)


def _quat_from_matrices(R: FloatArray) -> FloatArray:
    """Unit quaternions (n, 4), wxyz with w >= 0 (Shepperd's method: the largest of the four
    candidates' diagonals)."""
    n = R.shape[0]
    tr = np.trace(R, axis1=1, axis2=2)
    diag = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    pick = np.argmax(diag, axis=1)
    q = np.empty((n, 4))
    for k in range(4):
        m = pick == k
        if not np.any(m):
            continue
        r = R[m]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr[m])
            vx, vy = (r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s
            q[m] = np.stack([0.25 * s, vx, vy, (r[:, 1, 0] - r[:, 0, 1]) / s], axis=1)
            continue
        i = k - 1
        j, k2 = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k2, k2])
        out = np.empty((int(m.sum()), 4))
        out[:, 0] = (r[:, k2, j] - r[:, j, k2]) / s
        out[:, 1 + i] = 0.25 * s
        out[:, 1 + j] = (r[:, j, i] + r[:, i, j]) / s
        out[:, 1 + k2] = (r[:, k2, i] + r[:, i, k2]) / s
        q[m] = out
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True))


def from_matrix(rotations: ArrayLike, convention: Convention | str) -> FloatArray:
    """Orientations in ``convention`` of rotation matrices: the inverse of :func:`to_matrix`.

    Parameters
    ----------
    rotations : array (n, 3, 3)
        Proper rotation matrices (to 1e-6).
    convention : Convention or str

    Returns
    -------
    array (n, k)
        Quaternions with a non-negative scalar part; rotation vectors with angles in
        ``[0, pi]``; Euler angles as scipy returns them (the middle one in ``[-pi/2, pi/2]``
        for three distinct axes, in ``[0, pi]`` otherwise; at gimbal lock the third is 0 and
        the first takes the whole turn about the common axis), in the convention's unit.

    Raises
    ------
    InputError
        An array of the wrong shape, or a matrix that is not a proper rotation.
    """
    conv = parse_convention(convention) if isinstance(convention, str) else convention
    R = np.asarray(rotations, dtype=np.float64)
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise InputError(f"rotations must have shape (n, 3, 3), got {R.shape}")
    ortho = np.max(np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)), axis=(1, 2))
    bad = np.flatnonzero(~(ortho < 1e-6) | ~(np.linalg.det(R) > 0.0))
    if bad.size:
        raise InputError(f"rotation {int(bad[0])} is not a proper rotation matrix "
                         "(R^T R = I, det R = +1)")  # fmt: skip
    if conv.kind == "euler":
        from scipy.spatial.transform import Rotation

        with warnings.catch_warnings():  # at gimbal lock the third angle is 0; R still holds
            warnings.simplefilter("ignore", UserWarning)
            angles = Rotation.from_matrix(R).as_euler(conv.order)
        return np.asarray(angles / _ANGLE[conv.unit]).reshape(-1, 3)
    q = _quat_from_matrices(R)
    if conv.kind == "quat":
        return q if conv.order == "wxyz" else np.asarray(q[:, [1, 2, 3, 0]])
    sin_half = np.linalg.norm(q[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(sin_half, q[:, 0])
    small = sin_half < 1e-12
    scale = np.where(small, 2.0, angle / np.where(small, 1.0, sin_half))
    return np.asarray(q[:, 1:] * scale[:, None] / _ANGLE[conv.unit])
