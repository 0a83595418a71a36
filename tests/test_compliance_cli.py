"""Compliance end to end from the command line: simulate a compliant robot under a payload,
calibrate it with and without ``--extras compliance``, read a payload column, and the words for
compliance that the data cannot see."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app

RUN = CliRunner()
TRUE_C = {2: 2e-6, 3: 4e-6}
DEG_PER_KNM = 180.0 / np.pi * 1000.0  # rad/(N m) -> deg/(kN m), robcal's display unit


def _simulate(tmp: Path, *extra: str, poses: int = 150) -> Path:
    out = tmp / "sim"
    res = RUN.invoke(app, ["simulate", "--errors", "paper", "--poses", str(poses),
                           "--compliance", "2:2e-6,3:4e-6", "--out", str(out), *extra])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out


def _calibrate(tmp: Path, data: Path, name: str, *extra: str) -> dict:  # type: ignore[type-arg]
    out = tmp / name
    res = RUN.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                           str(out), "--kfold", "5", "--no-curve", "--force", *extra])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    return json.loads((out / "result.json").read_text())


def _c(doc: dict, j: int) -> tuple[float, float]:  # type: ignore[type-arg]
    row = next(p for p in doc["parameters"] if p["name"] == f"c[{j}]")
    return row["error"] / DEG_PER_KNM, row["std"] / DEG_PER_KNM


def test_simulate_writes_the_load_and_the_truth(tmp_path: Path) -> None:
    sim = _simulate(tmp_path, "--payload", "20,0,0,100", "--second-payload", "5", poses=20)
    table = pd.read_csv(sim / "data.csv")
    np.testing.assert_array_equal(table["payload_kg"].to_numpy()[:4], [20.0, 5.0, 20.0, 5.0])
    truth = json.loads((sim / "truth.json").read_text())
    np.testing.assert_allclose(truth["compliance_rad_per_Nm"], [0, 2e-6, 4e-6, 0, 0, 0])


@pytest.mark.slow
def test_compliance_is_recovered_and_the_plain_fit_is_left_above_the_noise(
    tmp_path: Path,
) -> None:
    data = _simulate(tmp_path, "--payload", "20,0,0,100") / "data.csv"
    plain = _calibrate(tmp_path, data, "plain")
    comp = _calibrate(tmp_path, data, "comp", "--extras", "compliance", "--payload", "20,0,0,100")
    floor = 0.02 / np.sqrt(3)
    assert plain["validation"]["after"]["rms"] > 3 * floor
    assert comp["validation"]["after"]["rms"] < 1.3 * floor
    for j, truth in TRUE_C.items():
        est, std = _c(comp, j)
        assert abs(est - truth) <= 3 * std, (j, est, std)
    assert "payload_kg" not in " ".join(comp.get("warnings", []))  # the column was used


@pytest.mark.slow
def test_two_payloads_from_the_payload_column(tmp_path: Path) -> None:
    data = _simulate(tmp_path, "--payload", "20,0,0,100", "--second-payload", "0") / "data.csv"
    comp = _calibrate(tmp_path, data, "comp", "--extras", "compliance", "--payload", "20,0,0,100")
    for j, truth in TRUE_C.items():
        est, std = _c(comp, j)
        assert abs(est - truth) <= 3 * std, (j, est, std)
    # without the column, every pose would be taken at 20 kg: the fit must then be worse
    table = pd.read_csv(data)
    table.drop(columns=["payload_kg"]).to_csv(tmp_path / "nocol.csv", index=False)
    wrong = _calibrate(tmp_path, tmp_path / "nocol.csv", "wrong", "--extras", "compliance",
                       "--payload", "20,0,0,100")  # fmt: skip
    assert wrong["validation"]["after"]["rms"] > 2 * comp["validation"]["after"]["rms"]


def test_a_bad_payload_cell_names_its_row(tmp_path: Path) -> None:
    data = _simulate(tmp_path, "--payload", "20", poses=30) / "data.csv"
    table = pd.read_csv(data)
    table["payload_kg"] = table["payload_kg"].astype(object)
    table.loc[4, "payload_kg"] = "heavy"
    table.to_csv(tmp_path / "bad.csv", index=False)
    res = RUN.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(tmp_path / "bad.csv"),
                           "--extras", "compliance", "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2
    assert "row 6, column 'payload_kg'" in " ".join(res.output.split())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--payload", "20"], "add --compliance"),
        (["--compliance", "2-2e-6"], "must be JOINT:VALUE"),
        (["--compliance", "9:1e-6"], "joint 9 is not among 1..6"),
        (["--compliance", "2:0.5"], "is not a compliance"),
        (["--compliance", "2:1e-6", "--payload", "-3"], "KG >= 0"),
        (["--compliance", "2:1e-6", "--payload", "20000"], "did you give grams"),
        (["--compliance", "2:1e-6", "--path", "trajectory"], "apply to --path random"),
    ],
)
def test_simulate_refuses_bad_loads(tmp_path: Path, args: list[str], message: str) -> None:
    res = RUN.invoke(app, ["simulate", "--out", str(tmp_path / "s"), *args])
    assert res.exit_code == 2
    assert message in " ".join(res.output.split())


def test_identifiability_says_why_compliance_is_out() -> None:
    res = RUN.invoke(app, ["identifiability", "--robot", "er20_c10", "--extras", "compliance"])
    text = " ".join(res.output.split())
    assert "states no link masses and no payload" in text
    res = RUN.invoke(app, ["identifiability", "--robot", "er20_c10", "--extras", "compliance",
                           "--payload", "20,0,0,100"])  # fmt: skip
    text = " ".join(res.output.split())
    assert "c[1] has no effect at these poses: gravity exerts no torque about joint 1" in text
    assert "c[2]" in text.split("identified subset")[1].split("eliminated")[0]


@pytest.mark.slow
def test_plan_takes_compliance_as_any_block(tmp_path: Path) -> None:
    out = tmp_path / "plan"
    res = RUN.invoke(app, ["plan", "--extras", "compliance", "--payload", "20,0,0,100",
                           "--poses", "40", "--candidates", "2000", "--no-curve", "--out",
                           str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "plan.json").read_text())
    assert {"c[2]", "c[3]"} <= set(doc["identified"])
    out_names = {e["name"] for e in doc["not_identifiable"]}
    assert {"c[1]", "c[6]"} <= out_names  # vertical joint 1; payload on the flange axis
    planned = {p["name"]: p for p in doc["planned"]["parameters"]}
    random = {p["name"]: p for p in doc["random"]["parameters"]}
    assert planned["c[2]"]["predicted_std"] < random["c[2]"]["predicted_std"]
