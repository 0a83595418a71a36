"""Error statistics and parameter recovery on hand-worked examples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robcal.metrics import ErrorStats, Recovery, error_stats, recovery, robust_scale


def test_error_stats_hand_worked() -> None:
    # |e| = 3, 4, 0, 12: max 12, mean 19/4, RMS sqrt((9 + 16 + 0 + 144) / 4) = 13/2.
    s = error_stats([3.0, -4.0, 0.0, -12.0])
    assert s == ErrorStats(max=12.0, mean=4.75, rms=6.5, n=4)
    assert s.as_dict() == {"max": 12.0, "mean": 4.75, "rms": 6.5}


def test_error_stats_flattens_and_takes_absolute_values() -> None:
    s = error_stats([[-3.0, 4.0], [0.0, 12.0]])
    assert (s.max, s.mean, s.rms, s.n) == (12.0, 4.75, 6.5, 4)
    # All negative: the max of |e| is the most negative error, not the largest value.
    assert error_stats([-1.0, -2.0]).max == 2.0
    assert error_stats([-1.0, -2.0]).mean == 1.5


def test_small_integer_errors_are_taken_as_floats() -> None:
    # |int8(-128)| overflows in int8; robcal works in float64 whatever the input's dtype.
    s = error_stats(np.array([-128, 3], dtype=np.int8))
    assert (s.max, s.mean) == (128.0, 65.5)
    assert s.rms == pytest.approx(np.sqrt((128.0**2 + 9.0) / 2))
    # Median 0; deviations 128, 0, 1 in float (int8 would make the first -128): MAD 1.
    assert robust_scale(np.array([-128, 0, 1], dtype=np.int8)) == pytest.approx(1.4826)


def test_error_stats_of_nothing_is_nan() -> None:
    s = error_stats([])
    assert s.n == 0
    assert math.isnan(s.max) and math.isnan(s.mean) and math.isnan(s.rms)


def test_robust_scale_hand_worked() -> None:
    # Median 3; absolute deviations 2, 1, 0, 1, 97: their median is 1.
    assert robust_scale([1.0, 2.0, 3.0, 4.0, 100.0]) == pytest.approx(1.4826, rel=1e-12)
    # The median is subtracted first: a shift changes nothing.
    assert robust_scale([101.0, 102.0, 103.0, 104.0, 200.0]) == pytest.approx(1.4826, rel=1e-12)
    assert robust_scale([[1.0, 2.0], [3.0, 5.0]]) == pytest.approx(1.4826, rel=1e-12)


def test_robust_scale_floor() -> None:
    assert robust_scale([5.0, 5.0, 5.0]) == 0.0
    assert robust_scale([5.0, 5.0, 5.0], floor=0.25) == 0.25
    assert robust_scale([1.0, 2.0, 3.0], floor=0.25) == pytest.approx(1.4826, rel=1e-12)
    assert robust_scale([1.0, 2.0, 3.0], floor=2.0) == 2.0


def test_robust_scale_matches_the_gaussian_sigma() -> None:
    r = np.random.default_rng(3).normal(0.0, 0.02, 200_000)
    assert robust_scale(r) == pytest.approx(0.02, rel=0.01)


def test_recovery_and_z() -> None:
    out = recovery(
        ["a[1]", "d[2]", "theta[3]"],
        ["mm", "mm", "rad"],
        [0.5, -0.25, 1e-3],
        [0.1, 0.05, 0.0],
        {"a[1]": 0.3, "theta[3]": 2e-3},
    )
    assert out[0] == Recovery("a[1]", "mm", 0.3, 0.5, 0.1)
    assert out[0].z == pytest.approx(2.0)
    # A name missing from the truth has a true error of 0.
    assert out[1] == Recovery("d[2]", "mm", 0.0, -0.25, 0.05)
    assert out[1].z == pytest.approx(-5.0)
    # No standard deviation: z is infinite.
    assert out[2].true == 2e-3 and out[2].unit == "rad"
    assert out[2].z == math.inf
    with pytest.raises(ValueError):
        recovery(["a[1]", "d[2]"], ["mm"], [0.0, 0.0], [1.0, 1.0], {})
