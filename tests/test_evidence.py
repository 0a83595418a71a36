"""The evidence's scale of the tolerances (robcal.evidence) on linear problems of known answer."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.evidence import SCALE_FLOOR, prior_scale


def _one_direction(b: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """One parameter (tolerance 1) read by one reading of noise 1 with information ``lam``:
    the least-squares estimate is ``b``. Returns ``A``, ``r`` at delta = 0 (residual A x + r)."""
    return np.array([[np.sqrt(lam)]]), np.array([-np.sqrt(lam) * b])


@pytest.mark.parametrize(("b", "lam"), [(0.474, 5.56), (1.0, 4.0), (2.0, 100.0)])
def test_one_significant_direction_gives_b_squared_less_its_noise(b: float, lam: float) -> None:
    A, r = _one_direction(b, lam)
    s = prior_scale(A, r, 1.0, np.array([0]), np.array([1.0]), np.zeros(1))
    assert s == pytest.approx(min(1.0, np.sqrt(b**2 - 1.0 / lam)), rel=1e-6)


def test_an_estimate_within_its_noise_leaves_the_parameter_at_its_reference() -> None:
    A, r = _one_direction(0.3, 5.0)  # lam b^2 = 0.45 < 1
    assert prior_scale(A, r, 1.0, np.array([0]), np.array([1.0]), np.zeros(1)) == SCALE_FLOOR


def test_the_point_of_linearization_does_not_change_the_answer() -> None:
    A, r0 = _one_direction(0.8, 10.0)
    x = np.array([0.5])  # the same linear problem seen from x: residual there is A x + r0
    s0 = prior_scale(A, r0, 1.0, np.array([0]), np.array([1.0]), np.zeros(1))
    s1 = prior_scale(A, A @ x + r0, 1.0, np.array([0]), np.array([1.0]), x)
    assert s1 == pytest.approx(s0, rel=1e-9) and s0 < 1.0


def test_well_determined_errors_give_their_size_and_never_a_wider_prior() -> None:
    rng = np.random.default_rng(0)
    n, m = 8, 400
    tol = np.full(n, 2.0)
    A = rng.normal(size=(m, n)) * 10.0
    for size, expected in ((0.2, 0.2), (3.0, 1.0)):  # errors of 0.2 or 3 tolerances
        truth = tol * size * rng.choice([-1.0, 1.0], n)
        r = -(A @ truth) + rng.normal(scale=0.01, size=m)
        s = prior_scale(A, r, 0.01, np.arange(n), 1.0 / tol, np.zeros(n))
        assert s == pytest.approx(expected, rel=0.02)


def test_a_free_parameter_takes_no_part_and_no_tolerance_means_no_scale() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(50, 2)) * 5.0
    r = -(A @ np.array([0.1, 40.0]))  # parameter 1 free (no tolerance) and far off
    s = prior_scale(A, r, 0.01, np.array([0]), np.array([1.0]), np.zeros(2))
    assert s == pytest.approx(0.1, rel=0.01)
    assert prior_scale(A, r, 0.01, np.array([], dtype=np.intp), np.array([]), np.zeros(2)) == 1.0
