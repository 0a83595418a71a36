"""robcal calibrate end to end on simulated files whose truth is known."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import plotly.offline
import pytest
from typer.testing import CliRunner

from robcal.calibration import CalibrationOptions, calibrate
from robcal.cli import app
from robcal.io import load_robot, read_dataset, write_dataset
from robcal.kinematics import tool_points
from robcal.robot import Robot
from robcal.simulation import random_errors, simulate_stations

runner = CliRunner()


def _files(tmp_path: Path, er20: Robot, n: int = 150, stations: int = 1, offset: float = 0.0,
           seed: int = 1):  # type: ignore[no-untyped-def]  # fmt: skip
    rng = np.random.default_rng(seed)
    sim = simulate_stations(er20, random_errors(er20, rng), n, rng, n_stations=stations,
                            offsets=(offset,) * stations)  # fmt: skip
    labels = [sim.labels[k] for k in sim.station] if stations > 1 else None
    return sim, write_dataset(tmp_path / "data.csv", sim.q, sim.measured, labels)


def test_calibration_reaches_the_noise_floor(tmp_path: Path, er20: Robot) -> None:
    sim, path = _files(tmp_path, er20)
    res = calibrate(er20, read_dataset(path, 6))
    v = res.validation
    assert v.rows.size == 30 and res.calibration_rows.size == 120
    assert set(v.rows).isdisjoint(res.calibration_rows)  # validated on poses it never saw
    assert v.stats_after.rms < 0.02 < 0.2 < v.stats_before.rms
    assert v.reduction > 0.9
    # The calibrated robot predicts the TRUE robot's tool-point distances between poses.
    q = np.random.default_rng(9).uniform(er20.q_min * 0.8, er20.q_max * 0.8, (200, 6))
    pair = lambda r: np.linalg.norm(np.diff(tool_points(r, q), axis=0), axis=1)  # noqa: E731
    assert np.sqrt(np.mean((pair(res.calibrated) - pair(sim.true_robot)) ** 2)) < 0.03


@pytest.mark.slow
def test_two_stations_with_offsets(tmp_path: Path, er20: Robot) -> None:
    _, path = _files(tmp_path, er20, n=200, stations=2, offset=-123.0)
    data = read_dataset(path, 6)
    assert data.station_labels == ("A", "B")
    res = calibrate(er20, data, CalibrationOptions(extras=("offset",)))
    assert "anchor[B].z" in res.report.chosen
    assert res.validation.stats_after.rms < 0.02
    # Without the offsets the fit cannot explain the readings as well.
    worse = calibrate(er20, data, CalibrationOptions())
    assert worse.validation.stats_after.rms > 2 * res.validation.stats_after.rms


@pytest.mark.slow
def test_outliers_are_listed_and_dropped_only_on_request(tmp_path: Path, er20: Robot) -> None:
    sim, _ = _files(tmp_path, er20)
    measured = sim.measured.copy()
    measured[[10, 40, 77]] += [1.0, -0.8, 1.5]
    path = write_dataset(tmp_path / "dirty.csv", sim.q, measured)
    data = read_dataset(path, 6)
    res = calibrate(er20, data, CalibrationOptions(holdout=0.1, seed=3))
    flagged = {s.row for s in res.outliers}
    in_fit = {int(r) for r in res.calibration_rows} & {12, 42, 79}  # file rows = index + 2
    assert in_fit <= flagged and len(flagged) <= len(in_fit) + 2
    assert res.dropped_rows == [] and any("suspected outlier" in w for w in res.warnings)
    clean = calibrate(er20, data, CalibrationOptions(holdout=0.1, seed=3, drop_outliers=True))
    assert set(clean.dropped_rows) >= in_fit
    assert clean.estimate.rms_residual < 0.5 * res.estimate.rms_residual


@pytest.mark.slow
def test_tcp_columns_check_the_nominal_model(tmp_path: Path, er20: Robot) -> None:
    sim, _ = _files(tmp_path, er20)
    tcp = tool_points(er20, sim.q)
    tcp[5] += [0.0, 4.0, 0.0]  # the controller disagrees with the model at row 7
    extra = {"tcp_x": tcp[:, 0], "tcp_y": tcp[:, 1], "tcp_z": tcp[:, 2]}
    path = write_dataset(tmp_path / "tcp.csv", sim.q, sim.measured, extra=extra)
    from robcal.io import ColumnMap

    data = read_dataset(path, 6, ColumnMap(tcp=("tcp_x", "tcp_y", "tcp_z")))
    res = calibrate(er20, data)
    assert [s.row for s in res.tcp_flags] == [7]
    assert "4.000 mm" in res.tcp_flags[0].reason


@pytest.mark.slow
def test_kfold(tmp_path: Path, er20: Robot) -> None:
    _, path = _files(tmp_path, er20)
    res = calibrate(er20, read_dataset(path, 6), CalibrationOptions(kfold=5))
    assert res.validation.rows.size == 150  # every pose validated once
    assert sorted(res.validation.rows) == list(range(2, 152))
    assert res.validation.stats_after.rms < 0.02


@pytest.mark.slow
def test_cli_writes_every_output(tmp_path: Path, er20: Robot) -> None:
    _, path = _files(tmp_path, er20)
    out = tmp_path / "out"
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(path),
                              "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "against" in res.stdout and "for the nominal robot with the tool point" in res.stdout
    calibrated = load_robot(out / "calibrated_robot.yaml")
    assert calibrated.name == "er20_c10_calibrated" and calibrated.n_joints == 6
    doc = json.loads((out / "result.json").read_text())
    assert doc["identifiability"]["rank"] == 19
    assert doc["validation"]["after"]["rms"] < doc["validation"]["before"]["rms"]
    html = (out / "report.html").read_text().replace(plotly.offline.get_plotlyjs(), "")
    assert html.count("data:image/png;base64,") == 6 and "RMS" in html  # plotly.js aside
    for key in ("tolerances", "prior", "determined", "implausible", "baselines", "split",
                "adequacy", "predicted_std_mm"):  # fmt: skip
        assert key in doc, key
    for name in ("validation_histograms.png", "error_per_pose.png", "singular_values.png",
                 "residual_structure.png", "predicted_error.png",
                 "calibrated_robot.urdf"):  # fmt: skip
        assert (out / name).stat().st_size > 1000


def test_simulate_command(tmp_path: Path) -> None:
    res = runner.invoke(app, ["simulate", "--robot", "puma560", "--poses", "50", "--stations",
                              "2", "--format", "xlsx", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    data = read_dataset(tmp_path / "data.xlsx", 6)
    assert data.n_poses == 50 and data.station_labels == ("A", "B")
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert set(truth["stations"]) == {"A", "B"}
    assert load_robot(tmp_path / "true_robot.yaml").n_joints == 6


@pytest.mark.parametrize("bad", [["--method", "magic"], ["--holdout", "1.5"], ["--extras", "x"]])
def test_bad_options_exit_2(bad: list[str], tmp_path: Path, er20: Robot) -> None:
    _, path = _files(tmp_path, er20, n=60)
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(path), *bad])
    assert res.exit_code == 2 and res.output.startswith("robcal: error:")


@pytest.mark.slow
def test_beta_extra_adds_the_parallel_axes(tmp_path: Path, er20: Robot) -> None:
    _, path = _files(tmp_path, er20)
    res = calibrate(er20, read_dataset(path, 6), CalibrationOptions(extras=("beta",)))
    assert "beta[2]" in res.report.candidates  # axes 2 and 3 of the ER20-C10 are parallel
    assert res.validation.stats_after.rms < 0.02


@pytest.mark.slow
def test_too_small_a_move_cites_the_paper(tmp_path: Path, er20: Robot) -> None:
    sim, _ = _files(tmp_path, er20, n=60)
    q = sim.q.copy()
    q[5] = q[4]  # the same pose twice (a second reading of it): the tool does not move
    measured = sim.measured + np.arange(60) * 1e-3
    measured[5] = measured[4] + 0.002
    path = write_dataset(tmp_path / "still.csv", q, measured)
    args = ["calibrate", "--robot", "er20_c10", "--data", str(path), "--out"]
    res = runner.invoke(app, [*args, str(tmp_path / "out")])
    assert res.exit_code == 0, res.output  # a warning with the count, not a refusal
    text = " ".join(res.output.split())
    assert "1 pose(s) lie closer than 10 mm" in text
    assert "the paper asks for more than 10 mm" in text and "seed" not in text
    res = runner.invoke(app, [*args, str(tmp_path / "out2"), "--min-move", "10"])
    assert res.exit_code == 0, res.output
    assert "left out (--min-move): rows 7" in " ".join(res.output.split())
    doc = json.loads((tmp_path / "out2" / "result.json").read_text())
    assert doc["dropped_rows"] == [7] and doc["n_poses"] == 60


def test_parse_extras() -> None:
    from robcal.calibration import EXTRAS, parse_extras
    from robcal.errors import InputError

    assert parse_extras("") == ()
    assert parse_extras(" beta, tool,beta ,") == ("beta", "tool")
    assert set(EXTRAS) == {"tool", "offset", "scale", "sensor-poly", "pulley", "beta"}
    with pytest.raises(InputError, match=r"unknown 'scales' \(did you mean 'scale'\?\); "
                                         "expected tool, offset, scale, sensor"):  # fmt: skip
        parse_extras("offset,scales")


def test_stated_tolerances_reach_the_fit_and_its_rows(tmp_path: Path, er20: Robot) -> None:
    """``--tolerance`` is applied when the problem is built: the rows carry it, and a tight
    tolerance holds its parameter near nominal where the default lets the data move it."""
    _, path = _files(tmp_path, er20)
    data = read_dataset(path, 6)
    free = calibrate(er20, data)
    tight = calibrate(er20, data, CalibrationOptions(tolerance="a[2]=0.0001"))
    row = {p.name: p for p in tight.parameters}["a[2]"]
    before = {p.name: p for p in free.parameters}["a[2]"]
    assert row.tolerance == pytest.approx(1e-4) and before.tolerance != pytest.approx(1e-4)
    assert abs(row.error) < 3e-4 < abs(before.error)
