from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from robcal.cli import app

runner = CliRunner()


@pytest.mark.long  # the paper's full study
def test_demo_json_is_one_object_of_the_agreed_shape() -> None:
    result = runner.invoke(app, ["demo", "--json", "--seed", "3"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["seed"] == 3 and doc["rank"] == 19
    assert doc["n_identify"] == 50 and doc["n_validate"] == 50
    assert set(doc["methods"]) == {"before", "ls", "lm", "lm_robust", "ekf", "rpf", "ekf+rpf"}
    for m in doc["methods"].values():
        assert set(m["validation_measured"]) == {"max", "mean", "rms"}
        assert set(m["validation_true"]) == {"max", "mean", "rms"}
        assert "wall_s" in m
    assert doc["methods"]["lm"]["validation_true"]["rms"] < doc["methods"]["before"][
        "validation_true"]["rms"]  # fmt: skip
    names = [p["name"] for p in doc["parameters"]]
    assert "d[4]" in names and "anchor.z" in names


@pytest.fixture(scope="module")
def demo_text() -> str:
    result = runner.invoke(app, ["demo"])
    assert result.exit_code == 0, result.output
    return result.stdout


@pytest.mark.long  # the paper's full study
def test_demo_text_shows_table_rank_and_seed_figures(demo_text: str) -> None:
    out = demo_text
    assert "numerical rank 19" in out
    assert "0.0936" in out and "0.5791" in out  # the paper's Table 3 beside ours
    assert "LM (iterated)" in out and "LS (one linear step)" in out and "EKF+RPF" in out
    assert "predicts the true distances best" in out
    assert "d[3] cannot be separated from d[2]" in out


def test_identifiability_command() -> None:
    result = runner.invoke(app, ["identifiability", "--robot", "er20_c10", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["rank"] == 19 and len(doc["candidates"]) == 27


def test_bad_anchor_and_unknown_subset_exit_2() -> None:
    r1 = runner.invoke(app, ["demo", "--anchor", "1,2"])
    assert r1.exit_code == 2 and "--anchor must be three numbers" in r1.output
    r3 = runner.invoke(app, ["identifiability", "--subset", "d[2],d[3]"])
    assert r3.exit_code == 2 and "cannot be separated" in r3.output


@pytest.mark.slow
def test_study_command_writes_csv_and_png(tmp_path) -> None:  # type: ignore[no-untyped-def]
    result = runner.invoke(
        app,
        ["study", "--seeds", "2", "--noise", "uniform,gaussian_outliers",
         "--methods", "lm,lm_robust", "--out", str(tmp_path), "--workers", "1"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = (tmp_path / "study.csv").read_text().splitlines()
    assert lines[0].startswith("noise,seed,n_identify,method,rms_true")
    assert len(lines) == 1 + 2 * 2 * 3  # header + noise x seeds x (before, lm, lm_robust)
    assert (tmp_path / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "With 5% outliers" not in result.stdout  # no Gaussian run to compare with
    assert "gaussian_outliers: best median is" in result.stdout
    assert any(f"uniform: best median is {label} (" in result.stdout
               for label in ("LM (iterated)", "Robust LM (Cauchy)"))  # fmt: skip


def test_study_rejects_unknown_names(tmp_path) -> None:  # type: ignore[no-untyped-def]
    r = runner.invoke(app, ["study", "--noise", "cauchy", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "unknown ['cauchy']" in r.output


@pytest.mark.long  # the paper's full study
def test_demo_calls_the_paper_the_paper(demo_text: str) -> None:
    """What users read names the paper, never "the seed"; "seed" is only the random seed."""
    out = demo_text
    assert "beside the paper's Table 3" in out
    assert "paper: LS" in out and "paper: EKF+RPF" in out
    assert "EKF+RPF (the paper's hybrid)" in out
    assert "parameter subset: the paper's eq. 28" in out
    assert "within the paper's own 0.0936 mm" in out
    assert "seed's" not in out and "seed:" not in out and "seed eq" not in out
    assert "(seed 0)" in out  # the random seed keeps its name


@pytest.mark.long  # the paper's full study
def test_demo_subset_paper_is_an_alias_of_seed() -> None:
    docs = []
    for subset in ("paper", "seed"):
        result = runner.invoke(app, ["demo", "--json", "--subset", subset, "--seed", "1"])
        assert result.exit_code == 0, result.output
        docs.append(json.loads(result.stdout))
    paper, seed = docs
    assert paper["subset_source"] == seed["subset_source"] == "seed"  # JSON values unchanged
    assert paper["subset"] == seed["subset"] and len(paper["subset"]) == 19
    assert paper["methods"]["lm"]["validation_true"] == seed["methods"]["lm"]["validation_true"]
    assert "seed_table3" in paper  # JSON keys unchanged


def test_identifiability_extras_beta_adds_the_parallel_axes() -> None:
    result = runner.invoke(app, ["identifiability", "--extras", "tool,beta", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["candidates"][-4:] == ["tool.x", "tool.y", "tool.z", "beta[2]"]
    assert len(doc["candidates"]) == 27 + 4


def test_identifiability_extras_keep_their_order() -> None:
    result = runner.invoke(app, ["identifiability", "--extras", "scale, tool,offset", "--json"])
    assert result.exit_code == 0, result.output
    tail = json.loads(result.stdout)["candidates"][27:]
    assert tail == ["sensor.scale", "tool.x", "tool.y", "tool.z", "sensor.offset"]


@pytest.mark.parametrize("command", ["identifiability", "calibrate"])
def test_unknown_extra_names_it_and_lists_the_known_ones(command: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    args = [command, "--robot", "er20_c10", "--extras", "tool,bogus"]
    if command == "calibrate":
        args += ["--data", str(tmp_path / "never_read.csv"), "--out", str(tmp_path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert "--extras: unknown 'bogus'; expected tool, offset, scale, sensor-poly, pulley, beta" in (
        result.output
    )


def test_a_mistyped_extra_is_named_with_the_one_it_is_close_to(tmp_path) -> None:  # type: ignore[no-untyped-def]
    result = runner.invoke(app, ["identifiability", "--robot", "er20_c10", "--extras",
                                 "thermall"])  # fmt: skip
    assert result.exit_code == 2
    assert "--extras: unknown 'thermall' (did you mean 'thermal'?); expected" in result.output


def test_simulate_errors_paper_is_an_alias_of_seed(tmp_path) -> None:  # type: ignore[no-untyped-def]
    truths = []
    for errors in ("paper", "seed"):
        out_dir = tmp_path / errors
        result = runner.invoke(
            app, ["simulate", "--poses", "5", "--errors", errors, "--out", str(out_dir)]
        )
        assert result.exit_code == 0, result.output
        truths.append(json.loads((out_dir / "truth.json").read_text())["errors"])
    assert truths[0] == truths[1] and truths[0]["d[4]"] == 0.85
    bad = runner.invoke(app, ["simulate", "--robot", "ur5", "--errors", "paper"])
    assert bad.exit_code == 2 and "--errors paper applies to er20_c10 only" in bad.output
