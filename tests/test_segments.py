"""Runs of a campaign (``--segments``): the change-point detection on its own, the rows it
reads and refuses, and calibrations with known truth: a draw-wire campaign re-zeroed twice, a
tracker moved once, clean campaigns that must show no step."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.calibration import CalibrationOptions, calibrate
from robcal.cli import app
from robcal.errors import InputError
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap, Dataset, read_dataset
from robcal.kinematics import tool_points
from robcal.measurements.position import Position
from robcal.report.simulation_files import write_simulation
from robcal.segments import (
    assign,
    change_points,
    check_starts,
    noise_scale,
    parse_segments,
    penalty,
    steps_sentence,
    with_segments,
)
from robcal.simulation import SEED_ERRORS, sample_configurations
from robcal.simulation_request import SimulationRequest, simulate_request

#: The done-when campaign: re-zeroed before data rows 70 and 140, i.e. from file rows 71, 141.
REZERO = ((71, 2.0), (141, -1.5))
#: The validation RMS the runs must reach (mm): the noise floor is about 0.0115 (uniform noise
#: of half-width 0.02 mm).
FLOOR_LIMIT = 0.016


# --- detection -------------------------------------------------------------------------------
def test_two_steps_are_found_where_they_are() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(0.0, 0.0115, 200)
    x[70:] += 2.0
    x[140:] -= 1.5
    assert change_points(x) == [70, 140]
    small = rng.normal(0.0, 0.0115, 200)
    small[70:] += 0.06  # five noise sigmas
    assert change_points(small) == [70]


def test_noise_alone_finds_no_step() -> None:
    """The penalty's false-step rate on series of noise (Gaussian, uniform, a tracker's three
    components): none in 500 series each, where BIC's 2 ln n would find some."""
    rng = np.random.default_rng(1)
    found = 0
    for _ in range(500):
        found += len(change_points(rng.normal(size=200))) > 0
        found += len(change_points(rng.uniform(-1.0, 1.0, 200))) > 0
        found += len(change_points(rng.normal(size=(200, 3)))) > 0
    assert found == 0
    assert penalty(200, 1) == pytest.approx(3 * np.log(200))
    assert penalty(200, 3) == pytest.approx(5 * np.log(200))


def test_a_smooth_drift_is_not_a_staircase_but_a_step_on_it_is() -> None:
    rng = np.random.default_rng(2)
    u = np.linspace(0.0, 1.0, 500)
    drift = np.sin(6.0 * u) + rng.normal(0.0, 0.01, 500)
    assert change_points(drift) == []
    stepped = drift.copy()
    stepped[200:] += 0.5
    assert change_points(stepped) == [200]


def test_one_wild_reading_makes_no_run_of_its_own() -> None:
    x = np.random.default_rng(3).normal(size=200)
    x[100] += 50.0
    assert change_points(x) == []


def test_noise_scale_is_the_noise_whatever_the_steps() -> None:
    rng = np.random.default_rng(4)
    x = rng.normal(0.0, 0.5, (4000, 2))
    x[1000:] += 30.0
    assert noise_scale(x) == pytest.approx([0.5, 0.5], rel=0.06)


def test_a_tracker_step_in_three_components() -> None:
    rng = np.random.default_rng(5)
    x = rng.normal(0.0, 0.02, (150, 3))
    x[90:] += [0.3, -0.2, 0.1]
    assert change_points(x) == [90]


# --- rows ------------------------------------------------------------------------------------
def _rows_data(n: int = 60, time_s: np.ndarray | None = None) -> Dataset:
    others = {} if time_s is None else {"time_s": np.array([f"{t:g}" for t in time_s])}
    return Dataset("f.csv", np.zeros((n, 6)), np.zeros(n), np.zeros(n, dtype=np.intp), ("",),
                   np.arange(2, n + 2), ColumnMap(), others=others)  # fmt: skip


def test_rows_are_read_and_bad_ones_refused_in_one_line() -> None:
    assert parse_segments("auto") == "auto" and parse_segments(" ") == ""
    assert parse_segments("71, 141") == (71, 141)
    for text, says in (("abc", "'abc' is not a row number"), ("71,x", "'x' is not a row"),
                       ("1.5", "'1.5' is not a row"), ("141,71", "do not increase"),
                       ("71,71", "do not increase")):  # fmt: skip
        with pytest.raises(InputError, match=says) as err:
            parse_segments(text)
        assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="--segments"):
        CalibrationOptions(segments="seventy")
    data = _rows_data()
    check_starts(data, (20, 40))
    for starts, says in (((70,), "row 70 is outside the data \\(rows 2..61\\)"),
                         ((2,), "row 2 is outside"), ((20, 25), "the run from row 20 has 5"),
                         ((57,), "the run from row 57 has 5")):  # fmt: skip
        with pytest.raises(InputError, match=says):
            check_starts(data, starts)


def test_runs_follow_time_when_the_file_has_it() -> None:
    rows = _rows_data(6)
    assert assign(rows, (4, 6)).tolist() == [0, 0, 1, 1, 2, 2]
    # rows taken in reverse time order: the run from row 4 is every reading taken at or after it
    timed = _rows_data(6, time_s=np.array([5.0, 4.0, 3.0, 2.0, 1.0, 0.0]))
    assert assign(timed, (4,)).tolist() == [1, 1, 1, 0, 0, 0]
    seg = with_segments(rows, (4,))
    picked = seg.select(np.array([0, 5])).segment
    assert seg.segment_labels == ("", "4") and picked is not None and picked.tolist() == [0, 1]


# --- calibrations with known truth ----------------------------------------------------------
def _campaign(tmp: Path, seed: int, stations: int = 1, rezero: tuple = REZERO) -> Dataset:
    request = SimulationRequest(poses=200, stations=stations, errors="paper", seed=seed,
                                rezero=rezero)  # fmt: skip
    sim = simulate_request(load_robot("er20_c10"), request)
    path, _, truth = write_simulation(sim.data, sim.errors, tmp / f"s{seed}", "csv", seed, 0.02)
    if rezero:
        assert json.loads(truth.read_text())["rezero"] == [{"row": r, "mm": v} for r, v in rezero]
    return read_dataset(path, 6, ColumnMap())


@pytest.mark.slow
@pytest.mark.parametrize("stations", [1, 2])
def test_a_campaign_re_zeroed_twice_is_fitted_run_by_run(tmp_path: Path, stations: int) -> None:
    data = _campaign(tmp_path, 11, stations)
    er20 = load_robot("er20_c10")
    plain = calibrate(er20, data, CalibrationOptions(curve=False))
    assert plain.validation.stats_after.rms > 0.3  # the steps spoil the fit ...
    runs = plain.segments
    assert runs is not None and not runs.applied  # ... and the diagnosis names them
    assert len(runs.rows) == 2
    assert all(abs(r - t) <= 3 for r, (t, _) in zip(runs.rows, REZERO, strict=True))
    sentence = steps_sentence(runs)
    assert sentence is not None and any(c.sentence == sentence for c in plain.handout.causes)
    assert "--segments auto fits each run on its own" in sentence

    auto = calibrate(er20, data, CalibrationOptions(curve=False, segments="auto"))
    assert auto.segments is not None and auto.segments.applied
    assert all(abs(r - t) <= 3 for r, (t, _) in zip(auto.segments.rows, REZERO, strict=True))
    assert auto.segments.steps_mm == pytest.approx([2.0, -1.5], abs=0.02)
    assert auto.validation.stats_after.rms <= FLOOR_LIMIT
    assert not any(c.kind == "segments" for c in auto.handout.causes)

    given = calibrate(er20, data, CalibrationOptions(curve=False, segments="71,141"))
    assert given.segments.method == "rows" and given.segments.rows == (71, 141)
    assert given.validation.stats_after.rms <= FLOOR_LIMIT


@pytest.mark.slow
def test_clean_campaigns_show_no_step_on_20_seeds(tmp_path: Path) -> None:
    """No run found, and --segments auto adds none, on 20 clean campaigns."""
    er20 = load_robot("er20_c10")
    found = []
    for seed in range(20):
        data = _campaign(tmp_path, 100 + seed, stations=1 + seed % 2, rezero=())
        res = calibrate(er20, data, CalibrationOptions(curve=False, segments="auto"))
        found.append(res.segments.rows)
        assert not res.segments.applied and res.validation.stats_after.rms <= FLOOR_LIMIT
    assert found == [()] * 20


def _tracker_file(tmp: Path, seed: int, move_at: int | None) -> Dataset:
    """Positions of the true robot (the paper's errors) in a tracker's frame (noise 0.02 mm),
    the tracker moved by about a millimetre and 0.3 mrad from file row ``move_at`` on."""
    er20 = load_robot("er20_c10")
    rng = np.random.default_rng(seed)
    q = sample_configurations(rng, np.stack([er20.q_min, er20.q_max], axis=1) * 0.9, 200)
    points = tool_points(er20.with_errors(dict(SEED_ERRORS)), q)
    xyz = Position((300.0, -200.0, 100.0, 0.1, -0.05, 0.3)).predict(points).reshape(-1, 3)
    if move_at is not None:
        moved = Position((301.0, -199.5, 100.4, 0.1003, -0.0502, 0.3002))
        xyz[move_at - 2 :] = moved.predict(points[move_at - 2 :]).reshape(-1, 3)
    xyz += rng.normal(0.0, 0.02, xyz.shape)
    path = tmp / f"tracker{seed}.csv"
    cells = np.column_stack([np.degrees(q), xyz])
    np.savetxt(path, cells, delimiter=",", header="j1,j2,j3,j4,j5,j6,x,y,z", comments="")
    return read_dataset(path, 6, ColumnMap(position=("x", "y", "z")))


@pytest.mark.slow
def test_a_moved_tracker_gets_a_pose_per_run(tmp_path: Path) -> None:
    er20 = load_robot("er20_c10")
    clean = calibrate(er20, _tracker_file(tmp_path, 7, None), CalibrationOptions(curve=False))
    assert clean.segments.rows == ()
    data = _tracker_file(tmp_path, 7, 121)
    plain = calibrate(er20, data, CalibrationOptions(curve=False))
    assert plain.segments.rows and abs(plain.segments.rows[0] - 121) <= 3
    assert "if the tracker was re-zeroed or moved" in (steps_sentence(plain.segments) or "")
    auto = calibrate(er20, data, CalibrationOptions(curve=False, segments="auto"))
    assert len(auto.segments.rows) == 1 and abs(auto.segments.rows[0] - 121) <= 3
    names = [p.name for p in auto.parameters]
    assert f"inst[{auto.segments.rows[0]}].x" in names
    floor = clean.validation.stats_after.rms
    assert auto.validation.stats_after.rms <= 1.2 * floor < plain.validation.stats_after.rms


# --- the command line ------------------------------------------------------------------------
@pytest.mark.slow
def test_simulate_rezero_then_calibrate_segments_auto(tmp_path: Path) -> None:
    runner = CliRunner()
    sim = tmp_path / "sim"
    r = runner.invoke(app, ["simulate", "--poses", "200", "--errors", "paper", "--seed", "2",
                            "--rezero", "71:2.0,141:-1.5", "--out", str(sim)])  # fmt: skip
    assert r.exit_code == 0, r.output
    truth = json.loads((sim / "truth.json").read_text())
    assert truth["rezero"] == [{"row": 71, "mm": 2.0}, {"row": 141, "mm": -1.5}]
    out = tmp_path / "cal"
    r = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(sim / "data.csv"),
                            "--out", str(out), "--segments", "auto", "--no-curve"])  # fmt: skip
    assert r.exit_code == 0, r.output
    seg = json.loads((out / "result.json").read_text())["segments"]
    assert seg["applied"] and seg["method"] == "auto"
    assert [abs(a - b) <= 3 for a, b in zip(seg["rows"], [71, 141], strict=True)] == [True] * 2
    assert seg["steps_mm"] == pytest.approx([2.0, -1.5], abs=0.02)
    assert "a new run starts at row" in " ".join(r.output.split())
    for bad, says in (("500", "row 500 is outside the data"), ("seventy", "is not a row number"),
                      ("71,75", "the run from row 71 has 4 pose")):  # fmt: skip
        r = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data",
                                str(sim / "data.csv"), "--out", str(tmp_path / "bad"),
                                "--segments", bad, "--no-curve"])  # fmt: skip
        assert r.exit_code == 2, r.output
        assert says in " ".join(r.output.split())
    for bad in ("71:x", "1:2.0", "500:1"):
        r = runner.invoke(app, ["simulate", "--rezero", bad, "--out", str(tmp_path / "s2")])
        assert r.exit_code == 2 and "--rezero" in r.output


@pytest.mark.slow
def test_a_thermal_drift_is_no_step_but_a_re_zeroing_on_it_is(tmp_path: Path) -> None:
    """A slow warming (20 to 30 deg C along the rows) calibrated without --extras thermal
    leaves a ramp in the residual, scattered by each pose's own sensitivity to it: no step is
    named (the step must beat a quadratic trend over every row too); a re-zeroing on top of
    the same drift is still found where it is, and with the drift fitted the runs reach the
    noise floor."""
    runner, er20 = CliRunner(), load_robot("er20_c10")
    found = {}
    for name, extra in (("drift", []), ("both", ["--rezero", "101:0.3"])):
        r = runner.invoke(app, ["simulate", "--poses", "200", "--seed", "1", "--temperature",
                                "20:30", *extra, "--out", str(tmp_path / name)])  # fmt: skip
        assert r.exit_code == 0, r.output
        data = read_dataset(tmp_path / name / "data.csv", 6, ColumnMap())
        res = calibrate(er20, data, CalibrationOptions(curve=False))
        found[name] = res.segments.rows
        if name == "drift":
            assert not any(c.kind == "segments" for c in res.handout.causes)
            assert any(c.kind == "thermal" for c in res.handout.causes)
    assert found["drift"] == ()
    assert len(found["both"]) == 1 and abs(found["both"][0] - 101) <= 3, found
    fitted = calibrate(er20, data, CalibrationOptions(curve=False, segments="auto",
                                                       extras=("thermal",)))  # fmt: skip
    assert fitted.segments.applied and fitted.segments.steps_mm == pytest.approx([0.3], abs=0.02)
    assert fitted.validation.stats_after.rms <= FLOOR_LIMIT
