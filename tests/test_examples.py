"""The files in ``examples/`` run with the commands the docs give them to."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.io import load_robot, robot_to_yaml, write_dataset
from robcal.io.dataset import read_targets
from robcal.simulation import SEED_ERRORS, NoiseModel, simulate_stations

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_programs_csv_holds_er20_joint_programs_in_degrees() -> None:
    """Joint columns j1..j6 (deg, as ``compensate --targets`` reads them), inside the limits."""
    er20 = load_robot("er20_c10")
    targets = read_targets(EXAMPLES / "programs.csv", er20.n_joints)
    assert targets.q is not None and targets.positions is None
    assert targets.q.shape[0] >= 10
    assert np.all(targets.q >= er20.q_min) and np.all(targets.q <= er20.q_max)
    assert np.all(np.abs(np.degrees(targets.q[:, 4])) >= 10)  # away from the wrist singularity


@pytest.mark.slow
def test_compensate_runs_on_the_shipped_programs(tmp_path: Path) -> None:
    """calibrate (simulated distances) then compensate examples/programs.csv: exit 0, every
    program compensated, one row each in the written CSV."""
    import pandas as pd

    er20 = load_robot("er20_c10")
    sim = simulate_stations(er20, SEED_ERRORS, 120, np.random.default_rng(5),
                            noise=NoiseModel("uniform", 0.02))  # fmt: skip
    data = write_dataset(tmp_path / "data.csv", sim.q, sim.measured)
    runner = CliRunner()
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data),
                              "--out", str(tmp_path / "cal"), "--no-curve"])  # fmt: skip
    assert res.exit_code == 0, res.output
    out = tmp_path / "compensated.csv"
    res = runner.invoke(app, ["compensate", "--model", str(tmp_path / "cal/calibrated_robot.yaml"),
                              "--targets", str(EXAMPLES / "programs.csv"),
                              "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    n = len(pd.read_csv(EXAMPLES / "programs.csv"))
    assert f"{n} joint programs: {n} compensated" in res.output
    table = pd.read_csv(out)
    assert len(table) == n and table["ok"].all()
    programs = pd.read_csv(EXAMPLES / "programs.csv")
    assert list(table["program"]) == list(programs["program"])  # the names ride along
    assert list(table.columns[:2]) == ["row", "program"]


def test_a_targets_column_named_like_an_output_is_kept_under_another_name(tmp_path: Path) -> None:
    import pandas as pd

    from robcal.compensation import compensate_joints
    from robcal.io.dataset import read_targets
    from robcal.report.compensation_report import write_compensation_csv

    er20 = load_robot("er20_c10")
    frame = pd.read_csv(EXAMPLES / "programs.csv").head(3)
    frame["reason"] = ["a", "b", "c"]
    frame.to_csv(tmp_path / "t.csv", index=False)
    wanted = read_targets(tmp_path / "t.csv", 6)
    assert set(wanted.others) == {"program", "reason"}
    assert wanted.q is not None
    result = compensate_joints(er20, er20, wanted.q)
    table = pd.read_csv(write_compensation_csv(result, tmp_path / "c.csv", wanted.rows,
                                               wanted.others))  # fmt: skip
    assert list(table["reason_target"]) == ["a", "b", "c"]
    assert list(table.columns[:3]) == ["row", "program", "reason_target"]


def test_programs_in_radians_are_named_as_such(tmp_path: Path) -> None:
    """A targets file whose every joint is within +-2 pi (radians read as degrees) gets a
    warning saying so; the shipped file in degrees does not."""
    import pandas as pd

    er20 = load_robot("er20_c10")
    model = tmp_path / "model.yaml"
    model.write_text(robot_to_yaml(replace(er20, name="er20_c10_calibrated")), encoding="utf-8")
    frame = pd.read_csv(EXAMPLES / "programs.csv").head(3)
    for k in range(1, 7):
        frame[f"j{k}"] = np.radians(frame[f"j{k}"])
    frame.to_csv(tmp_path / "rad.csv", index=False)
    runner = CliRunner()
    words = "every joint value is within +-6.3"
    for targets, warned in ((tmp_path / "rad.csv", True), (EXAMPLES / "programs.csv", False)):
        res = runner.invoke(app, ["compensate", "--model", str(model), "--targets", str(targets),
                                  "--out", str(tmp_path / f"{targets.stem}-out.csv")])  # fmt: skip
        assert (words in " ".join(res.output.split())) is warned, res.output
