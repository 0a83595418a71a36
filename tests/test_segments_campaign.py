"""Runs of a campaign's parts (the ``segments`` key, ``--campaign ... --segments auto``): a
simulated two-part draw-wire campaign, one part re-zeroed twice and one clean, and the one-line
refusals of a key or an option that does not apply."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robcal.campaign import calibrate_campaign, load_campaign
from robcal.cli import app
from robcal.errors import DataError
from robcal.io import load_robot
from robcal.pipeline.options import CalibrationOptions
from robcal.report.simulation_files import write_simulation
from robcal.simulation_request import SimulationRequest, simulate_request
from test_segments import _tracker_file  # the same moved tracker as for one file

#: Re-zeroed before data rows 70 and 140 (file rows 71 and 141), as tests/test_segments.py.
REZERO = ((71, 2.0), (141, -1.5))
#: The validation RMS each part must reach (mm; the noise floor is about 0.0115).
FLOOR_LIMIT = 0.016


def _file(tmp: Path, seed: int, rezero: tuple = ()) -> Path:
    """A simulated draw-wire file of the paper's errors (one station, the default anchor, so
    that two files share it as one instrument)."""
    request = SimulationRequest(poses=200, errors="paper", seed=seed, rezero=rezero)
    sim = simulate_request(load_robot("er20_c10"), request)
    path, _, _ = write_simulation(sim.data, sim.errors, tmp / f"s{seed}", "csv", seed, 0.02)
    return path


def _campaign(tmp: Path, rezeroed: str = "", clean: str = "") -> Path:
    """The two-part campaign: ``rezeroed`` and ``clean`` are extra keys of each part."""
    a, b = _file(tmp, 11, REZERO), _file(tmp, 12)
    path = tmp / "campaign.yaml"
    path.write_text(
        "parts:\n"
        f"  - {{name: rezeroed, instrument: drawwire, file: {a.relative_to(tmp)}, sigma: 0.01"
        f"{rezeroed}}}\n"
        f"  - {{name: clean, instrument: drawwire, file: {b.relative_to(tmp)}, sigma: 0.01"
        f"{clean}}}\n",
        encoding="utf-8",
    )
    return path


def _near(found: list[int] | tuple[int, ...]) -> bool:
    return len(found) == len(REZERO) and all(
        abs(r - t) <= 3 for r, (t, _) in zip(found, REZERO, strict=True)
    )


@pytest.mark.slow
def test_segments_auto_finds_the_re_zeroed_part_s_runs_and_none_in_the_clean_one(
    tmp_path: Path,
) -> None:
    path = _campaign(tmp_path)
    out = tmp_path / "out"
    args = ["calibrate", "--robot", "er20_c10", "--campaign", str(path), "--segments", "auto"]
    r = CliRunner().invoke(app, [*args, "--no-curve", "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "result.json").read_text())
    runs = {name: p["segments"] for name, p in doc["parts"].items()}
    assert runs["rezeroed"]["applied"] and runs["rezeroed"]["method"] == "auto"
    assert _near(runs["rezeroed"]["rows"]), runs
    assert runs["rezeroed"]["steps_mm"] == pytest.approx([2.0, -1.5], abs=0.02)
    assert not runs["clean"]["applied"] and runs["clean"]["rows"] == []
    rms = {name: p["validation"]["after"]["rms"] for name, p in doc["parts"].items()
           if p["validation"]}  # fmt: skip
    assert set(rms) == {"rezeroed", "clean"}
    assert max(rms.values()) <= FLOOR_LIMIT, rms
    assert "a new run starts at row" in " ".join(r.output.split())
    assert "none found" in (out / "report.html").read_text()


@pytest.mark.slow
def test_a_part_s_key_gives_its_runs_and_the_other_part_keeps_none(tmp_path: Path) -> None:
    """The key on one part only (auto, then the rows given): the other part has no runs;
    without the key the steps spoil both parts' validation and the diagnosis names them."""
    er20 = load_robot("er20_c10")
    opts = CalibrationOptions(curve=False)
    path = _campaign(tmp_path, rezeroed=", segments: auto")
    auto = calibrate_campaign(er20, load_campaign(path), opts)
    assert _near(auto.segments["rezeroed"].rows) and auto.segments["rezeroed"].applied
    assert not auto.segments["clean"].applied and auto.segments["clean"].rows == ()
    assert all(v.validation.stats_after.rms <= FLOOR_LIMIT for v in auto.validations)
    assert "segment[71].offset" in {p.name for p in auto.parameters}
    path.write_text(path.read_text().replace("segments: auto", 'segments: "71,141"'))
    given = calibrate_campaign(er20, load_campaign(path), opts)
    seg = given.segments["rezeroed"]
    assert seg.method == "rows" and seg.rows == (71, 141)
    assert seg.steps_mm == pytest.approx([2.0, -1.5], abs=0.02)
    assert all(v.validation.stats_after.rms <= FLOOR_LIMIT for v in given.validations)
    path.write_text(path.read_text().replace(', segments: "71,141"', ""))
    plain = calibrate_campaign(er20, load_campaign(path), opts)  # the steps only named
    assert not plain.segments["rezeroed"].applied and _near(plain.segments["rezeroed"].rows)
    assert plain.segments["clean"].rows == ()
    assert any(w.startswith("part 'rezeroed': the residual steps at rows") for w in plain.warnings)
    assert min(v.validation.stats_after.rms for v in plain.validations) > 3 * FLOOR_LIMIT


@pytest.mark.slow
def test_a_moved_tracker_part_gets_a_pose_per_run(tmp_path: Path) -> None:
    er20 = load_robot("er20_c10")
    opts = CalibrationOptions(curve=False)
    rms = {}
    for name, move_at in (("clean", None), ("moved", 121)):
        _tracker_file(tmp_path, 7, move_at)
        path = tmp_path / f"{name}.yaml"
        path.write_text(f"parts:\n  - {{name: {name}, instrument: tracker-position, file: "
                        "tracker7.csv, columns: {position: [x, y, z]}, sigma: 0.02, "
                        "segments: auto}\n", encoding="utf-8")  # fmt: skip
        res = calibrate_campaign(er20, load_campaign(path), opts)
        rms[name] = res.validations[0].validation.stats_after.rms
        seg = res.segments[name]
        if move_at is None:
            assert not seg.applied and seg.rows == ()
        else:
            assert len(seg.rows) == 1 and abs(seg.rows[0] - move_at) <= 3, seg
            assert f"inst[{seg.rows[0]}].x" in {p.name for p in res.parameters}
    assert rms["moved"] <= 1.2 * rms["clean"], rms


def _one_part(tmp: Path, key: str, instrument: str = "drawwire") -> Path:
    (tmp / "d.csv").write_text("j1,j2,j3,j4,j5,j6,distance\n0,0,0,0,0,0,1\n", encoding="utf-8")
    path = tmp / "c.yaml"
    path.write_text(f"parts:\n  - {{instrument: {instrument}, file: d.csv{key}}}\n",
                    encoding="utf-8")  # fmt: skip
    return path


@pytest.mark.parametrize(
    ("key", "instrument", "says"),
    [
        (", segments: atuo", "drawwire", "segments: 'atuo' is not a row number"),
        (', segments: "71,60"', "drawwire", "segments: rows 71,60 do not increase"),
        (", segments: true", "drawwire", "segments: True is not 'auto' or rows"),
        (", segments: auto", "ballbar", "not a ballbar part (a ballbar re-seated between runs"),
        (", segmnets: auto", "drawwire", "segments"),
    ],
)
def test_a_bad_segments_key_is_one_line_exit_2(
    tmp_path: Path, key: str, instrument: str, says: str
) -> None:
    path = _one_part(tmp_path, key, instrument)
    with pytest.raises(DataError, match="segments"):
        load_campaign(path)
    r = CliRunner().invoke(app, ["calibrate", "--robot", "er20_c10", "--campaign", str(path),
                                 "--out", str(tmp_path / "o")])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert says in " ".join(r.output.split())
    assert len(r.output.strip().splitlines()) == 1, r.output


def test_segments_rows_with_a_campaign_is_refused_in_one_line(tmp_path: Path) -> None:
    campaign = Path(__file__).parent / "data" / "ur5" / "campaign.yaml"
    r = CliRunner().invoke(app, ["calibrate", "--robot", "ur5", "--campaign", str(campaign),
                                 "--segments", "71,141", "--out", str(tmp_path / "c")])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert "--segments ROWS names the rows of one --data file" in " ".join(r.output.split())
    assert len(r.output.strip().splitlines()) == 1


def test_segments_auto_names_the_parts_it_does_not_split(tmp_path: Path) -> None:
    """A ballbar part is not split into runs (not fitted run by run yet): --segments auto says
    so in a note, and the other parts are split as asked."""
    from robcal.pipeline.part_runs import asked, check_asked

    (tmp_path / "d.csv").write_text("j1,j2,j3,j4,j5,j6,distance\n0,0,0,0,0,0,1\n")
    (tmp_path / "bar.csv").write_text("a_j1\n0\n")
    path = tmp_path / "c.yaml"
    path.write_text("parts:\n  - {name: wire, instrument: drawwire, file: d.csv}\n"
                    "  - {name: bar, instrument: ballbar, file: bar.csv}\n")  # fmt: skip
    parts = load_campaign(path).parts
    notes: list[str] = []
    check_asked(parts, CalibrationOptions(segments="auto"), notes)
    assert notes == ["--segments auto: part(s) bar not split into runs (runs are fitted for "
                     "drawwire and tracker-position parts)"]  # fmt: skip
    assert [asked(p, CalibrationOptions(segments="auto")) for p in parts] == ["auto", ""]
    notes = []
    check_asked(parts, CalibrationOptions(), notes)
    assert notes == [] and [asked(p, CalibrationOptions()) for p in parts] == ["", ""]


@pytest.mark.slow
def test_two_re_zeroed_parts_each_get_their_own_runs(tmp_path: Path) -> None:
    """Two parts of one sensor, both re-zeroed at file row 71 (and later at 141 and 161): each
    part's steps are against its own run before, and the shared row is named by part."""
    a, b = _file(tmp_path, 11, REZERO), _file(tmp_path, 13, ((71, 1.0), (161, 0.5)))
    path = tmp_path / "two.yaml"
    path.write_text("parts:\n"
                    f"  - {{name: a, instrument: drawwire, file: {a.relative_to(tmp_path)}}}\n"
                    f"  - {{name: b, instrument: drawwire, file: {b.relative_to(tmp_path)}}}\n",
                    encoding="utf-8")  # fmt: skip
    opts = CalibrationOptions(curve=False, segments="auto")
    res = calibrate_campaign(load_robot("er20_c10"), load_campaign(path), opts)
    assert _near(res.segments["a"].rows)
    assert res.segments["a"].steps_mm == pytest.approx([2.0, -1.5], abs=0.02)
    assert res.segments["b"].rows == (71, 161)
    assert res.segments["b"].steps_mm == pytest.approx([1.0, 0.5], abs=0.02)
    names = {p.name for p in res.parameters}
    assert {"segment[a:71].offset", "segment[b:71].offset", "segment[161].offset"} <= names
    assert all(v.validation.stats_after.rms <= FLOOR_LIMIT for v in res.validations)
