"""A joint block end to end: registered by name, offered by ``--extras``, identified by LM.

The block is the test-only transmission error of ``joint_scale_block.py``: the data come from a
robot whose joint 2 turns 0.2% more than commanded, and a calibration that offers the block
finds it, while one that does not is left with a residual far above the noise.
"""

from __future__ import annotations

import numpy as np

from helpers import random_q
from joint_scale_block import JointScale
from robcal.calibration import known_extras, parse_extras, station_candidates
from robcal.estimators import levenberg_marquardt
from robcal.identifiability import analyze
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS

TRUE_SCALE = np.array([0.0, 2e-3, 0.0, 0.0, 0.0, 0.0])


def _data(er20: Robot) -> tuple[np.ndarray, np.ndarray, PointDistance]:
    rng = np.random.default_rng(21)
    true = er20.with_errors(SEED_ERRORS)
    q = random_q(er20, rng, 120)
    sensor = PointDistance((1645.0, 950.0, 300.0))
    truth = Problem(true, sensor, q, np.zeros(120), (), blocks=(JointScale(TRUE_SCALE),))
    measured = truth.predict(truth.full()) + rng.normal(0.0, 0.01, 120)
    return q, measured, sensor


def test_registration_makes_the_block_an_extra(er20: Robot) -> None:
    assert "joint-scale" in known_extras() and parse_extras("beta,joint-scale")[1] == "joint-scale"
    names = station_candidates(er20, ["joint-scale"])
    assert names[-6:] == [f"qscale[{j}]" for j in range(1, 7)]


def test_lm_identifies_a_transmission_error_only_when_offered(er20: Robot) -> None:
    q, measured, sensor = _data(er20)
    names = station_candidates(er20, ["joint-scale"])
    offered = Problem(er20, sensor, q, measured, names, blocks=(JointScale.zero(er20),))
    report = analyze(offered)
    assert "qscale[2]" in report.chosen
    est = levenberg_marquardt(offered.with_free(report.chosen))
    k = report.chosen.index("qscale[2]")
    assert abs(est.delta[k] - TRUE_SCALE[1]) < 4 * est.std[k]
    assert est.std[k] < 0.1 * TRUE_SCALE[1]
    assert est.rms_residual < 0.012  # the 0.01 mm noise
    plain = Problem(er20, sensor, q, measured, station_candidates(er20, []))
    without = levenberg_marquardt(plain.with_free(analyze(plain).chosen))
    assert without.rms_residual > 5 * est.rms_residual
