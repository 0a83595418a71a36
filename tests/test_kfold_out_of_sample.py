"""k-fold validation is out of sample: no fold's fit sees its own validation rows.

Every reading of one validation fold gets a planted error of +2 mm (two hundred times the noise,
far below the gross-error stop); the fold is the one :func:`robcal.splits.split` deals for the
same seed, as ``calibrate`` does. That fold's fit sees none of them, so it predicts the true
distances there and each of its validation errors is the planted -2 mm to within the noise and
the fit's own uncertainty (hundredths of a mm). A fit that saw any of them pulls the model toward
them by the readings' leverage and leaves 0.6 to 1.5 mm here, so the test fails for sure if the
fold's fit saw all, or only some, of its own rows (checked by planting both). The fits are
unregularized (``prior="none"``): the k-fold split is the same with the tolerance prior, but the
evidence's scale of the tolerances (:mod:`robcal.evidence`) holds a toleranced robot closer to
its reference and so pulls less toward any one fold, which would weaken the test. And least squares
fits its own rows at least as well as rows it never saw (the PRESS identity: a left-out
residual is the in-sample one times ``(I - H)^-1``), so the k-fold errors must be measurably
larger than the main fit's in-sample residuals at the same rows; a k-fold that fitted every
fold on all poses would reproduce them exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robcal.calibration import CalibrationOptions, calibrate
from robcal.io import read_dataset, write_dataset
from robcal.robot import Robot
from robcal.simulation import random_errors, simulate_stations
from robcal.splits import SplitSpec, split

N_POSES = 40
ERROR_MM = 2.0
KFOLD = 5


@pytest.mark.slow
def test_each_pose_is_validated_by_a_fit_that_never_saw_it(tmp_path: Path, er20: Robot) -> None:
    rng = np.random.default_rng(1)
    sim = simulate_stations(er20, random_errors(er20, rng), N_POSES, rng)
    # every reading of one validation fold 2 mm too long: that fold's fit sees none of them,
    # unless it sees some of its own rows
    folds, _ = split(N_POSES, SplitSpec("random"), 0.2, KFOLD, seed=0)
    planted = folds[2]
    measured = sim.measured.copy()
    measured[planted] += ERROR_MM
    path = write_dataset(tmp_path / "planted.csv", sim.q, measured)
    opts = CalibrationOptions(kfold=KFOLD, seed=0, curve=False, prior="none")
    res = calibrate(er20, read_dataset(path, 6), opts)
    v = res.validation
    rows = np.arange(2, N_POSES + 2)  # file rows: header = 1
    assert sorted(v.rows.tolist()) == rows.tolist()  # every pose validated exactly once
    assert res.calibration_rows.tolist() == rows.tolist()  # the main fit used every pose
    after = v.after[np.argsort(v.rows)]  # validation error by pose
    in_sample = res.fit_after  # the main fit's residual by pose, same sign convention
    # the planted readings: predicted from a fit without any of them, the whole error shows
    np.testing.assert_allclose(after[planted], -ERROR_MM, atol=0.1)
    # while the fit that saw them absorbed part of it (what an in-sample figure would show)
    assert np.all(np.abs(in_sample[planted] + ERROR_MM) > 0.3)
    # left-out errors are larger than the in-sample residuals, measurably, over the file
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    assert rms(after) > 1.2 * rms(in_sample)
    clean = ~np.isin(np.arange(N_POSES), planted)
    assert rms(after[clean]) > 1.2 * rms(in_sample[clean])
