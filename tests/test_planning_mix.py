"""``robcal plan --mix``: several instruments in one design (robcal.planning.mix).

The joint design is checked against each instrument planned alone with the same counts (by the
criterion, the predicted tool-point error and the parameters' predicted std), its files are
simulated with a known truth and calibrated as the campaign they name, and a bad ``--mix`` is
one line, exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner, Result

from robcal.campaign import load_campaign
from robcal.cli import app
from robcal.errors import InputError
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.planning.candidates import DEFAULT_SINGULARITY, Constraints
from robcal.planning.mix import MixItem, parse_mix, plan_mix

runner = CliRunner()
ROBOT = "er20_c10"


def _constraints() -> Constraints:
    robot = load_robot(ROBOT)
    return Constraints(joint_box=np.stack([robot.q_min, robot.q_max], axis=1),
                       singularity=DEFAULT_SINGULARITY)  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("mix", ["drawwire:30,ballbar:20", "tracker:12,ballbar:20"])
def test_the_joint_design_is_no_worse_than_planning_each_instrument_alone(mix: str) -> None:
    robot = load_robot(ROBOT)
    plan = plan_mix(robot, parse_mix(mix), _constraints(), np.random.default_rng(4),
                    n_candidates=1500)  # fmt: skip
    # by the criterion: the separate designs stacked are where the joint design starts
    assert plan.joint_value >= plan.separate_value
    std = {}
    for part, alone in zip(plan.parts, plan.alone, strict=True):
        name = part.setup.instrument
        joint, separate = plan.joint[name], plan.separate[name]
        print(f"{mix} {name}: validation/tool point (mm) joint {joint.validation_rms:.4g}/"
              f"{joint.position_rms:.4g}, separate {separate.validation_rms:.4g}/"
              f"{separate.position_rms:.4g}, alone {alone.validation_rms:.4g}/"
              f"{alone.position_rms:.4g}")  # fmt: skip
        assert part.q.shape[0] == joint.n_poses == separate.n_poses
        assert joint.position_rms <= separate.position_rms
        assert joint.position_rms < alone.position_rms
        assert joint.validation_rms < alone.validation_rms
        assert joint.validation_rms < plan.random[name].validation_rms
        std.update({f.name: (f.std, g.std) for f, g in
                    zip(joint.found, separate.found, strict=True)})  # fmt: skip
    # every shared robot parameter is one column of one fit: the same std in both parts
    names = [r.name for r in robot.parameters()]
    both = set(plan.parts[0].free) & set(plan.parts[1].free) & set(names)
    assert both
    for n in both:
        i, j = plan.parts[0].free.index(n), plan.parts[1].free.index(n)
        assert plan.parts[0].planned.std[i] == pytest.approx(plan.parts[1].planned.std[j])
    joint_std = np.array([a for a, _ in std.values()])
    sep_std = np.array([b for _, b in std.values()])
    # the joint design buys a smaller spread of the parameters overall (its log det is larger)
    assert np.sum(np.log(joint_std)) <= np.sum(np.log(sep_std))


def _one_line_error(res: Result, *fragments: str) -> None:
    assert res.exit_code == 2, res.output
    err = res.stderr
    assert err.startswith("robcal: error: ") and err.count("\n") == 1, err
    for f in fragments:
        assert f in err, err


@pytest.mark.parametrize(
    ("mix", "words"),
    [
        ("drawwre:30,ballbar:20", ("unknown instrument 'drawwre'", "did you mean 'drawwire'")),
        ("drawwire:30", ("two or more instruments", "--instrument drawwire")),
        ("drawwire:30,ballbar", ("'ballbar' is not NAME:COUNT[:SIGMA_MM]",)),
        ("drawwire:30,ballbar:0", ("ballbar:0", "at least 1")),
        ("drawwire:30,ballbar:x", ("ballbar:x", "whole number")),
        ("drawwire:3,tracker:4,drawwire:5", ("names drawwire twice",)),
        ("drawwire:3,ballbar:4:-1", ("ballbar", "sigma must be a positive number of mm")),
        ("drawwire:3,ballbar:4:0.1:2", ("is not NAME:COUNT[:SIGMA_MM]",)),
    ],
)
def test_a_bad_mix_is_one_line_exit_2(mix: str, words: tuple[str, ...], tmp_path: Path) -> None:
    res = runner.invoke(app, ["plan", "--mix", mix, "--out", str(tmp_path / "p")])
    _one_line_error(res, *words)
    assert not (tmp_path / "p").exists()


def test_mix_options_for_a_part_it_does_not_have(tmp_path: Path) -> None:
    res = runner.invoke(app, ["plan", "--mix", "drawwire:30,tracker:10", "--bar-length", "300",
                              "--out", str(tmp_path / "p")])  # fmt: skip
    _one_line_error(res, "--bar-length applies to the ballbar part")
    res = runner.invoke(app, ["plan", "--mix", "drawwire:30,ballbar:10", "--sigma", "0.02",
                              "--out", str(tmp_path / "p")])  # fmt: skip
    _one_line_error(res, "--sigma", "not with --mix")


@pytest.mark.slow
def test_a_sigma_per_instrument_is_used_and_written(tmp_path: Path) -> None:
    res = runner.invoke(app, ["plan", "--mix", "drawwire:20:0.02,ballbar:10", "--candidates",
                              "500", "--out", str(tmp_path / "p")])  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "p" / "drawwire" / "plan.json").read_text())
    assert doc["sigma_mm"] == 0.02
    doc = json.loads((tmp_path / "p" / "ballbar" / "plan.json").read_text())
    assert doc["sigma_mm"] == 0.01  # the registry's default
    text = (tmp_path / "p" / "campaign.yaml").read_text()
    assert "sigma: 0.02" in text and "sigma: 0.01" in text


def test_parse_mix_reads_aliases_and_sigmas() -> None:
    assert parse_mix(" tracker:12 , ballbar:20:0.005") == (
        MixItem("tracker-position", 12), MixItem("ballbar", 20, 0.005))  # fmt: skip
    with pytest.raises(InputError):
        parse_mix("")


@pytest.mark.slow
def test_a_mixed_plan_simulated_and_calibrated_as_its_campaign(tmp_path: Path) -> None:
    out = tmp_path / "plan"
    res = runner.invoke(app, ["plan", "--mix", "drawwire:30,ballbar:20", "--candidates", "1000",
                              "--out", str(out), "--seed", "1"])  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "plan.json").read_text())
    assert doc["mix"] == {"drawwire": 30, "ballbar": 20}
    assert doc["criterion_joint"] >= doc["criterion_separate"]
    for name in ("drawwire", "ballbar"):
        part = json.loads((out / name / "plan.json").read_text())
        assert part["instrument"] == name and doc["parts"][name]["n_units"] == part["n_poses"]
        assert (doc["parts"][name]["joint"]["predicted_validation_rms_mm"]
                == part["planned"]["predicted_validation_rms_mm"])  # fmt: skip
    # the draw-wire part through robcal simulate (anchors from its plan.json) ...
    sim = tmp_path / "sim"
    res = runner.invoke(app, ["simulate", "--poses-file", str(out / "drawwire" / "poses.csv"),
                              "--errors", "paper", "--out", str(sim), "--seed", "2"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "anchors from" in res.stdout
    shutil.copy(sim / "data.csv", out / "drawwire" / "measured.csv")
    # ... and the ballbar's pairs read with the same true robot, at the bar's stated sigma
    true = load_robot(sim / "true_robot.yaml")
    bar = pd.read_csv(out / "ballbar" / "poses.csv")
    q = {e: np.radians(bar[[f"{e}_j{k}" for k in range(1, 7)]].to_numpy()) for e in "ab"}
    length = np.linalg.norm(tool_points(true, q["a"]) - tool_points(true, q["b"]), axis=1)
    assert np.max(np.abs(length - bar["length_mm"])) > 0.05  # the truth differs from nominal
    bar["length_mm"] = length + np.random.default_rng(2).normal(0, 0.01, length.size)
    bar.to_csv(out / "ballbar" / "measured.csv", index=False, float_format="%.10g")
    campaign = load_campaign(out / "campaign.yaml")
    assert [p.instrument for p in campaign.parts] == ["drawwire", "ballbar"]
    cal = tmp_path / "cal"
    res = runner.invoke(app, ["calibrate", "--campaign", str(out / "campaign.yaml"), "--robot",
                              ROBOT, "--out", str(cal), "--no-curve", "--kfold", "5"])  # fmt: skip
    assert res.exit_code == 0, res.output  # read, calibrated, and the calibration helps
    result = json.loads((cal / "result.json").read_text())
    assert set(result["parts"]) == {"drawwire", "ballbar"}
    v = result["validation"]
    assert v["after"]["rms"] < 0.1 * v["before"]["rms"]


@pytest.mark.slow
def test_the_joint_prediction_is_what_simulated_calibrations_give() -> None:
    """The mix's predicted validation RMS of each instrument against MAP fits of both parts
    together (one CombinedProblem), the paper's errors as the truth, 8 noise seeds."""
    from robcal.estimators.map import maximum_a_posteriori
    from robcal.measurements.pair_distance import PairDistance
    from robcal.problems import CombinedProblem, PairProblem, Problem
    from robcal.simulation import SEED_ERRORS

    robot = load_robot(ROBOT)
    plan = plan_mix(robot, parse_mix("drawwire:30,ballbar:20"), _constraints(),
                    np.random.default_rng(4), n_candidates=1500)  # fmt: skip
    wire, bar = plan.parts
    n, m, sigma = robot.n_joints, bar.q.shape[0], 0.01
    true = robot.with_errors(SEED_ERRORS)
    model = wire.setup.model()

    def dist(r: object, q: np.ndarray, mdl: object = model) -> np.ndarray:
        return mdl.predict(tool_points(r, q))  # type: ignore[attr-defined, no-any-return]

    def lengths(r: object, q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(tool_points(r, q[:, n:]) - tool_points(r, q[:, :n]), axis=1)  # type: ignore[arg-type]

    pick = np.random.default_rng(9)
    q_wire = wire.pool.q[pick.choice(wire.pool.q.shape[0], 500, replace=False)]
    q_bar = bar.pool.q[pick.choice(bar.pool.q.shape[0], 500, replace=False)]
    pairs = np.stack([np.arange(m), m + np.arange(m)], axis=1)
    both = np.concatenate([bar.q[:, :n], bar.q[:, n:]])
    sims: dict[str, list[float]] = {"drawwire": [], "ballbar": []}
    for seed in range(8):
        rng = np.random.default_rng(seed)
        pw = Problem(robot, model, wire.q, dist(true, wire.q) + rng.normal(0, sigma, 30),
                     wire.free, wire.station)  # fmt: skip
        pb = PairProblem(robot, PairDistance(sigma=sigma), both, pairs,
                         lengths(true, bar.q) + rng.normal(0, sigma, m), bar.free)  # fmt: skip
        combined = CombinedProblem([pw, pb], [sigma, sigma], plan.free)
        est, _ = maximum_a_posteriori(combined, None, rng)
        robot_hat, fulls = combined.split(est.full)
        _, model_hat = pw.split(fulls[0])
        wire_err = dist(robot_hat, q_wire, model_hat) - dist(true, q_wire)
        sims["drawwire"].append(float(np.sqrt(np.mean(wire_err**2))))
        bar_err = lengths(robot_hat, q_bar) - lengths(true, q_bar)
        sims["ballbar"].append(float(np.sqrt(np.mean(bar_err**2))))
    for name, values in sims.items():
        pooled = float(np.sqrt(np.mean(np.square(values))))
        print(f"{name}: simulated {pooled:.4g} mm, predicted {plan.joint[name].validation_rms:.4g}")
        assert pooled == pytest.approx(plan.joint[name].validation_rms, rel=0.3)


@pytest.mark.parametrize("extra", [["--poses", "40"], ["--instrument", "tracker"]])
def test_options_the_mix_replaces_are_refused_when_given(tmp_path: Path, extra: list[str]) -> None:
    res = CliRunner().invoke(app, ["plan", "--mix", "drawwire:30,ballbar:20", *extra,
                                   "--out", str(tmp_path / "p")])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert f"--mix names each instrument and its count (NAME:COUNT,...); drop {extra[0]}" in (
        " ".join(res.output.split())
    )
