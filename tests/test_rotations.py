"""Rotation helpers against scipy and finite differences, batched and at their special cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robcal.errors import InputError
from robcal.rotations import (
    hat,
    left_jacobian_inverse,
    rotation_log,
    rpy_axes,
    rpy_derivatives,
    rpy_from_matrix,
    rpy_matrix,
)

ANGLES = (0.3, -0.7, 1.9)


def _exp(v: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(v).as_matrix()


def test_hat_hand_worked_and_batched(rng: np.random.Generator) -> None:
    np.testing.assert_array_equal(hat([1.0, 2.0, 3.0]), [[0, -3, 2], [3, 0, -1], [-2, 1, 0]])
    v = rng.normal(size=(2, 4, 3))
    u = rng.normal(size=(2, 4, 3))
    H = hat(v)
    assert H.shape == (2, 4, 3, 3)
    np.testing.assert_allclose((H @ u[..., None])[..., 0], np.cross(v, u), atol=1e-14)


def test_rotation_log_against_scipy_batched(rng: np.random.Generator) -> None:
    v = rng.normal(size=(2, 3, 3))
    v *= (rng.uniform(0.1, 3.0, (2, 3)) / np.linalg.norm(v, axis=-1))[..., None]
    R = Rotation.from_rotvec(v.reshape(-1, 3)).as_matrix().reshape(2, 3, 3, 3)
    out = rotation_log(R)
    assert out.shape == (2, 3, 3)
    np.testing.assert_allclose(out, v, atol=1e-12)
    np.testing.assert_allclose(rotation_log(np.eye(3)), np.zeros(3), atol=1e-15)


def _jl_inv_fd(e: np.ndarray) -> np.ndarray:
    """d log(exp(u) exp(e)) / du at u = 0, by central differences."""
    h = 1e-6
    out = np.empty((3, 3))
    for k in range(3):
        u = np.zeros(3)
        u[k] = h
        plus = Rotation.from_matrix(_exp(u) @ _exp(e)).as_rotvec()
        minus = Rotation.from_matrix(_exp(-u) @ _exp(e)).as_rotvec()
        out[:, k] = (plus - minus) / (2 * h)
    return out


@pytest.mark.parametrize("angle", [0.5, 1.5, 2.8])
def test_left_jacobian_inverse_against_differences(angle: float, rng: np.random.Generator) -> None:
    axes = rng.normal(size=(4, 3))
    e = angle * axes / np.linalg.norm(axes, axis=1)[:, None]
    J = left_jacobian_inverse(e)  # batched: each row its own
    assert J.shape == (4, 3, 3) and J.dtype == np.float64
    for k in range(4):
        np.testing.assert_allclose(J[k], _jl_inv_fd(e[k]), atol=2e-7)


def test_left_jacobian_inverse_at_zero_and_tiny_angles() -> None:
    np.testing.assert_array_equal(left_jacobian_inverse(np.zeros(3)), np.eye(3))
    tiny = np.array([1e-9, -2e-9, 0.5e-9])
    J = left_jacobian_inverse(tiny)
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J, np.eye(3) - 0.5 * hat(tiny), atol=1e-17)
    both = left_jacobian_inverse(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]]))
    np.testing.assert_array_equal(both[0], np.eye(3))
    np.testing.assert_allclose(both[1], _jl_inv_fd(np.array([0.0, 0.0, 0.5])), atol=2e-7)


def test_rpy_derivatives_against_differences() -> None:
    D = rpy_derivatives(*ANGLES)
    h = 1e-6
    for k in range(3):
        a = np.array(ANGLES)
        e = np.zeros(3)
        e[k] = h
        fd = (rpy_matrix(*(a + e)) - rpy_matrix(*(a - e))) / (2 * h)
        np.testing.assert_allclose(D[k], fd, atol=1e-9)


def test_rpy_axes_are_the_turning_axes() -> None:
    """d R / d angle = hat(axis) R: the axes of rx, ry and rz in the world frame."""
    R = rpy_matrix(*ANGLES)
    A = rpy_axes(ANGLES[1], ANGLES[2])
    D = rpy_derivatives(*ANGLES)
    for k in range(3):
        np.testing.assert_allclose(D[k] @ R.T, hat(A[k]), atol=1e-12)


def test_rpy_from_matrix_checks() -> None:
    np.testing.assert_allclose(rpy_from_matrix(rpy_matrix(*ANGLES)), ANGLES, atol=1e-12)
    with pytest.raises(InputError, match=r"^rotation holds a value that is not finite$"):
        rpy_from_matrix(np.full((3, 3), np.inf))
    proper = r"^rotation is not a proper rotation matrix \(R\^T R = I, det R = \+1\)$"
    with pytest.raises(InputError, match=proper):
        rpy_from_matrix(np.diag([1.0, 1.0, 1.2]))  # det > 0 but not orthogonal
    with pytest.raises(InputError, match=proper):
        rpy_from_matrix(np.diag([1.0, 1.0, -1.0]))  # orthogonal, but a reflection
    with pytest.raises(InputError, match=proper):
        rpy_from_matrix(np.eye(3) + 2e-9)  # just beyond the orthogonality tolerance
    rpy_from_matrix(np.eye(3) + 1e-10)  # within it
    with pytest.raises(InputError, match=r"rotation has shape \(2, 3\), expected \(3, 3\)"):
        rpy_from_matrix(np.eye(3)[:2])


def test_rpy_from_matrix_with_the_yaw_at_pi() -> None:
    """R[1, 0] = 0 with R[0, 0] < 0 is a yaw of pi, not a gimbal lock."""
    R = rpy_matrix(0.3, 0.2, np.pi)
    rx, ry, rz = rpy_from_matrix(R)
    np.testing.assert_allclose(rpy_matrix(rx, ry, rz), R, atol=1e-12)
    assert abs(abs(rz) - np.pi) < 1e-12
