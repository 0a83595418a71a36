"""The latency joint block: velocities from the file's own rows (against the path's own
derivatives and its previous rows, not against the block), computed before any split, in
samples or seconds, and what simulated trajectories with and without a latency recover."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from joint_error_cases import FLOOR_MM, run
from robcal.calibration import CalibrationOptions, calibrate
from robcal.errors import DataError
from robcal.handout import latency_cause
from robcal.io import load_robot, read_dataset
from robcal.pipeline.build import build_problem
from robcal.pipeline.prepare import prepare
from robcal.problems.latency import (
    ACCELERATION,
    ACCELERATION_S,
    VELOCITY,
    VELOCITY_S,
    Latency,
    row_data,
)

ER20 = load_robot("er20_c10")


def _path(n: int = 200, w: float = 0.03) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth 6-joint path q_j(i) = A_j sin(w_j i + p_j) and its exact derivatives."""
    i = np.arange(n, dtype=float)[:, None]
    amp, ws, ph = np.linspace(0.2, 0.7, 6), w * np.linspace(0.5, 1.5, 6), np.linspace(0, 3, 6)
    q = amp * np.sin(ws * i + ph)
    return q, amp * ws * np.cos(ws * i + ph), -amp * ws**2 * np.sin(ws * i + ph)


def test_velocity_and_acceleration_are_the_paths_own() -> None:
    q, v, a = _path()
    got = row_data(q)
    inner = slice(2, -2)  # the first and last two rows extrapolate the window's cubic
    np.testing.assert_allclose(got[VELOCITY][inner], v[inner], atol=2e-7)  # |v| <= 0.03 rad
    np.testing.assert_allclose(got[VELOCITY], v, atol=3e-6)
    np.testing.assert_allclose(got[ACCELERATION][inner], a[inner], atol=2e-5)  # |a| <= 1e-3
    np.testing.assert_allclose(got[ACCELERATION], a, atol=1e-4)
    assert VELOCITY_S not in got


def test_per_second_with_uneven_time_stamps() -> None:
    i = np.arange(300, dtype=float)
    t = 0.01 * i + 0.002 * np.sin(0.05 * i)  # increasing, unevenly spaced
    omega = np.linspace(0.5, 3.0, 6)
    q = np.sin(omega * t[:, None])
    got = row_data(q, t)
    inner = slice(3, -3)
    np.testing.assert_allclose(got[VELOCITY_S][inner], (omega * np.cos(omega * t[:, None]))[inner],
                               atol=2e-4)  # fmt: skip
    np.testing.assert_allclose(
        got[ACCELERATION_S][inner], (-(omega**2) * np.sin(omega * t[:, None]))[inner], atol=2e-2
    )
    with pytest.raises(DataError, match="must increase from row to row"):
        row_data(q, t[::-1], "late.csv")


def test_a_whole_sample_latency_reads_the_previous_row() -> None:
    """tau = +1 sample puts each row at its predecessor's joints, tau = -1 at its successor's,
    up to the path's third-order term (jerk / 6); the first-order term alone leaves half the
    acceleration."""
    q, _, a = _path(w=0.05)
    data = row_data(q)
    inner = slice(3, -3)
    jerk = np.abs(np.gradient(a, axis=0)).max()  # about A w**3
    for tau, neighbour in ((1.0, np.roll(q, 1, axis=0)), (-1.0, np.roll(q, -1, axis=0))):
        dq, d = Latency(tau).deflection(ER20, q, data)
        err = np.abs(q + dq - neighbour)[inner].max()
        assert err < 1.1 * jerk / 6, (err, jerk / 6)
        first_order = np.abs(q - tau * data[VELOCITY] - neighbour)[inner].max()
        assert first_order > 0.9 * np.abs(a).max() / 2 > 20 * err
        np.testing.assert_allclose(d[:, :, 0], -data[VELOCITY] + tau * data[ACCELERATION])
    many = Latency().deflection_many(ER20, q, np.array([[1.0], [-0.5]]), data)
    for k, tau in enumerate((1.0, -0.5)):
        np.testing.assert_allclose(many[k], Latency(tau).deflection(ER20, q, data)[0], atol=1e-15)
    # configurations without the rows' data (elsewhere in the workspace): no effect
    assert not np.any(Latency(1.0).deflection(ER20, q, {})[0])


def _file(tmp_path: Path, n: int = 40, time: bool = False) -> Path:
    q, _, _ = _path(n)
    frame = pd.DataFrame(np.degrees(q), columns=[f"j{k}" for k in range(1, 7)])
    frame["distance"] = 1200.0 + 10 * np.sin(np.arange(n) / 5.0)
    if time:
        frame["time_s"] = 0.004 * np.arange(n)
    path = tmp_path / "path.csv"
    frame.to_csv(path, index=False)
    return path


def test_velocities_come_from_the_whole_file_before_rows_are_left_out(tmp_path: Path) -> None:
    dataset = read_dataset(_file(tmp_path), 6)
    options = CalibrationOptions(extras=("latency",), min_move_mm=0.0)
    data, _, _ = prepare(dataset, ER20, options, [])
    whole = row_data(dataset.q)[VELOCITY]
    every_third = np.arange(0, dataset.n_poses, 3)
    subset = data.select(every_third)
    np.testing.assert_array_equal(subset.derived[VELOCITY], whole[every_third])
    # computed on the subset instead it would be three times as large
    assert (
        np.abs(row_data(dataset.q[every_third])[VELOCITY][2:-2]).max()
        > 2 * np.abs(whole[every_third][2:-2]).max()
    )
    problem = build_problem(ER20, subset, options)
    np.testing.assert_array_equal(problem.chain.pose_data[VELOCITY], whole[every_third])
    (rec,) = [r for r in problem.space.records if r.block == "latency"]
    assert (rec.name, rec.kind, rec.unit, rec.tolerance) == ("latency", "samples", "samples", None)


def test_a_time_column_makes_the_latency_seconds(tmp_path: Path) -> None:
    dataset = read_dataset(_file(tmp_path, time=True), 6)
    options = CalibrationOptions(extras=("latency",), min_move_mm=0.0)
    data, _, _ = prepare(dataset, ER20, options, [])
    problem = build_problem(ER20, data, options)
    (rec,) = [r for r in problem.space.records if r.block == "latency"]
    assert (rec.kind, rec.unit, rec.display_unit) == ("time", "s", "ms")
    np.testing.assert_allclose(problem.chain.pose_data[VELOCITY_S],
                               data.derived[VELOCITY] / 0.004, rtol=1e-9)  # fmt: skip


def test_the_latency_cause_names_the_extra() -> None:
    reading = np.cumsum(np.sin(np.arange(200) / 9.0))
    cause = latency_cause(np.gradient(reading), reading)
    assert cause is not None and "--extras latency fits it" in cause.sentence


# --- simulated trajectories ----------------------------------------------------------------------
TRAJECTORY = {"path": "trajectory", "poses": 600, "unmodelled_rms_mm": 0.0, "errors": "paper"}


@pytest.mark.slow
def test_one_sample_latency_is_recovered_on_the_trajectory(tmp_path: Path) -> None:
    from robcal.joint_error_simulation import JointErrors

    got = run(tmp_path / "late", ("latency",), joint_errors=JointErrors(latency=1.0),
              **TRAJECTORY)  # fmt: skip
    assert got.truth["joint_errors"]["latency"]["samples"] == 1.0
    tau, std = got.value["latency"], got.std["latency"]
    # measured: 0.99654 +- 0.00193 samples; validation RMS 0.0127 mm (floor 0.0115)
    assert abs(tau - 1.0) < 3 * std and std < 0.01, (tau, std)
    assert got.validation_rms < 1.5 * FLOOR_MM, got.validation_rms
    # without the block the same data validate far above the floor
    plain = calibrate(ER20, got.result.dataset, CalibrationOptions(curve=False))
    assert np.sqrt(np.mean(plain.validation.after**2)) > 5 * FLOOR_MM


@pytest.mark.slow
def test_the_latency_in_seconds_with_a_time_column(tmp_path: Path) -> None:
    from robcal.joint_error_simulation import JointErrors

    got = run(tmp_path / "late", (), joint_errors=JointErrors(latency=1.0), **TRAJECTORY)
    frame = pd.read_csv(tmp_path / "late" / "data.csv")
    frame["time_s"] = 0.004 * np.arange(len(frame))  # a 250 Hz stream: 1 sample is 4 ms
    timed = tmp_path / "timed.csv"
    frame.to_csv(timed, index=False)
    res = calibrate(ER20, read_dataset(timed, 6),
                    CalibrationOptions(extras=("latency",), curve=False))  # fmt: skip
    i = res.estimate.names.index("latency")
    tau, std = res.estimate.delta[i], res.estimate.std[i]
    assert abs(tau - 0.004) < 3 * std and std < 4e-5, (tau, std)
    assert not [w for w in res.warnings if "columns not used" in w and "time_s" in w]
    assert got.result.dataset.n_poses == len(frame)


@pytest.mark.long
def test_no_latency_is_invented_on_clean_trajectories(tmp_path: Path) -> None:
    """20 seeds of the same trajectory campaign without a latency: each estimate within 3 of
    its standard deviations of 0, and the fit at the floor."""
    z, rms = [], []
    for seed in range(20):
        got = run(tmp_path / f"s{seed}", ("latency",), seed=seed, **TRAJECTORY)
        z.append(got.value["latency"] / got.std["latency"])
        rms.append(got.validation_rms)
    assert np.all(np.abs(z) < 3.0), np.round(z, 2)
    assert np.median(rms) < 1.2 * FLOOR_MM, rms
