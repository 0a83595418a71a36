"""k-fold validation is out of sample: no fold's fit sees its own validation rows.

A reading with a planted error of +2 mm (two hundred times the noise, far below the gross-error
stop) tells the two apart for sure. A fit that never saw it predicts the true distance there, so
its validation error is the planted -2 mm to within the noise and the fit's own uncertainty
(hundredths of a mm). A fit that saw it pulls the model toward it by the reading's leverage
``h`` and leaves ``(1 - h) * 2 mm``: 1.3 mm here (h ~ 0.34: 19 parameters on 40 poses, with the prior).
And pose by pose, least squares fits its own rows at least as well as rows it never saw (the
PRESS identity: a left-out residual is the in-sample one times ``(I - H)^-1``), so the k-fold
errors must be measurably larger than the main fit's in-sample residuals at the same rows; a
k-fold that fitted every fold on all poses would reproduce them exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robcal.calibration import CalibrationOptions, calibrate
from robcal.io import read_dataset, write_dataset
from robcal.robot import Robot
from robcal.simulation import random_errors, simulate_stations

N_POSES = 40
PLANTED = 17  # the pose (index) whose reading is 2 mm too long
ERROR_MM = 2.0


def test_each_pose_is_validated_by_a_fit_that_never_saw_it(tmp_path: Path, er20: Robot) -> None:
    rng = np.random.default_rng(1)
    sim = simulate_stations(er20, random_errors(er20, rng), N_POSES, rng)
    measured = sim.measured.copy()
    measured[PLANTED] += ERROR_MM
    path = write_dataset(tmp_path / "planted.csv", sim.q, measured)
    res = calibrate(er20, read_dataset(path, 6), CalibrationOptions(kfold=5, curve=False))
    v = res.validation
    rows = np.arange(2, N_POSES + 2)  # file rows: header = 1
    assert sorted(v.rows.tolist()) == rows.tolist()  # every pose validated exactly once
    assert res.calibration_rows.tolist() == rows.tolist()  # the main fit used every pose
    after = v.after[np.argsort(v.rows)]  # validation error by pose
    in_sample = res.fit_after  # the main fit's residual by pose, same sign convention
    # the planted reading: predicted from a fit without it, the whole error shows
    assert abs(after[PLANTED] + ERROR_MM) < 0.1
    # while the fit that saw it absorbed a third of it (what an in-sample figure would show)
    assert abs(in_sample[PLANTED] + ERROR_MM) > 0.5
    # left-out errors are larger than the in-sample residuals, measurably, over the file
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    assert rms(after) > 1.2 * rms(in_sample)
    clean = np.arange(N_POSES) != PLANTED
    assert rms(after[clean]) > 1.2 * rms(in_sample[clean])
