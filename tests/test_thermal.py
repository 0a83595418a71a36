"""Thermal expansion of the arm (``--extras thermal``, :mod:`robcal.problems.thermal`): the
simulation's exact scaled lengths against the chain's formula, the words when a campaign cannot
see an expansion, the reference temperature, and what simulated campaigns warming from 20 to
30 deg C recover with and without an expansion (one seed, and medians over 20), and
``--explain`` on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from joint_error_cases import FLOOR_MM, run
from robcal.calibration import CalibrationOptions
from robcal.cli import app
from robcal.errors import DataError, InputError
from robcal.explain import explain, warms
from robcal.io import load_robot, read_dataset
from robcal.pipeline.options import parse_extras
from robcal.pipeline.prepare import prepare
from robcal.problems import Problem, Thermal
from robcal.problems.thermal import MIN_SPAN_C, TEMPERATURE
from robcal.simulation_request import SimulationRequest, simulate_request
from robcal.thermal_simulation import STEEL, Warming, parse_temperature

runner = CliRunner()
ER20 = load_robot("er20_c10")
#: A shop's campaign: 20 to 30 deg C along the rows.
SHOP = Warming(20.0, 30.0, STEEL)
CLEAN = Warming(20.0, 30.0, 0.0)


def _text(output: str) -> str:
    return " ".join(output.split())


# --- the drift and the simulation ----------------------------------------------------------------
def test_the_drifts_start_and_end_where_asked() -> None:
    lin = Warming(20.0, 30.0).temperatures(11)
    np.testing.assert_allclose(lin, np.linspace(20.0, 30.0, 11))
    warm = Warming(18.0, 28.0, profile="warmup").temperatures(101)
    assert warm[0] == pytest.approx(18.0) and warm[-1] == pytest.approx(28.0)
    assert np.all(np.diff(warm) > 0) and np.all(np.diff(warm, 2) < 0)  # fast first, levelling
    assert warm[33] - 18.0 > 0.6 * 10.0  # most of the rise in the first third
    assert parse_temperature("20:30", None) == Warming(20.0, 30.0, STEEL, "linear")
    assert parse_temperature("18:28:warmup", 2.3e-5) == Warming(18.0, 28.0, 2.3e-5, "warmup")
    assert parse_temperature(None, None) is None
    for bad, words in (("20", "START:END"), ("20:30:sine", "linear or warmup"),
                       ("20:300", "outside -50 to 100")):  # fmt: skip
        with pytest.raises(InputError, match=words):
            parse_temperature(bad, None)
    with pytest.raises(InputError, match="--thermal-coefficient applies with --temperature"):
        parse_temperature(None, 1e-5)
    with pytest.raises(InputError, match="0 to 1e-4 per K"):
        parse_temperature("20:30", 1.0)


def test_the_simulated_readings_are_the_chains_with_the_block_at_the_truth() -> None:
    """Two implementations: a robot per pose with its lengths scaled (the simulation) and the
    chain's ``t + (1 + s)(p - t)`` with the thermal block (what a calibration fits)."""
    warm = Warming(15.0, 45.0, 2.3e-5, "warmup")
    sim = simulate_request(ER20, SimulationRequest(poses=40, seed=3, warming=warm,
                                                   noise_mm=0.0)).data  # fmt: skip
    assert sim.temperature_c is not None
    sensor = sim.sensors[0]
    data = {TEMPERATURE: sim.temperature_c}
    problem = Problem(sim.true_robot, sensor, sim.q, sim.true, (), blocks=(Thermal(),),
                      pose_data=data)  # fmt: skip
    full = problem.x_ref.copy()
    full[problem.names.index("expansion")] = warm.coefficient
    np.testing.assert_allclose(problem.predict(full), sim.true, atol=1e-9)
    cold = problem.predict(problem.x_ref)  # the arm at 20 deg C
    assert np.abs(sim.true - cold).max() > 0.3  # mm: the expansion is visible
    hot = sim.temperature_c > 40
    assert np.abs(sim.true - cold)[hot].mean() > np.abs(sim.true - cold)[~hot].mean()


def test_simulate_writes_the_column_and_the_truth(tmp_path: Path) -> None:
    import json

    out = tmp_path / "s"
    res = runner.invoke(app, ["simulate", "--out", str(out), "--poses", "30", "--temperature",
                              "20:30", "--thermal-coefficient", "2.3e-5"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "20 to 30 deg C (linear), expansion 23 um/(m K)" in _text(res.output)
    frame = pd.read_csv(out / "data.csv")
    np.testing.assert_allclose(frame[TEMPERATURE], np.linspace(20, 30, 30), atol=1e-6)
    truth = json.loads((out / "truth.json").read_text())["thermal"]
    assert truth["expansion"] == 2.3e-5 and truth["reference_c"] == 20.0
    assert truth["record"] == "expansion" and truth["profile"] == "linear"
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path / "p"), "--instrument", "plane",
                              "--temperature", "20:30"])  # fmt: skip
    assert res.exit_code == 2 and "--temperature" in res.output


# --- words when the campaign cannot see it ------------------------------------------------------
def _campaign(tmp_path: Path, temperature: np.ndarray | None) -> Path:
    sim = simulate_request(ER20, SimulationRequest(poses=60, seed=2)).data
    frame = pd.DataFrame(np.degrees(sim.q), columns=[f"j{k}" for k in range(1, 7)])
    frame["distance"] = sim.measured
    if temperature is not None:
        frame[TEMPERATURE] = temperature
    path = tmp_path / "data.csv"
    frame.to_csv(path, index=False)
    return path


@pytest.mark.parametrize(
    ("temperature", "words"),
    [
        (None, "--extras thermal needs a temperature_c column"),
        (21.0 + 0.1 * (np.arange(60) % 5), "changes by 0.4 deg C; --extras thermal needs at "
         f"least {MIN_SPAN_C:g} deg C of change"),
    ],
)  # fmt: skip
def test_a_campaign_that_cannot_see_an_expansion_is_refused_in_one_line(
    tmp_path: Path, temperature: np.ndarray | None, words: str
) -> None:
    data = _campaign(tmp_path, temperature)
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data),
                              "--extras", "thermal", "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert len(res.output.strip().splitlines()) == 1 and words in _text(res.output), res.output
    why = warms(ER20, read_dataset(data, 6), CalibrationOptions())
    assert why is not None and ("no temperature_c column" if temperature is None
                                else "changes by 0.4 deg C") in why  # fmt: skip


@pytest.mark.parametrize(("start", "shown"), [(68.0, "78"), (293.15, "303.15")])
def test_a_temperature_column_in_deg_f_or_kelvin_is_refused(
    tmp_path: Path, start: float, shown: str
) -> None:
    data = _campaign(tmp_path, np.linspace(start, start + 10.0, 60))
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data),
                              "--extras", "thermal", "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2, res.output
    text = _text(res.output)
    assert len(res.output.strip().splitlines()) == 1, res.output
    assert f"reaches {shown}, beyond an arm's -30 to 60 deg C" in text and "deg F" in text
    assert not (tmp_path / "o").exists()
    why = warms(ER20, read_dataset(data, 6), CalibrationOptions())
    assert why is not None and "deg F" in why  # --explain does not offer thermal on it


def test_a_bad_temperature_cell_is_named_by_its_row(tmp_path: Path) -> None:
    t = np.linspace(20, 30, 60).astype(object)
    t[6] = "warm"
    data = read_dataset(_campaign(tmp_path, t), 6)
    with pytest.raises(DataError, match=r"row 8, column 'temperature_c': expected a temperature"):
        prepare(data, ER20, CalibrationOptions(extras=("thermal",)), [])


def test_the_reference_temperature_is_an_argument_of_the_extra() -> None:
    assert parse_extras("thermal:20") == ("thermal",)
    assert parse_extras("thermal:25.5,tool") == ("thermal:25.5", "tool")
    with pytest.raises(InputError, match="name thermal once"):
        parse_extras("thermal,thermal:25")
    with pytest.raises(InputError, match="reference temperature must be a number"):
        parse_extras("thermal:hot")
    from robcal.problems.chain import joint_block

    block = joint_block("thermal:25.5", ER20)
    assert isinstance(block, Thermal) and block.reference_c == 25.5
    s, ds = block.with_vector([1e-5]).stretch(3, {TEMPERATURE: np.array([25.5, 30.5, 20.5])})
    np.testing.assert_allclose(s, [0.0, 5e-5, -5e-5])
    np.testing.assert_allclose(ds[:, 0], [0.0, 5.0, -5.0])
    assert not np.any(block.stretch(3, {})[0])  # no temperatures: the arm at its reference


def test_the_calibration_names_the_reference_and_uses_the_column(tmp_path: Path) -> None:
    data = read_dataset(_campaign(tmp_path, np.linspace(20.0, 30.0, 60)), 6)
    notes: list[str] = []
    got, _, _ = prepare(data, ER20, CalibrationOptions(extras=("thermal:25",)), notes)
    np.testing.assert_allclose(got.derived[TEMPERATURE], np.linspace(20.0, 30.0, 60))
    said = [n for n in notes if "thermal expansion" in n]
    assert len(said) == 1 and "lengths reported are at 25 deg C" in said[0]
    assert "20.0 to 30.0 deg C" in said[0]


# --- simulated campaigns -------------------------------------------------------------------------
def _z(got: object, truth: float) -> float:
    value, std = got.value["expansion"], got.std["expansion"]  # type: ignore[attr-defined]
    return float((value - truth) / std)


@pytest.mark.slow
def test_thermal_expansion_is_recovered_on_a_shop_campaign(tmp_path: Path) -> None:
    got = run(tmp_path / "t", ("thermal",), poses=200, seed=1, warming=SHOP)
    assert got.truth["thermal"]["expansion"] == STEEL
    assert abs(_z(got, STEEL)) < 3, (got.value["expansion"], got.std["expansion"])
    assert got.std["expansion"] < 0.1 * STEEL  # determined to a tenth of steel's value
    assert got.validation_rms < 1.3 * FLOOR_MM, got.validation_rms
    # without the block the same campaign is well above the floor
    base = run(tmp_path / "b", (), poses=200, seed=1, warming=SHOP)
    assert base.validation_rms > 2 * FLOOR_MM, base.validation_rms


@pytest.mark.slow
def test_no_expansion_is_invented_on_a_clean_campaign_with_a_temperature(tmp_path: Path) -> None:
    got = run(tmp_path / "c", ("thermal",), poses=200, seed=1, warming=CLEAN)
    assert abs(_z(got, 0.0)) < 3, (got.value["expansion"], got.std["expansion"])
    assert got.validation_rms < 1.3 * FLOOR_MM


@pytest.mark.long
def test_thermal_over_20_seeds_recovered_and_not_invented(tmp_path: Path) -> None:
    """Medians over 20 seeds of 200-pose campaigns warming 20 -> 30 deg C: |z| of the
    coefficient with a steel arm's expansion and with none."""
    warm, clean, stds = [], [], []
    for seed in range(20):
        got = run(tmp_path / f"t{seed}", ("thermal",), poses=200, seed=seed, warming=SHOP)
        warm.append(abs(_z(got, STEEL)))
        stds.append(got.std["expansion"])
        clean.append(abs(_z(run(tmp_path / f"c{seed}", ("thermal",), poses=200, seed=seed,
                                warming=CLEAN), 0.0)))  # fmt: skip
    assert np.median(warm) < 1.5 and np.median(clean) < 1.5, (np.median(warm), np.median(clean))
    assert np.median(stds) < 0.1 * STEEL


@pytest.mark.slow
def test_thermal_expansion_is_recovered_from_tracker_positions(tmp_path: Path) -> None:
    """A tracker file (positions in a tracker frame turned and moved against the robot's base)
    of an aluminium arm warming 18 -> 28 deg C: the expansion within 3 sigma, and the block's
    column counted as used."""
    from robcal.calibration import calibrate
    from robcal.io.dataset import ColumnMap
    from robcal.rotations import rpy_matrix
    from robcal.thermal_simulation import scaled_points

    rng = np.random.default_rng(5)
    sim = simulate_request(ER20, SimulationRequest(poses=150, seed=5)).data
    warm = Warming(18.0, 28.0, 2.3e-5)
    t = warm.temperatures(150)
    points = scaled_points(sim.true_robot, sim.q, 1.0 + warm.coefficient * (t - 20.0))
    R, shift = rpy_matrix(0.1, -0.05, 2.0), np.array([2500.0, -400.0, -300.0])
    measured = points @ R.T + shift + rng.normal(0.0, 0.02, points.shape)
    frame = pd.DataFrame(np.degrees(sim.q), columns=[f"j{k}" for k in range(1, 7)])
    frame[["x", "y", "z"]] = measured
    frame[TEMPERATURE] = t
    path = tmp_path / "tracker.csv"
    frame.to_csv(path, index=False)
    columns = ColumnMap(joints=tuple(frame.columns[:6]), position=("x", "y", "z"))
    data = read_dataset(path, 6, columns)
    result = calibrate(ER20, data, CalibrationOptions(extras=("thermal",), curve=False))
    est = result.estimate
    k = est.names.index("expansion")
    assert abs(est.delta[k] - 2.3e-5) < 3 * est.std[k], (est.delta[k], est.std[k])
    assert est.std[k] < 0.1 * 2.3e-5
    assert not [w for w in result.warnings if "columns not used" in w]


def _simulate(folder: Path, coefficient: str, seed: int) -> Path:
    res = runner.invoke(app, ["simulate", "--out", str(folder), "--noise", "0.02", "--seed",
                              str(seed), "--poses", "200", "--errors", "random", "--temperature",
                              "20:30", "--thermal-coefficient", coefficient])  # fmt: skip
    assert res.exit_code == 0, res.output
    return folder / "data.csv"


@pytest.mark.slow
def test_explain_ranks_thermal_first_on_a_warming_arm(tmp_path: Path) -> None:
    got = explain(ER20, read_dataset(_simulate(tmp_path / "s", "1.2e-5", 1), 6),
                  CalibrationOptions(curve=False))  # fmt: skip
    assert got.winners and got.winners[0].name == "thermal", got.entries
    assert got.winners[0].option == "--extras thermal" and got.winners[0].n_parameters == 1
    assert got.winners[0].blocked_validation_rms < 1.3 * FLOOR_MM < got.base_rms


@pytest.mark.slow
def test_explain_finds_nothing_on_a_clean_campaign_with_a_temperature(tmp_path: Path) -> None:
    data = _simulate(tmp_path / "s", "0", 1)
    out = tmp_path / "o"
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                              str(out), "--no-curve", "--explain"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "nothing found" in _text(res.output)
    import json

    ranked = json.loads((out / "result.json").read_text())["explain"]
    thermal = next(e for e in ranked if e["name"] == "thermal")
    assert thermal["verdict"] == "no material gain", thermal  # offered, and judged
    assert all(e["verdict"] != "helps" for e in ranked), ranked


# --- campaigns: a temperature per part ----------------------------------------------------------
def _two_parts(tmp_path: Path) -> Path:
    """Two draw-wire files read by one station, measured at 20 and at 30 deg C (a steel arm),
    each part's temperature a key of the campaign file (neither file has the column)."""
    from robcal.thermal_simulation import scaled_points

    sim = simulate_request(ER20, SimulationRequest(poses=300, seed=4)).data
    rng = np.random.default_rng(4)
    for name, rows, t in (("cold", slice(0, 150), 20.0), ("warm", slice(150, 300), 30.0)):
        q = sim.q[rows]
        points = scaled_points(sim.true_robot, q, np.full(len(q), 1.0 + STEEL * (t - 20.0)))
        frame = pd.DataFrame(np.degrees(q), columns=[f"j{k}" for k in range(1, 7)])
        frame["distance"] = sim.sensors[0].predict(points) + rng.uniform(-0.02, 0.02, len(q))
        frame.to_csv(tmp_path / f"{name}.csv", index=False, float_format="%.10g")
    path = tmp_path / "campaign.yaml"
    path.write_text("parts:\n"
                    "  - {name: cold, instrument: drawwire, file: cold.csv, temperature_c: 20}\n"
                    "  - {name: warm, instrument: drawwire, file: warm.csv, temperature_c: 30}\n",
                    encoding="utf-8")  # fmt: skip
    return path


@pytest.mark.slow
def test_a_campaign_of_two_temperatures_recovers_the_expansion(tmp_path: Path) -> None:
    """Each part alone is at one temperature (no span); together they span 10 deg C."""
    from robcal.campaign import calibrate_campaign
    from robcal.pipeline.parts import load_campaign

    campaign = load_campaign(_two_parts(tmp_path))
    assert [p.temperature_c for p in campaign.parts] == [20.0, 30.0]
    res = calibrate_campaign(ER20, campaign, CalibrationOptions(extras=("thermal",), curve=False))
    got = next(p for p in res.parameters if p.name == "expansion")
    value = got.nominal + got.error
    assert abs(value - STEEL) < 3 * got.std and got.std < 0.1 * STEEL, (value, got.std)


def test_a_campaign_temperature_key_is_checked(tmp_path: Path) -> None:
    from robcal.campaign import calibrate_campaign
    from robcal.pipeline.parts import load_campaign

    path = _two_parts(tmp_path)
    path.write_text(path.read_text().replace("temperature_c: 30", "temperature_c: 20.5"))
    with pytest.raises(DataError, match=r"changes by 0\.5 deg C; --extras thermal needs"):
        calibrate_campaign(ER20, load_campaign(path), CalibrationOptions(extras=("thermal",)))
    path.write_text(path.read_text().replace("temperature_c: 20.5", "temperature_c: warm"))
    with pytest.raises(DataError, match="temperature_c must be a temperature in deg C"):
        load_campaign(path)


def test_the_handout_names_thermal_when_the_file_warms(tmp_path: Path) -> None:
    from types import SimpleNamespace

    from robcal.handout import warming_cause

    data = read_dataset(_campaign(tmp_path, np.linspace(20.0, 30.0, 60)), 6)
    plain = SimpleNamespace(dataset=data, options=CalibrationOptions())
    cause = warming_cause(plain)
    assert cause is not None and cause.kind == "thermal"
    assert "changed by 10.0 deg C" in cause.sentence and "--extras thermal" in cause.sentence
    fitted = SimpleNamespace(dataset=data, options=CalibrationOptions(extras=("thermal:25",)))
    assert warming_cause(fitted) is None  # already fitted
    flat = read_dataset(_campaign(tmp_path, np.full(60, 21.0)), 6)
    assert warming_cause(SimpleNamespace(dataset=flat, options=CalibrationOptions())) is None


@pytest.mark.slow
def test_a_ballbar_file_with_temperatures_recovers_the_expansion(tmp_path: Path) -> None:
    """Ballbar pairs (a pair file with a temperature_c column, 150 mm bar) of an aluminium arm
    warming 20 -> 30 deg C, with a draw-wire part at 20 deg C (its part key) beside it."""
    from robcal.campaign import calibrate_campaign
    from robcal.kinematics import tool_points
    from robcal.pipeline.parts import load_campaign
    from robcal.thermal_simulation import scaled_points
    from test_campaign import _bar_partners

    rng = np.random.default_rng(7)
    sim = simulate_request(ER20, SimulationRequest(poses=100, seed=7)).data
    true, n = sim.true_robot, 200
    lo, hi = ER20.q_min * 0.8, ER20.q_max * 0.8
    qa = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (n, 6))
    qb = _bar_partners(true, qa, rng)
    t = np.linspace(20.0, 30.0, n)
    f = 1.0 + 2.3e-5 * (t - 20.0)
    length = np.linalg.norm(scaled_points(true, qa, f) - scaled_points(true, qb, f), axis=1)
    assert np.abs(length - np.linalg.norm(tool_points(true, qa) - tool_points(true, qb),
                                          axis=1)).max() > 0.02  # mm: the bar sees it  # fmt: skip
    bar = pd.DataFrame({f"a_j{k + 1}": np.degrees(qa[:, k]) for k in range(6)})
    for k in range(6):
        bar[f"b_j{k + 1}"] = np.degrees(qb[:, k])
    bar["length_mm"] = length + rng.normal(0, 0.01, n)
    bar[TEMPERATURE] = t
    bar.to_csv(tmp_path / "bar.csv", index=False, float_format="%.10g")
    wire = pd.DataFrame(np.degrees(sim.q), columns=[f"j{k}" for k in range(1, 7)])
    wire["distance"] = sim.measured
    wire.to_csv(tmp_path / "wire.csv", index=False, float_format="%.10g")
    path = tmp_path / "campaign.yaml"
    path.write_text("parts:\n"
                    "  - {name: wire, instrument: drawwire, file: wire.csv, temperature_c: 20}\n"
                    "  - {name: bar, instrument: ballbar, file: bar.csv, sigma: 0.01}\n",
                    encoding="utf-8")  # fmt: skip
    res = calibrate_campaign(ER20, load_campaign(path),
                             CalibrationOptions(extras=("thermal",), curve=False))  # fmt: skip
    got = next(p for p in res.parameters if p.name == "expansion")
    value = got.nominal + got.error
    assert abs(value - 2.3e-5) < 3 * got.std and got.std < 0.3 * 2.3e-5, (value, got.std)
    assert not [w for w in res.warnings if "carry no temperature" in w]


@pytest.mark.slow
def test_a_6d_pose_file_with_temperatures_recovers_the_expansion(tmp_path: Path) -> None:
    """A tracker's 6D probe (positions and quaternions, a temperature_c column) of a steel arm
    warming 18 -> 28 deg C: the expansion moves the points, never the orientations."""
    from scipy.spatial.transform import Rotation

    from robcal.campaign import calibrate_campaign
    from robcal.kinematics import forward
    from robcal.pipeline.parts import load_campaign
    from robcal.rotations import rpy_matrix
    from robcal.thermal_simulation import scaled_points

    rng = np.random.default_rng(8)
    sim = simulate_request(ER20, SimulationRequest(poses=150, seed=8)).data
    true, q = sim.true_robot, sim.q
    t = np.linspace(18.0, 28.0, q.shape[0])
    R_inst, shift = rpy_matrix(0.05, -0.1, 1.2), np.array([1800.0, 300.0, -250.0])
    points = scaled_points(true, q, 1.0 + STEEL * (t - 20.0))
    pos = points @ R_inst.T + shift + rng.normal(0, 0.02, points.shape)
    R = R_inst @ forward(true, q)[:, :3, :3] @ rpy_matrix(0.01, -0.02, 0.0)
    noise = Rotation.from_rotvec(rng.normal(0, np.radians(0.005), (q.shape[0], 3)))
    frame = pd.DataFrame({f"j{k + 1}": np.degrees(q[:, k]) for k in range(6)})
    frame[["x_mm", "y_mm", "z_mm"]] = pos
    frame[["qx", "qy", "qz", "qw"]] = (noise * Rotation.from_matrix(R)).as_quat()
    frame[TEMPERATURE] = t
    frame.to_csv(tmp_path / "pose.csv", index=False, float_format="%.12g")
    path = tmp_path / "campaign.yaml"
    path.write_text("parts:\n  - {name: probe, instrument: tracker-pose, file: pose.csv,"
                    " orientation: quat-xyzw, sigma: {position: 0.02, orientation: 0.005}}\n",
                    encoding="utf-8")  # fmt: skip
    res = calibrate_campaign(ER20, load_campaign(path),
                             CalibrationOptions(extras=("thermal",), curve=False))  # fmt: skip
    got = next(p for p in res.parameters if p.name == "expansion")
    value = got.nominal + got.error
    assert abs(value - STEEL) < 3 * got.std and got.std < 0.15 * STEEL, (value, got.std)
