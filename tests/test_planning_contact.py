"""Planning contact campaigns (touch-probe planes, ball-in-socket points): what the plan holds,
whether its prediction is honest against simulated calibrations with a known truth, the loop
``robcal plan`` -> ``robcal simulate --poses-file`` -> ``robcal calibrate``, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.contact_study import check_contact_plan
from robcal.io import load_robot
from robcal.measurements.plane import RADIUS_NAME
from robcal.planning.candidates import Constraints
from robcal.planning.plan import Plan, Rows, make_setup, plan_campaign
from robcal.problems import ContactProblem
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, NoiseModel

runner = CliRunner()
NOISE = NoiseModel("uniform", 0.02)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot("er20_c10")


def _limits(robot: Robot) -> Constraints:
    return Constraints(joint_box=np.stack([robot.q_min, robot.q_max], axis=1))


def _plan(robot: Robot, instrument: str, n: int, seed: int, pool: int = 800) -> Plan:
    setup = make_setup(robot, instrument, sigma=NOISE.std)
    return plan_campaign(robot, setup, n, _limits(robot), np.random.default_rng(seed),
                         n_candidates=pool, curve=None)  # fmt: skip


@pytest.mark.slow
def test_a_plane_plan_touches_every_plane_with_the_calibrations_rows(robot: Robot) -> None:
    """Every candidate touches its plane; the plan's rows are the ContactProblem's; the probe
    radius is never a candidate and the longest link is held, in the calibration's words."""
    p = _plan(robot, "plane", 25, 0)
    model = p.setup.model()
    assert p.pool.label is not None and p.q.shape == (25, 6)
    assert p.setup.labels == ("table", "wall", "side")
    assert np.all(np.bincount(p.station, minlength=3) >= 3)
    touch = ContactProblem(robot, model, p.q, p.station, ("alpha[0]",))
    np.testing.assert_allclose(touch.predict(touch.full()), 0.0, atol=1e-5)  # they touch
    assert {f"plane[{k}].offset" for k in p.setup.labels} <= set(p.free)
    assert RADIUS_NAME not in p.free and "a[2]" not in p.free
    assert any(w.startswith("a[2] is held at its drawing") for w in p.warnings)
    rows = Rows(robot, p.setup, p.free)
    problem = ContactProblem(robot, model, p.q, p.station, p.free)
    J = problem.raw_residuals(problem.full(), True)[1]
    assert J is not None
    np.testing.assert_allclose(rows.readings(p.q, p.station)[:, 0, :],
                               J[:, problem.free_index] * rows.scale, atol=1e-9)  # fmt: skip
    assert p.planned.validation_rms < p.random.validation_rms
    assert p.planned.criteria["D"] > p.random.criteria["D"]


@pytest.mark.slow
@pytest.mark.parametrize(("instrument", "n"), [("fixed-point", 25), ("plane", 50)])
def test_a_contact_plan_predicts_its_simulated_accuracy(
    robot: Robot, instrument: str, n: int
) -> None:
    """The planned design's predicted validation RMS against maximum a posteriori fits of its
    contacts made by the true robot (Table 2 errors, +-0.02 mm), validated at fresh contacts:
    within 30% of the RMS over 6 noise draws, as the draw-wire plan's test asks. (Planes at 25
    touches, fewer readings than unknowns, are predicted 1.5 to 1.8x too pessimistic: see
    benchmarks/bench_plan_contact.py.)"""
    p = _plan(robot, instrument, n, 1)
    cons = _limits(robot)
    squares, before = [], []
    for s in range(6):
        check = check_contact_plan(robot, dict(SEED_ERRORS), instrument, p.setup.fixture, p.q,
                                   p.station, p.free, cons, np.random.default_rng(100 + s),
                                   NOISE, n_validation=300)  # fmt: skip
        squares.append(check.validation_rms**2)
        before.append(check.before_rms)
    simulated = float(np.sqrt(np.mean(squares)))
    assert simulated < 0.1 * min(before)  # the fits worked: the comparison is meaningful
    assert simulated == pytest.approx(p.planned.validation_rms, rel=0.3)


def _one_line_exit_2(tmp_path: Path, *args: str) -> str:
    res = runner.invoke(app, ["plan", "--no-curve", "--out", str(tmp_path / "p"), *args])
    assert res.exit_code == 2, res.output
    text = res.output.strip()
    assert len(text.splitlines()) == 1 and text.startswith("robcal: error: "), text
    assert not (tmp_path / "p").exists()
    return text


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--instrument", "plane", "--planes", "1"], "the one plane sees the probe only along"),
        (["--instrument", "plane", "--poses", "8"], "each plane has 3 unknowns"),
        (["--instrument", "socket", "--points", "2", "--poses", "5"], "at least 6 poses"),
        (["--instrument", "fixed-point", "--points", "4"], "--points takes 1 to 3"),
        (["--instrument", "fixed-point", "--probe-radius", "3"], "--probe-radius applies to"),
        (["--instrument", "drawwire", "--planes", "3"], "--planes applies to --instrument plane"),
        (
            ["--instrument", "plane", "--anchor", "1000,0,1000"],
            "--anchor: not for --instrument plane",
        ),
    ],
)
def test_bad_contact_plans_are_one_line(tmp_path: Path, args: list[str], words: str) -> None:
    assert words in _one_line_exit_2(tmp_path, *args)


@pytest.mark.slow
@pytest.mark.parametrize(("instrument", "count", "told"),
                         [("plane", "--planes", ["--probe-radius", "3"]),
                          ("fixed-point", "--points", ["--distances", "A-B:300"])])  # fmt: skip
def test_plan_simulate_calibrate_loop(
    tmp_path: Path, instrument: str, count: str, told: list[str]
) -> None:
    """The plan's poses.csv carries its labels; simulate makes those contacts on the planes or
    sockets of plan.json; calibrate reads the file as it is and validates at the noise floor."""
    plan_dir, sim_dir = tmp_path / "plan", tmp_path / "sim"
    res = runner.invoke(app, ["plan", "--instrument", instrument, count, "2", "--poses", "40",
                              "--candidates", "400", "--no-curve", "--out",
                              str(plan_dir)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "predicted validation RMS: of a" in " ".join(res.output.split())
    doc = json.loads((plan_dir / "plan.json").read_text())
    assert doc["instrument"] == instrument and "fixture" in doc
    label = "plane" if instrument == "plane" else "point"
    planned = pd.read_csv(plan_dir / "poses.csv")
    res = runner.invoke(app, ["simulate", "--instrument", instrument, "--errors", "paper",
                              "--poses-file", str(plan_dir / "poses.csv"), "--out",
                              str(sim_dir)])  # fmt: skip
    assert res.exit_code == 0, res.output
    data = pd.read_csv(sim_dir / "data.csv")
    assert data[label].tolist() == planned[label].tolist()
    joints = [f"j{i}" for i in range(1, 7)]
    moved = np.abs(data[joints].to_numpy() - planned[joints].to_numpy())
    assert 0 < moved.max() < 2.0  # the true robot's contact is near the planned pose (deg)
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--instrument", instrument,
                              *told, "--data", str(sim_dir / "data.csv"), "--kfold", "5",
                              "--no-curve", "--out", str(tmp_path / "cal")])  # fmt: skip
    assert res.exit_code == 0, res.output


def test_simulating_a_contact_poses_file_needs_its_plan(tmp_path: Path) -> None:
    """A poses file of contacts is simulated on the planes or sockets of the plan.json beside
    it: none, another instrument's, or a label the plan does not state is one line, exit 2."""
    (tmp_path / "poses.csv").write_text("j1,j2,j3,j4,j5,j6,plane\n" + "0,10,20,0,30,0,table\n" * 3)
    args = ["simulate", "--instrument", "plane", "--poses-file", str(tmp_path / "poses.csv")]

    def one_line(*more: str) -> str:
        res = runner.invoke(app, [*args, "--out", str(tmp_path / "sim"), *more])
        assert res.exit_code == 2, res.output
        assert len(res.output.strip().splitlines()) == 1, res.output
        return res.output

    assert "no plan.json beside it to state the planes" in one_line()
    (tmp_path / "plan.json").write_text(json.dumps({"instrument": "drawwire"}))
    assert "plans --instrument 'drawwire', not 'plane'" in one_line()
    fixture = {"planes": {"wall": {"point_mm": [1100, 300, 1400], "normal": [-1, 0, 0],
                                   "half_size_mm": 250}}, "probe_radius_mm": 3.0}  # fmt: skip
    (tmp_path / "plan.json").write_text(json.dumps({"instrument": "plane", "fixture": fixture}))
    assert "labels ['table'] name no plane or point" in one_line()
    assert "--poses-file's plan.json states the planes; drop --planes" in one_line("--planes", "2")
