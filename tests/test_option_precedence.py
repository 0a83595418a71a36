"""An explicit option wins over the file that could set the same value.

Wherever a command-line option and a column map (or the file it describes) can both set a
value, the option given wins, the file's value holds without it, and robcal's default holds
without either: the reading sigma of ``plan --audit`` and of ``calibrate``, and every column
option of a single measurement file (joints, distance, station, units, decimal mark) over
``--config``. A campaign file states each part's columns, units and sigma itself, so the
single-file options are refused with ``--campaign`` rather than silently overridden.

Each CLI run below gets a column map whose every value is wrong for the file, and the options
that put each of them right: the run succeeds only if every option wins, and the same run
without the options fails on the map's values (so the map is read, not ignored).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.calibration import INSTRUMENT_SIGMA, CalibrationOptions, calibrate
from robcal.cli import app
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap, load_column_map, read_dataset
from robcal.planning.plan import setup_from_data
from robcal.simulation import random_errors, simulate_stations

runner = CliRunner()
NAMES = [f"a{k}" for k in range(1, 7)]
#: A column map wrong for the file in every value an option can set.
WRONG_MAP = (
    "columns: {joints: [x1, x2, x3, x4, x5, x6], distance: reading, station: wire}\n"
    "units: {joints: rad, length: m}\n"
    'decimal: ","\n'
    "sigma: 0.5\n"
)
#: The options that put every value of WRONG_MAP right.
RIGHT = ["--joints", ",".join(NAMES), "--distance", "dist", "--station", "st",
         "--joint-unit", "deg", "--length-unit", "mm", "--decimal", "."]  # fmt: skip


def _file(tmp_path: Path, n: int = 40) -> Path:
    """A draw-wire file in deg and mm with its own column names (a1..a6, dist, st)."""
    er20 = load_robot("er20_c10")
    rng = np.random.default_rng(2)
    sim = simulate_stations(er20, random_errors(er20, rng), n, rng)
    t = pd.DataFrame({name: np.degrees(sim.q[:, k]) for k, name in enumerate(NAMES)})
    t["dist"] = sim.measured
    t["st"] = "A"
    path = tmp_path / "data.csv"
    t.to_csv(path, index=False, float_format="%.12g")
    (tmp_path / "map.yaml").write_text(WRONG_MAP)
    (tmp_path / "sigma.yaml").write_text(
        f"columns: {{joints: [{', '.join(NAMES)}], distance: dist, station: st}}\nsigma: 0.5\n"
    )
    return path


def test_plan_audit_setup_sigma_option_over_column_map_over_default(tmp_path: Path) -> None:
    path = _file(tmp_path)
    robot = load_robot("er20_c10")
    cols = ColumnMap(joints=tuple(NAMES), distance="dist", station="st")
    with_map = read_dataset(path, 6, ColumnMap(**{**cols.__dict__, "sigma": 0.5}))
    plain = read_dataset(path, 6, cols)
    assert setup_from_data(robot, with_map, 0.03, ()).sigma == 0.03
    assert setup_from_data(robot, with_map, None, ()).sigma == 0.5
    assert setup_from_data(robot, plain, None, ()).sigma == INSTRUMENT_SIGMA["distance"]
    assert setup_from_data(robot, plain, 0.03, ()).sigma == 0.03
    # the anchors models state the same sigma
    assert INSTRUMENT_SIGMA["distance"] not in (0.03, 0.5)


def _plan(tmp_path: Path, out: str, *args: str) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    res = runner.invoke(app, ["plan", "--audit", str(tmp_path / "data.csv"), "--poses", "5",
                              "--candidates", "1000", "--no-curve", "--out", str(tmp_path / out),
                              *args])  # fmt: skip
    doc = json.loads((tmp_path / out / "plan.json").read_text()) if res.exit_code == 0 else {}
    return res.exit_code, res.output, doc


@pytest.mark.slow
def test_plan_audit_options_over_the_column_map(tmp_path: Path) -> None:
    _file(tmp_path)
    code, output, doc = _plan(tmp_path, "p1", "--config", str(tmp_path / "map.yaml"), *RIGHT,
                              "--sigma", "0.03")  # fmt: skip
    assert code == 0, output
    assert doc["sigma_mm"] == 0.03  # not the map's 0.5
    assert doc["audit"]["n_measured"] == 40
    # the map's sigma holds without --sigma
    code, output, doc = _plan(tmp_path, "p2", "--config", str(tmp_path / "sigma.yaml"))
    assert code == 0, output
    assert doc["sigma_mm"] == 0.5
    # and the wrong map is read: without the options it fails
    code, output, _ = _plan(tmp_path, "p3", "--config", str(tmp_path / "map.yaml"))
    assert code == 2 and "robcal: error:" in output


def _calibrate(tmp_path: Path, out: str, *args: str) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data",
                              str(tmp_path / "data.csv"), "--no-curve", "--out",
                              str(tmp_path / out), *args])  # fmt: skip
    doc = json.loads((tmp_path / out / "result.json").read_text()) if res.exit_code == 0 else {}
    return res.exit_code, res.output, doc


@pytest.mark.slow
def test_calibrate_options_over_the_column_map(tmp_path: Path) -> None:
    _file(tmp_path)
    code, output, doc = _calibrate(tmp_path, "c1", "--config", str(tmp_path / "map.yaml"),
                                   *RIGHT, "--sigma", "0.03")  # fmt: skip
    assert code == 0, output
    assert doc["adequacy"]["sigma"] == 0.03  # the option, not the map's 0.5
    assert doc["validation"]["after"]["rms"] < 0.05  # read in the right units and columns
    code, output, _ = _calibrate(tmp_path, "c3", "--config", str(tmp_path / "map.yaml"))
    assert code == 2 and "robcal: error:" in output


@pytest.mark.slow
def test_calibrate_sigma_option_over_column_map_over_default(tmp_path: Path) -> None:
    """(Through the Python API: the CLI passes --sigma as ``CalibrationOptions.sigma``, above.)"""
    path = _file(tmp_path)
    robot = load_robot("er20_c10")
    with_map = read_dataset(path, 6, load_column_map(tmp_path / "sigma.yaml"))
    plain = read_dataset(path, 6, ColumnMap(joints=tuple(NAMES), distance="dist", station="st"))
    cases = [(with_map, 0.03, 0.03), (with_map, None, 0.5),
             (plain, None, INSTRUMENT_SIGMA["distance"])]  # fmt: skip
    for data, option, stated in cases:
        res = calibrate(robot, data, CalibrationOptions(sigma=option, curve=False))
        assert res.model.sigma == stated
        assert res.trust.adequacy.sigma == stated


@pytest.mark.parametrize("option", [["--sigma", "0.03"], ["--length-unit", "m"]])
def test_a_campaign_refuses_single_file_options_rather_than_override_its_parts(
    tmp_path: Path, option: list[str]
) -> None:
    _file(tmp_path)
    (tmp_path / "c.yaml").write_text("parts:\n  - {instrument: drawwire, file: data.csv, "
                                     "sigma: 0.5}\n")  # fmt: skip
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--campaign",
                              str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o"),
                              *option])  # fmt: skip
    assert res.exit_code == 2
    assert f"{option[0]}: describe one --data file" in res.output
