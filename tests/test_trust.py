"""What a calibration can be trusted for, on a simulated campaign shaped like a real one that
robcal once answered with a robot that does not exist: a 1000-pose trajectory in a small joint
region (joints 1-3 within +-12 deg, joints 4-5 within +-4 deg), the paper's Table 2 errors,
+-0.02 mm noise and a smooth 1 mm RMS reading error the geometric model cannot represent.

With the default settings (a tolerance prior, the 1000 serially correlated readings counted as
the few dozen independent ones they are worth) no identified error is implausible, the
adequacy warning fires, the fit does not beat the tool-fitted baseline and no model is written
without ``--force``; without the prior the implausibility warning fires and it exits 1; the
blocked prior-strength curve shows both fits side by side; the predicted error over
the full joint limits is larger than inside the campaign. Then every new option and warning on
well-conditioned data.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from helpers import rigid_rms
from robcal.cli import app
from robcal.io import load_robot
from robcal.robot import Robot

runner = CliRunner()


def _text(output: str) -> str:
    """The CLI's output with rich's line wrapping undone."""
    return " ".join(output.split())


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("trajectory")
    res = runner.invoke(app, ["simulate", "--path", "trajectory", "--poses", "1000", "--errors",
                              "paper", "--out", str(folder)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return folder


def _calibrate(campaign: Path, name: str, *extra: str) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    out = campaign / name
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data",
                              str(campaign / "data.csv"), "--out", str(out), *extra])  # fmt: skip
    doc = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    return res.exit_code, _text(res.output), doc


@pytest.fixture(scope="module")
def default_run(campaign: Path) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    return _calibrate(campaign, "default")


@pytest.fixture(scope="module")
def forced_run(campaign: Path) -> Path:
    """The default fit with --force, so that its model can be compared with the truth."""
    code, text, _ = _calibrate(campaign, "forced", "--no-curve", "--force")
    assert code == 1 and "written because of --force" in text, text
    return campaign / "forced" / "calibrated_robot.yaml"


@pytest.fixture(scope="module")
def unconstrained_run(campaign: Path) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    return _calibrate(campaign, "none", "--prior", "none", "--no-curve", "--strict", "--split",
                      "blocked", "--force")  # fmt: skip


def _distance_from_truth(robot: Robot, truth: Robot) -> float:
    """RMS over the toleranced MDH parameters of (model - truth) / tolerance."""
    nominal = {p.name: p for p in load_robot("er20_c10").parameters()}
    mine = {p.name: p.nominal for p in robot.parameters()}
    true = {p.name: p.nominal for p in truth.parameters()}
    keys = [k for k, p in nominal.items() if p.tolerance is not None and p.block != "beta"]
    gaps = [(mine[k] - true[k]) / nominal[k].tolerance for k in keys]  # type: ignore[operator]
    return float(np.sqrt(np.mean(np.square(gaps))))


@pytest.mark.slow
def test_the_default_fit_stays_within_the_tolerances_and_says_the_model_misses_something(
    campaign: Path,
    default_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    code, text, doc = default_run
    # 1000 readings whose residual agrees with its neighbours weigh as the ~20 independent
    # ones they carry, so the prior holds the parameters the path does not determine: the
    # model does not beat the tool-fitted baseline on held-out poses, and it is not written.
    assert code == 1 and not doc["verdict"]["helps"], text
    assert doc["verdict"]["model_written_without_force"] is False
    assert not (campaign / "default" / "calibrated_robot.yaml").exists()
    assert "not written (--force writes it)" in text
    prior = doc["prior"]
    assert prior["kind"] == "tolerance" and prior["lag1_correlation"] > 0.9
    assert prior["readings"] == 800 and prior["effective_readings"] < 40
    assert f"readings: 800, worth about {prior['effective_readings']:.0f} independent" in text
    # The evidence narrows the tolerances: this path's few determined directions show little
    # beyond their noise (the paper's errors are a fifth of the tolerances).
    assert 0 < prior["tolerance_scale"] < 0.5
    assert f"narrowed every tolerance to {prior['tolerance_scale']:.2g}x" in text
    assert any(c["kind"] == "unmodelled" for c in doc["verdict"]["causes"])
    assert doc["implausible"] == [] and "implausible" not in text
    for p in doc["parameters"]:
        if p["tolerance"] is not None:
            assert abs(p["error"]) <= 3 * p["tolerance"], p
    a = doc["adequacy"]
    assert not a["explained"] and a["ratio"] > 30 and a["sigma"] == 0.01
    assert "the geometric model does not explain these data" in text
    assert a["serial_correlation"] > 0.9 and "varies smoothly from row to row" in text
    assert "Something the model lacks dominates" in text
    # The campaign's narrow wrist is named, with what it cannot tell apart.
    assert "joints 4 and 5 moved only 8.0 and 8.0 deg" in text
    assert doc["determined"]["alpha[4]"] == "not_determined"
    # A trajectory: close poses counted (not refused), and a random split called out.
    assert "999 pose(s) lie closer than 10 mm" in text
    assert "a random split validates each pose against its neighbours" in text
    # The residual's structure is in result.json, one entry per variable.
    names = [s["variable"] for s in doc["residual_structure"]]
    assert names == [*(f"joint {j}" for j in range(1, 7)), "reading", "row order"]


@pytest.mark.slow
def test_without_the_prior_the_changes_are_implausible_and_strict_exits_1(
    unconstrained_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    code, text, doc = unconstrained_run
    assert code == 1, text
    assert len(doc["implausible"]) >= 5, doc["implausible"]
    worst = doc["implausible_details"][0]
    assert worst["factor"] > 50
    assert f"warning: implausible: {worst['name']} changed by" in text
    assert "no built robot is that far from its drawing" in text
    assert "not handed out:" in text and "exit status 1" in text
    assert doc["verdict"]["model_written_without_force"] is False


@pytest.mark.slow
def test_a_random_split_flatters_the_unconstrained_fit_and_a_blocked_one_does_not(
    campaign: Path,
    unconstrained_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    """Neighbours on the path validate each other: at random the absurd model looks better
    than fitting the tool point alone; on held-out runs of the path it is worse, and robcal
    says so."""
    _, blocked_text, blocked = unconstrained_run
    v = blocked["validation"]
    assert "blocked" in blocked["split"]
    assert v["after"]["rms"] > v["before_tool"]["rms"] and v["rms_reduction"] < 0
    assert "calibration did not beat fitting the tool point alone" in blocked_text
    assert "MORE" in blocked_text  # the headline says the error grew
    _, text, doc = _calibrate(campaign, "none_random", "--prior", "none", "--no-curve")
    r = doc["validation"]
    assert r["after"]["rms"] < r["before_tool"]["rms"]
    assert "a random split validates each pose against its neighbours" in text


@pytest.mark.slow
def test_the_prior_brings_the_model_far_closer_to_the_true_robot(
    campaign: Path,
    forced_run: Path,
    unconstrained_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    """A lower residual is not a better robot: measured against the truth."""
    truth = load_robot(campaign / "true_robot.yaml")
    with_prior = _distance_from_truth(load_robot(forced_run), truth)
    without = _distance_from_truth(load_robot(campaign / "none/calibrated_robot.yaml"), truth)
    assert with_prior < 1.5 and without > 20 * with_prior, (with_prior, without)


def test_both_blocked_figures_side_by_side(
    default_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    _, text, doc = default_run
    curve = {c["tolerance_factor"]: c["blocked_validation_rms"] for c in doc["prior"]["curve"]}
    assert list(curve) == [0.5, 1.0, 2.0, 4.0, None]
    # The unconstrained fit extrapolates badly to the held-out runs of the path. Its fold fits
    # run away along the directions the path does not determine and stop before converging,
    # and the curve says so: the figure depends on where the optimizer stops (16.2 mm after
    # MINPACK's 2,000 evaluations with --solver dense, 4.8 mm after the streamed fit's 100
    # passes); either way it is over four times the default prior's.
    converged = {c["tolerance_factor"]: c["converged"] for c in doc["prior"]["curve"]}
    assert not converged[None] and all(converged[f] for f in (0.5, 1.0, 2.0, 4.0))
    assert curve[None] > 4 * curve[1.0]
    assert doc["prior"]["curve_baseline_rms"] > 0
    assert f"x1 {curve[1.0]:.4f}" in text and f"none {curve[None]:.4f} (not converged)" in text


def test_the_predicted_error_is_larger_outside_the_campaign(
    default_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    _, text, doc = default_run
    p = doc["predicted_std_mm"]
    assert p["limits"] > 1.5 * p["inside"] > 0, p
    assert f"{p['inside']:.4g} mm inside the campaign's joint ranges" in text


def test_the_report_shows_the_warnings_and_the_new_figures(
    campaign: Path,
    unconstrained_run: tuple[int, str, dict],  # type: ignore[type-arg]
) -> None:
    html = (campaign / "none" / "report.html").read_text()
    assert "Implausible changes" in html and "no built robot is that far" in html
    assert "Model adequacy" in html and "does NOT explain" in html
    for name in ("residual_structure.png", "predicted_error.png"):
        assert (campaign / "none" / name).stat().st_size > 1000


# --- well-conditioned data: the options and warnings one by one --------------------------------
@pytest.fixture(scope="module")
def random_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("random")
    res = runner.invoke(app, ["simulate", "--poses", "150", "--errors", "paper", "--out",
                              str(folder)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return folder / "data.csv"


def _run(data: Path, out: Path, *extra: str) -> tuple[int, str, dict]:  # type: ignore[type-arg]
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                              str(out), "--no-curve", *extra])  # fmt: skip
    doc = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
    return res.exit_code, _text(res.output), doc


@pytest.mark.slow
def test_well_conditioned_data_are_determined_explained_and_plausible(
    random_file: Path, tmp_path: Path
) -> None:
    code, text, doc = _run(random_file, tmp_path / "a")
    assert code == 0, text
    assert doc["implausible"] == [] and doc["adequacy"]["explained"]
    robot = [p for p in doc["parameters"] if p["tolerance"] is not None]
    assert robot and all(p["determined"] == "determined" for p in robot)
    assert doc["validation"]["rms_reduction_against"] == "nominal_tool"
    assert "does not explain" not in text and "random split validates" not in text
    assert 0 < doc["prior"]["tolerance_scale"] <= 1.0
    # With and without the prior the same figures (well-conditioned: the data decide).
    code, _, free = _run(random_file, tmp_path / "b", "--prior", "none")
    assert code == 0
    assert free["validation"]["after"]["rms"] == pytest.approx(
        doc["validation"]["after"]["rms"], rel=0.02
    )


@pytest.mark.slow
def test_tolerance_option_sets_the_rows_and_rejects_typos(
    random_file: Path, tmp_path: Path
) -> None:
    code, _, doc = _run(random_file, tmp_path / "a", "--tolerance", "a=0.5,alpha=0.1,anchor=5")
    assert code == 0
    tol = doc["tolerances"]
    assert tol["a[2]"] == pytest.approx(0.5) and tol["alpha[3]"] == pytest.approx(0.1)
    assert tol["d[4]"] == pytest.approx(2.0) and tol["anchor.x"] == pytest.approx(5.0)
    bad_values = (("b=1", "unknown 'b'"), ("a=x", "is not a number"),
                  ("a=-1", "must be a positive number"), ("a", "is not key=value"))  # fmt: skip
    for bad, words in bad_values:
        code, text, _ = _run(random_file, tmp_path / "bad", "--tolerance", bad)
        assert code == 2 and words in text and "Traceback" not in text, (bad, text)


def test_prior_split_and_sigma_options_are_checked(random_file: Path, tmp_path: Path) -> None:
    for args, words in ((["--prior", "map"], "--prior: unknown 'map'"),
                        (["--split", "blocks"], "--split: unknown 'blocks'"),
                        (["--split", "column:run"], "no such column"),
                        (["--sigma", "-1"], "--sigma must be a positive number")):  # fmt: skip
        code, text, _ = _run(random_file, tmp_path / "x", *args)
        assert code == 2 and words in text, (args, text)


@pytest.mark.slow
def test_sigma_sets_the_adequacy_judgement(random_file: Path, tmp_path: Path) -> None:
    """The same residual (about 0.011 mm) is explained at 0.01 mm and not at 0.002 mm."""
    code, text, doc = _run(random_file, tmp_path / "a", "--sigma", "0.002")
    assert code == 0 and doc["adequacy"]["sigma"] == 0.002 and not doc["adequacy"]["explained"]
    assert "the geometric model does not explain these data" in text
    # Noise alone: no trend, no row-to-row correlation, so the stated accuracy is suspect.
    assert abs(doc["adequacy"]["serial_correlation"]) < 0.3
    assert "less accurate than stated" in text and "Something the model lacks" not in text
    cmap = tmp_path / "map.yaml"
    cmap.write_text("columns: {distance: distance}\nsigma: 0.05\n")
    code, _, doc = _run(random_file, tmp_path / "b", "--config", str(cmap))
    assert code == 0 and doc["adequacy"]["sigma"] == 0.05 and doc["adequacy"]["explained"]


@pytest.mark.slow
def test_blocked_and_column_splits_hold_out_whole_runs(random_file: Path, tmp_path: Path) -> None:
    code, _, doc = _run(random_file, tmp_path / "a", "--split", "blocked")
    assert code == 0 and doc["split"].startswith("hold-out of 30 poses, 20%, blocked")
    held = sorted(set(range(2, 152)) - set(doc["calibration_rows"]))
    runs = np.split(held, np.flatnonzero(np.diff(held) != 1) + 1)
    # 2 of 10 contiguous blocks of 15 rows (adjacent blocks make one run of 30)
    assert len(held) == 30 and all(len(r) % 15 == 0 and (r[0] - 2) % 15 == 0 for r in runs)
    # A split by a column: each run of 30 rows held out or kept whole.
    lines = random_file.read_text().splitlines()
    lines = [lines[0] + ",run"] + [f"{ln},r{(i // 30) + 1}" for i, ln in enumerate(lines[1:])]
    with_runs = tmp_path / "runs.csv"
    with_runs.write_text("\n".join(lines) + "\n")
    code, text, doc = _run(with_runs, tmp_path / "b", "--split", "column:run", "--kfold", "5")
    assert code == 0, text
    assert doc["split"] == "5-fold cross-validation, by run"


@pytest.mark.slow
def test_a_fit_the_tolerances_hold_back_is_named(random_file: Path, tmp_path: Path) -> None:
    """Tolerances far tighter than the robot's true errors (the paper's Table 2, up to 1 mm and
    0.06 deg): the prior holds the fit back, the curve shows the unconstrained fit far better,
    and the sentence says what that means."""
    tight = "a=0.002,d=0.002,alpha=0.0002,theta=0.0002"
    args = ["calibrate", "--robot", "er20_c10", "--data", str(random_file), "--out"]
    res = runner.invoke(app, [*args, str(tmp_path / "out"), "--tolerance", tight])
    text = _text(res.output)
    doc = json.loads((tmp_path / "out" / "result.json").read_text())
    curve = {c["tolerance_factor"]: c["blocked_validation_rms"] for c in doc["prior"]["curve"]}
    assert curve[None] < 0.8 * curve[1.0], curve
    assert "the data want changes beyond any built robot's tolerance" in text
    # Held at nominal the robot is no better than the baselines: not a success either.
    assert res.exit_code == 1 and not doc["verdict"]["helps"]
    a1 = next(p for p in doc["parameters"] if p["name"] == "a[1]")
    assert abs(a1["error"]) < 0.1  # held near nominal, far from the true +1 mm
    # With the tolerances as they are, none of this.
    code, text, doc = _run(random_file, tmp_path / "ok")
    assert code == 0 and doc["implausible"] == [] and "beyond any built robot" not in text


@pytest.mark.parametrize("region", ["campaign box", "joint limits"])
def test_the_default_model_is_no_farther_from_the_truth_than_the_nominal(
    campaign: Path, forced_run: Path, region: str
) -> None:
    """Tool points after a rigid alignment (distances cannot see the base), 2000 random poses
    inside the campaign's joint box or within the joint limits: the MAP model, its readings
    counted as what they are worth and its tolerances scaled by the evidence, is no farther
    from the true robot than the nominal one (on this seed 0.22 against 0.23 mm inside, 0.95
    against 0.96 mm over the limits; with the stated tolerances 0.16 and 1.25 mm)."""
    import pandas as pd

    from robcal.kinematics import tool_points

    truth = load_robot(campaign / "true_robot.yaml")
    nominal = load_robot("er20_c10")
    model = load_robot(forced_run)
    if region == "campaign box":
        q_file = np.radians(pd.read_csv(campaign / "data.csv")[[f"j{i}" for i in range(1, 7)]])
        low, high = q_file.min().to_numpy(), q_file.max().to_numpy()
    else:
        low, high = nominal.q_min, nominal.q_max
    q = np.random.default_rng(5).uniform(low, high, (2000, 6))
    target = tool_points(truth, q)
    mine, nominal_rms = (
        rigid_rms(tool_points(model, q), target),
        rigid_rms(tool_points(nominal, q), target),
    )
    assert mine <= nominal_rms, (region, mine, nominal_rms)
    # ... and the model moved: the evidence kept what the data show beyond their noise.
    assert mine != nominal_rms
