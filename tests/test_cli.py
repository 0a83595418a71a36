from __future__ import annotations

import json

from typer.testing import CliRunner

from robcal.cli import app

runner = CliRunner()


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


def test_demo_text_shows_table_rank_and_seed_figures() -> None:
    result = runner.invoke(app, ["demo"])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "numerical rank 19" in out
    assert "0.0936" in out and "0.5791" in out  # the seed's Table 3 beside ours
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


def test_study_rejects_unknown_names(tmp_path) -> None:  # type: ignore[no-untyped-def]
    r = runner.invoke(app, ["study", "--noise", "cauchy", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "unknown ['cauchy']" in r.output
