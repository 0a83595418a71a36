"""``robcal batch``: many campaigns, the fleet table, the drift, broken files, exit codes."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd
import plotly.offline
import pytest
from typer.testing import CliRunner

from robcal import batch
from robcal.batch import (
    BatchItem,
    CampaignSummary,
    ParameterEstimate,
    calibrate_campaign,
    campaign_drift,
    folder_names,
    run_batch,
)
from robcal.calibration import CalibrationOptions
from robcal.cli import app
from robcal.fanout import Outcome
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap
from robcal.report.fleet_report import write_fleet
from robcal.report.simulation_files import write_simulation
from robcal.simulation import campaign_series, random_errors

runner = CliRunner()
#: The true drift of campaign week02: a[2] is 0.6 mm longer there (about 10 posterior sigmas).
DRIFT_MM = 0.6
FAST = ["--robot", "er20_c10", "--no-curve", "--workers", "1"]


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """week00..week05: one simulated robot; week02 with a[2] drifted; week03 without its
    distance column; week04 in metres."""
    root = tmp_path_factory.mktemp("batch")
    robot = load_robot("er20_c10")
    base = random_errors(robot, np.random.default_rng(100))
    series = campaign_series(robot, base, 6, 36, seed=0, drifts={2: {"a[2]": DRIFT_MM}})
    for k, (sim, errs) in enumerate(series):
        data, _, _ = write_simulation(sim, errs, root / f"sim{k}")
        (root / "data").mkdir(exist_ok=True)
        (root / "data" / f"week{k:02d}.csv").write_bytes(data.read_bytes())
    week03 = root / "data" / "week03.csv"
    pd.read_csv(week03).drop(columns=["distance"]).to_csv(week03, index=False)
    week04 = root / "data" / "week04.csv"
    df = pd.read_csv(week04)
    df["distance"] /= 1000.0
    df.to_csv(week04, index=False)
    return root


@pytest.fixture(scope="module")
def fleet(campaigns: Path) -> tuple[int, str, Path]:
    out = campaigns / "out"
    r = runner.invoke(app, ["batch", *FAST, "--data", str(campaigns / "data" / "*.csv"),
                            "--out", str(out)])  # fmt: skip
    return r.exit_code, r.output, out


def _rows(out: Path) -> dict[str, dict[str, str]]:
    with (out / "fleet.csv").open() as f:
        return {row["folder"]: row for row in csv.DictReader(f)}


@pytest.mark.slow
def test_good_files_calibrate_and_broken_ones_are_listed_with_their_reasons(
    fleet: tuple[int, str, Path],
) -> None:
    code, output, out = fleet
    assert code == 1, output
    assert "2 of 6 file(s) failed and 0 were kept back" in output
    rows = _rows(out)
    assert list(rows) == [f"week{k:02d}" for k in range(6)]
    ok = ["week00", "week01", "week02", "week05"]
    for name in ok:
        r = rows[name]
        assert r["status"] == "ok" and r["verdict"] == "helps" and r["n_poses"] == "36"
        # noise std 0.0115 mm; the nominal robot is off by tenths of a mm
        assert float(r["after_rms_mm"]) < 0.04 < 0.1 < float(r["tool_rms_mm"])
        assert float(r["after_max_mm"]) >= float(r["after_rms_mm"])
        assert (out / name / "report.html").is_file()
        assert (out / name / "calibrated_robot.yaml").is_file()
    assert rows["week03"]["status"] == "failed"
    assert "missing column(s) distance" in rows["week03"]["reason"]
    assert rows["week04"]["status"] == "failed"
    assert "--length-unit m" in rows["week04"]["reason"]
    assert rows["week04"]["after_rms_mm"] == "" and rows["week04"]["n_poses"] == ""
    assert not (out / "week03").exists() and not (out / "week04").exists()
    words = " ".join(output.split())  # the messages wrap at the terminal's width
    assert "failed week03:" in words and "missing column(s) distance" in words


def test_exactly_the_drifted_parameter_is_flagged_in_its_campaign(
    fleet: tuple[int, str, Path],
) -> None:
    _, _, out = fleet
    rows = _rows(out)
    assert [n for n, r in rows.items() if r["drifted"]] == ["week02"]
    flagged = rows["week02"]["drifted"]
    assert flagged.startswith("a[2] +") and flagged.count(" sigma)") == 1
    move = float(flagged.split()[1])
    assert abs(move - DRIFT_MM) < 0.15
    with (out / "fleet_parameters.csv").open() as f:
        params = list(csv.DictReader(f))
    yes = [(p["campaign"], p["parameter"]) for p in params if p["drifted"] == "yes"]
    assert yes == [("week02", "a[2]")]
    a2 = {p["campaign"]: p for p in params if p["parameter"] == "a[2]"}
    assert set(a2) == {"week00", "week01", "week02", "week05"}
    others = max(abs(float(a2[c]["sigmas"])) for c in ("week00", "week01", "week05"))
    assert float(a2["week02"]["sigmas"]) > 3 > others
    anchors = [p for p in params if p["parameter"].startswith("anchor.")]
    assert anchors and all(p["drifted"] == "-" for p in anchors)  # instrument: not judged


def test_html_is_self_contained_and_states_the_rule(fleet: tuple[int, str, Path]) -> None:
    _, _, out = fleet
    page = (out / "fleet.html").read_text()
    assert "more than 3 combined standard deviations from the median" in page
    assert "data:image/png;base64," in page and "<img" in page and 'src="http' not in page
    assert '<a href="week00/report.html">' in page
    assert "missing column(s) distance" in page and "week02: +0." in page


@pytest.mark.slow
def test_the_campaigns_reports_share_the_fleets_plotly_js(fleet: tuple[int, str, Path]) -> None:
    """One plotly.js for the fleet, beside the campaigns' folders, not 4.8 MB in each report."""
    _, _, out = fleet
    js = plotly.offline.get_plotlyjs()
    assert (out / "plotly.min.js").read_text(encoding="utf-8") == js
    for name in ("week00", "week05"):
        page = (out / name / "report.html").read_text(encoding="utf-8")
        assert page.count('<script src="../plotly.min.js"></script>') == 1
        assert js[:2000] not in page and 'src="http' not in page
        assert '<div id="tool_points_3d_view" class="plotly-graph-div"' in page


def test_earlier_results_are_refused_without_force(
    campaigns: Path, fleet: tuple[int, str, Path]
) -> None:
    _, _, out = fleet
    r = runner.invoke(app, ["batch", *FAST, "--data", str(campaigns / "data" / "week0[01].csv"),
                            "--out", str(out)])  # fmt: skip
    assert r.exit_code == 2 and "already holds earlier robcal results" in r.output


@pytest.mark.slow
def test_all_calibrated_exits_0_and_stems_that_collide_get_their_folder_named(
    campaigns: Path,
) -> None:
    out = campaigns / "out0"
    pattern = str(campaigns / "sim[01]" / "data.csv")
    r = runner.invoke(app, ["batch", *FAST, "--data", pattern, "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert set(_rows(out)) == {"sim0-data", "sim1-data"}
    assert "written to folder sim0-data/" in r.output
    assert all(row["status"] == "ok" for row in _rows(out).values())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--data", "nowhere/*.csv"], "no file matches"),
        (["--data", "*.csv", "--kfold", "1"], "--kfold must be 0"),
        (["--data", "*.csv", "--drift", "mean"], "--drift must be median or previous"),
    ],
)
def test_bad_commands_exit_2_with_one_line(tmp_path: Path, extra: list[str], message: str) -> None:
    r = runner.invoke(app, ["batch", *FAST, *extra, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and message in r.output
    assert r.output.strip().count("\n") == 0


def test_unknown_robot_exits_2(tmp_path: Path) -> None:
    r = runner.invoke(app, ["batch", "--robot", "er99", "--data", "*.csv",
                            "--out", str(tmp_path / "o")])  # fmt: skip
    assert r.exit_code == 2 and "er99" in r.output


def test_folder_names_resolve_collisions_in_file_order() -> None:
    paths = [Path("a/run.csv"), Path("b/run.csv"), Path("c/x.csv"), Path("a/run.xlsx")]
    names, notes = folder_names(paths)
    assert names == ["a-run", "b-run", "x", "a-run-2"]
    assert len(notes) == 3 and "a/run.xlsx: written to folder a-run-2/" in notes[2]


def test_an_unexpected_exception_is_one_line_and_does_not_stop_the_others(
    campaigns: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    robot = load_robot("er20_c10")

    def boom(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("first line\nsecond line")

    monkeypatch.setattr(batch, "run_calibration", boom)
    item = BatchItem(str(campaigns / "data" / "week00.csv"), "week00", str(tmp_path / "w"),
                     robot, ColumnMap(), CalibrationOptions(curve=False))  # fmt: skip
    got = calibrate_campaign(item)
    assert got.status == "failed"
    assert got.reason == "unexpected error (ZeroDivisionError): first line second line"

    def fake_run(fn, items, **kwargs):  # type: ignore[no-untyped-def]
        return [Outcome(0, None, "KilledWorker: the worker died"),
                Outcome(1, CampaignSummary(items[1].path, items[1].name, "ok"), None)]  # fmt: skip

    monkeypatch.setattr(batch.fanout, "run", fake_run)
    res = run_batch(robot, [Path("x/a.csv"), Path("x/b.csv")], ColumnMap(),
                    CalibrationOptions(), tmp_path / "out", write=write_fleet)  # fmt: skip
    assert [(c.name, c.status) for c in res.campaigns] == [("a", "failed"), ("b", "ok")]
    assert res.campaigns[0].reason == "KilledWorker: the worker died"
    assert (tmp_path / "out" / "fleet.csv").read_text().count("\n") == 3
    assert sorted(res.files) == ["figure", "html", "parameters", "plotly", "table"]
    bare = run_batch(robot, [Path("x/a.csv"), Path("x/b.csv")], ColumnMap(),
                     CalibrationOptions(), tmp_path / "bare")  # fmt: skip
    assert bare.files == {} and not (tmp_path / "bare" / "fleet.csv").exists()


def _summary(name: str, value: float, std: float = 0.01) -> CampaignSummary:
    estimate = ParameterEstimate("d[2]", "mm", value, std, False)
    return CampaignSummary(f"{name}.csv", name, "ok", parameters=(estimate,))


def test_previous_reference_flags_the_step_and_the_return() -> None:
    cs = [_summary("w1", 1.0), _summary("w2", 1.01), _summary("w3", 1.2), _summary("w4", 1.0)]
    (d,) = campaign_drift(cs, "previous")
    assert [m.campaign for m in d.moves] == ["w2", "w3", "w4"]
    assert [(m.campaign, round(m.move, 6)) for m in d.drifted] == [("w3", 0.19), ("w4", -0.2)]
    assert math.isclose(d.drifted[0].sigma, math.hypot(0.01, 0.01))
    (m,) = campaign_drift(cs, "median")[0].drifted
    assert m.campaign == "w3" and math.isclose(m.reference, 1.005)
    few = campaign_drift(cs[:2], "median")[0]
    assert not few.drifted and few.note is not None and "needs 3" in few.note
