from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import InputError
from robcal.robot import Robot
from robcal.simulation import (
    NOISE_KINDS,
    SEED_ERRORS,
    NoiseModel,
    matched_noise,
    seed_scenario,
    simulate,
)


def test_seed_table2_in_robcal_names(er20: Robot) -> None:
    assert len(SEED_ERRORS) == 16
    assert SEED_ERRORS["a[1]"] == 1.0 and SEED_ERRORS["d[4]"] == 0.85
    assert np.isclose(np.degrees(SEED_ERRORS["alpha[5]"]), -0.06)
    true = seed_scenario(er20).true_robot
    assert true.d[3] == pytest.approx(761.35 + 0.85)


@pytest.mark.parametrize("kind", NOISE_KINDS)
def test_matched_noise_has_the_asked_std(kind: str) -> None:
    noise = matched_noise(kind, 0.0115)
    e = noise.sample(np.random.default_rng(0), 200_000)
    if kind == "gaussian_outliers":
        inliers = e[np.abs(e) < 0.25]
        assert np.std(inliers) == pytest.approx(0.0115, rel=0.02)
        assert np.mean(np.abs(e) > 0.25) == pytest.approx(0.05, abs=0.003)
    else:
        assert np.std(e) == pytest.approx(0.0115, rel=0.02)
    if kind == "uniform":
        assert np.abs(e).max() <= 0.0115 * np.sqrt(3)


def test_bad_noise_kind() -> None:
    with pytest.raises(InputError, match="unknown noise kind"):
        NoiseModel("cauchy")


def test_one_generator_drives_everything(er20: Robot) -> None:
    sc = seed_scenario(er20)
    a = simulate(sc, np.random.default_rng(5))
    b = simulate(sc, np.random.default_rng(5))
    c = simulate(sc, np.random.default_rng(6))
    np.testing.assert_array_equal(a.measured, b.measured)
    assert not np.array_equal(a.q, c.q)
    assert a.q.shape == (100, 6) and a.n_identify == 50
    lo = np.radians([-30, -50, -45, -100, -90, -360])
    hi = np.radians([90, 50, 90, 100, 90, 360])
    assert np.all(a.q >= lo) and np.all(a.q <= hi)
    assert np.abs(a.measured - a.true).max() <= 0.02
