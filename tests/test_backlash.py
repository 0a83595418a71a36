"""The backlash joint block: directions from the row order (against hand-worked rows), the
play's sign convention, what a campaign that never reverses a joint cannot see, and what
simulated point-to-point and trajectory campaigns recover with and without backlash."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from joint_error_cases import FLOOR_MM, run
from robcal.calibration import CalibrationOptions
from robcal.identifiability import analyze
from robcal.io import load_robot, read_dataset
from robcal.joint_error_simulation import JointErrors, parse_backlash
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.pipeline.build import build_problem
from robcal.pipeline.prepare import prepare
from robcal.problems import Backlash
from robcal.problems.backlash import DIRECTION, directions, reversals
from robcal.simulation import DEFAULT_ANCHOR, sample_configurations

ER20 = load_robot("er20_c10")


def test_directions_follow_the_last_motion_in_row_order() -> None:
    q = np.array([
        # moves up, pauses, up, down, pauses twice, up: the pauses keep the last direction
        [0.0, 5.0, 2.0], [1.0, 5.0, 2.0], [1.0, 5.0, 2.0], [2.0, 4.0, 2.0],
        [1.0, 4.0, 2.0], [1.0, 6.0, 2.0], [1.0, 6.0, 2.0], [3.0, 6.0, 2.0],
    ])  # fmt: skip
    s = directions(q)
    np.testing.assert_array_equal(s[:, 0], [1, 1, 1, 1, -1, -1, -1, 1])
    # still for three rows first: they take the first motion's direction (down)
    np.testing.assert_array_equal(s[:, 1], [-1, -1, -1, -1, -1, 1, 1, 1])
    np.testing.assert_array_equal(s[:, 2], 0)  # never moves
    np.testing.assert_array_equal(reversals(s), [2, 1, 0])
    # a change below the stillness threshold (1e-6 rad) is no motion
    jitter = np.array([[0.0], [1.0], [1.0 - 5e-7], [2.0]])
    np.testing.assert_array_equal(directions(jitter)[:, 0], [1, 1, 1, 1])


def test_the_play_lags_the_motion_by_half_on_each_side() -> None:
    q = np.array([[0.0] * 6, [0.1] * 6, [0.05] * 6])
    b = np.radians([0.02, 0.04, 0.0, 0.01, 0.0, 0.03])
    data = {DIRECTION: directions(q)}
    dq, d = Backlash(b).deflection(ER20, q, data)
    np.testing.assert_allclose(dq[1], -b / 2)  # after moving up the output is behind
    np.testing.assert_allclose(dq[2], +b / 2)  # after moving down, ahead
    np.testing.assert_allclose(dq[1] - dq[2], -b)  # the two sides differ by the whole play
    np.testing.assert_allclose(np.diagonal(d, axis1=1, axis2=2), -data[DIRECTION] / 2)
    # the simulation's truth, computed without the block, agrees
    sim = JointErrors(backlash=tuple(b)).true_joints(q) - q
    np.testing.assert_allclose(dq, sim, atol=1e-15)
    sets = np.random.default_rng(0).normal(0, 1e-3, (3, 6))
    loop = np.stack([Backlash(v).deflection(ER20, q, data)[0] for v in sets])
    np.testing.assert_allclose(Backlash(b).deflection_many(ER20, q, sets, data), loop)
    assert not np.any(Backlash(b).deflection(ER20, q, {})[0])  # elsewhere: the middle


def test_a_joint_that_never_reverses_cannot_show_its_play(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    span = ER20.q_max - ER20.q_min
    q = sample_configurations(rng, np.stack([ER20.q_min + 0.1 * span,
                                             ER20.q_max - 0.1 * span], 1), 120)  # fmt: skip
    q[:, 2] = np.linspace(-0.5, 0.8, 120)  # joint 3 only ever moves up
    sensor = PointDistance(DEFAULT_ANCHOR)
    frame = pd.DataFrame(np.degrees(q), columns=[f"j{k}" for k in range(1, 7)])
    frame["distance"] = sensor.predict(tool_points(ER20, q))
    path = tmp_path / "one_way.csv"
    frame.to_csv(path, index=False)
    notes: list[str] = []
    options = CalibrationOptions(extras=("backlash",))
    data, _, _ = prepare(read_dataset(path, 6), ER20, options, notes)
    said = [n for n in notes if "never reverse" in n]
    assert len(said) == 1 and "joint(s) 3 never reverse" in said[0] and "backlash[3]" in said[0]
    report = analyze(build_problem(ER20, data, options))
    assert "backlash[3]" not in report.chosen and "theta[3]" in report.chosen
    assert {"backlash[2]", "backlash[4]"} <= set(report.chosen)


def test_directions_come_from_the_whole_file(tmp_path: Path) -> None:
    q = np.radians(np.column_stack([np.sin(np.arange(30) / 3.0) * 20 + k for k in range(6)]))
    frame = pd.DataFrame(np.degrees(q), columns=[f"j{k}" for k in range(1, 7)])
    frame["distance"] = 1500.0 + np.arange(30)
    path = tmp_path / "path.csv"
    frame.to_csv(path, index=False)
    options = CalibrationOptions(extras=("backlash",), min_move_mm=0.0)
    data, _, _ = prepare(read_dataset(path, 6), ER20, options, [])
    every_fourth = np.arange(0, 30, 4)
    whole = directions(q)
    np.testing.assert_array_equal(data.select(every_fourth).derived[DIRECTION],
                                  whole[every_fourth])  # fmt: skip
    assert not np.array_equal(directions(q[every_fourth]), whole[every_fourth])


def test_backlash_option_text() -> None:
    assert parse_backlash("0.02", 6) == pytest.approx((np.radians(0.02),) * 6)
    assert parse_backlash(None, 6) is None
    with pytest.raises(Exception, match="give one value for all or one per joint"):
        parse_backlash("0.01,0.02", 6)


# --- simulated campaigns -------------------------------------------------------------------------
PLAY_DEG = (0.03, 0.05, 0.04, 0.02, 0.03, 0.0)
PLAY = ",".join(map(str, PLAY_DEG))
#: backlash[6] moves nothing measured (the tool point lies on axis 6)
SEEN = tuple(f"backlash[{j}]" for j in range(1, 6))
CAMPAIGNS = {
    "random poses": {"poses": 300},
    "trajectory": {"poses": 600, "path": "trajectory", "unmodelled_rms_mm": 0.0},
}


def _z(got: object, truth_deg: tuple[float, ...]) -> np.ndarray:
    value, std = got.value, got.std  # type: ignore[attr-defined]
    return np.array([(value[n] - np.radians(truth_deg[int(n[9]) - 1])) / std[n] for n in SEEN])


@pytest.mark.slow
@pytest.mark.parametrize("campaign", list(CAMPAIGNS))
def test_backlash_is_recovered(tmp_path: Path, campaign: str) -> None:
    errors = JointErrors(backlash=parse_backlash(PLAY, 6))
    got = run(tmp_path / "b", ("backlash",), joint_errors=errors, seed=1, **CAMPAIGNS[campaign])
    assert got.truth["joint_errors"]["backlash"]["backlash[2]"] == pytest.approx(0.05)
    z = _z(got, PLAY_DEG)
    assert np.all(np.abs(z) < 3), z
    assert got.validation_rms < 1.3 * FLOOR_MM, got.validation_rms


@pytest.mark.long
def test_backlash_over_20_seeds_recovered_and_not_invented(tmp_path: Path) -> None:
    """Medians over 20 seeds of random-pose campaigns: each play's |z| with the play, and
    without it."""
    errors = JointErrors(backlash=parse_backlash(PLAY, 6))
    with_play, clean = [], []
    for seed in range(20):
        kw = {"seed": seed, **CAMPAIGNS["random poses"]}
        with_play.append(_z(run(tmp_path / f"b{seed}", ("backlash",), joint_errors=errors, **kw),
                            PLAY_DEG))  # fmt: skip
        clean.append(_z(run(tmp_path / f"c{seed}", ("backlash",), **kw), (0.0,) * 6))
    assert np.all(np.median(np.abs(with_play), axis=0) < 1.5), np.median(np.abs(with_play), 0)
    assert np.all(np.median(np.abs(clean), axis=0) < 1.5), np.median(np.abs(clean), 0)
