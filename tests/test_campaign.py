"""Campaign files: several measurement files and instruments in one fit (robcal.campaign, the CLI).

The UR5 tracker set (grid identifies, random validates) through the CLI against the Python path
of tests/test_real_trackers.py; a simulated draw-wire + ballbar + tracker campaign with known
truth; the one-line errors.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import plotly.offline
import pytest
from typer.testing import CliRunner

from robcal.calibration import CalibrationOptions
from robcal.campaign import calibrate_campaign, load_campaign, parse_rows
from robcal.cli import app
from robcal.errors import DataError
from robcal.estimators import levenberg_marquardt
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import Position, fit_instrument
from robcal.measurements.point_distance import PointDistance
from robcal.problems import Problem
from robcal.report.campaign_report import campaign_to_dict
from robcal.robot import Robot, mdh_names
from robcal.simulation import SEED_ERRORS

HERE = Path(__file__).parent
FULL = HERE.parent.parent / "shared" / "datasets" / "ur5_wam_laser_tracker" / "UR5"
SUBSET = HERE / "data" / "ur5"
UR5_COLUMNS = ("{joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6], "
               "position: [x_t, y_t, z_t], subtract: [x_dif, y_dif, z_dif]}")  # fmt: skip


def _run(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, ["calibrate", *args])
    return res.exit_code, res.output


# --- the UR5 set --------------------------------------------------------------------------------


def _ur5_python_path(grid: Path, random: Path) -> float:
    """tests/test_real_trackers.py's path: 200 grid poses (every k-th), a rigid tracker start,
    LM over the identifiable MDH, tool and tracker parameters; the random poses' mean position
    error (mm)."""

    def arrays(path: Path) -> tuple[np.ndarray, np.ndarray]:
        t = pd.read_csv(path)
        q = np.radians(t[[f"joint_{k}" for k in range(1, 7)]].to_numpy())
        return q, t[["x_t", "y_t", "z_t"]].to_numpy() - t[["x_dif", "y_dif", "z_dif"]].to_numpy()

    q, m = arrays(grid)
    qr, mr = arrays(random)
    cal = np.arange(q.shape[0])[:: max(1, q.shape[0] // 200)][:200]
    robot = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    start = fit_instrument(tool_points(robot, q[cal]), m[cal])
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(robot, start, q[cal], m[cal], free)
    chosen = problem.with_free(analyze(problem).chosen)
    fitted, model = chosen.split(levenberg_marquardt(chosen).full)
    err = np.linalg.norm(model.predict(tool_points(fitted, qr)).reshape(-1, 3) - mr, axis=1)
    return float(err.mean())


@pytest.mark.slow
@pytest.mark.parametrize("which", ["subset", "full"])
def test_ur5_campaign_through_the_cli_matches_the_python_path(which: str, tmp_path: Path) -> None:
    if which == "full":
        grid, random = FULL / "3D_UR5_uncalibrated_grid_cleaned.csv", FULL / (
            "3D_UR5_uncalibrated_random_cleaned.csv")  # fmt: skip
        if not grid.is_file():
            pytest.skip(f"{FULL} not found: the full UR5 set lives in ../shared/datasets")
        rows = "2-1001/5"  # every 5th of the 1000 grid poses: 200
    else:
        grid, random = SUBSET / "grid_subset.csv", SUBSET / "random.csv"
        rows = "2-201"  # the first 200 of the 250
    yaml_path = tmp_path / "campaign.yaml"
    yaml_path.write_text(
        f"parts:\n"
        f"  - {{name: grid, instrument: tracker-position, file: {grid}, use: identify,\n"
        f'     rows: "{rows}", columns: {UR5_COLUMNS}}}\n'
        f"  - {{name: random, instrument: tracker-position, file: {random}, use: validate,\n"
        f"     columns: {UR5_COLUMNS}}}\n",
        encoding="utf-8",
    )
    code, output = _run("--campaign", str(yaml_path), "--robot", "ur5", "--tool", "0,0,31",
                        "--out", str(tmp_path / "out"))  # fmt: skip
    assert code == 0, output
    python = _ur5_python_path(grid, random)
    doc = json.loads((tmp_path / "out" / "result.json").read_text())
    (name,) = [n for n, p in doc["parts"].items() if p["validation"]]
    v = doc["parts"][name]["validation"]
    # The calibrated row of the per-part table: max, mean, RMS (4 decimals), as result.json has
    # it. (The CLI's fit is the MAP fit, the Python path plain LM: they agree to 5e-4 below, not
    # to the rounding of the fourth decimal.)
    line = next(x for x in output.splitlines() if "calibrated" in x)
    mean_printed = float(re.findall(r"\d+\.\d{4}", line)[1])
    assert mean_printed == pytest.approx(round(v["after"]["mean"], 4), abs=1e-12), line
    if which == "full":
        assert f"{python:.3f}" == "0.102"  # the README's figure
    assert name == "random" and v["n"] == 20
    assert abs(v["after"]["mean"] - python) < 5e-4  # MAP and plain LM agree on these data
    assert v["after"]["rms"] < 0.25 * v["before_tool"]["rms"]
    assert doc["parts"]["grid"]["identify_rows"] == 200 and doc["verdict"]["helps"]
    assert (tmp_path / "out" / "calibrated_robot.yaml").is_file()
    assert "Validation" in (tmp_path / "out" / "report.html").read_text()
    assert max(len(x) for x in output.splitlines() if x.startswith(("┃", "│"))) <= 80


# --- a simulated mixed campaign with known truth ------------------------------------------------

ANCHORS = {"A": (1600.0, 900.0, 300.0), "B": (-400.0, 1700.0, 250.0)}
TRACKER = (100.0, -2000.0, 0.0, 0.0, 0.0, 0.5)
SIGMAS = {"drawwire": 0.01, "ballbar": 0.01, "tracker": 0.02}
BAR = 150.0


def _bar_partners(robot: Robot, qa: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """For each pose a partner whose true tool point is about the bar's length away."""
    u = rng.normal(size=qa.shape)
    u[:, 3:] *= 0.3
    t = np.full(qa.shape[0], 0.1)
    for _ in range(8):
        d = np.linalg.norm(tool_points(robot, qa + t[:, None] * u) - tool_points(robot, qa), axis=1)
        t *= BAR / d
    return np.clip(qa + t[:, None] * u, robot.q_min, robot.q_max)


def _mixed(tmp_path: Path, seed: int = 3) -> tuple[Path, Robot, dict[str, float]]:
    """Three files and their campaign: draw-wire distances to two anchors, ballbar pairs,
    tracker positions, each with noise at its stated sigma. Returns the campaign file, the
    nominal robot and the true value of every identifiable parameter (internal units)."""
    rng = np.random.default_rng(seed)
    nominal = load_robot("er20_c10").with_tool([0.0, 0.0, 100.0])
    errors = {k: v for k, v in SEED_ERRORS.items() if k != "d[6]"}  # d[6] is tool.z's twin
    true = nominal.with_errors(errors).with_tool([0.4, -0.3, 100.5])

    def q_of(n: int) -> np.ndarray:
        lo, hi = nominal.q_min * 0.8, nominal.q_max * 0.8
        return rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (n, 6))

    qw = q_of(80)
    station = np.array(["A", "B"] * 40)
    dist = np.array([PointDistance(ANCHORS[s]).predict(tool_points(true, qw[i : i + 1]))[0]
                     for i, s in enumerate(station)])  # fmt: skip
    wire = pd.DataFrame({f"j{k + 1}": np.degrees(qw[:, k]) for k in range(6)})
    wire["distance"] = dist + rng.normal(0, SIGMAS["drawwire"], dist.size)
    wire["station"] = station
    wire.to_csv(tmp_path / "wire.csv", index=False, float_format="%.10g")

    qa = q_of(60)
    qb = _bar_partners(true, qa, rng)
    length = np.linalg.norm(tool_points(true, qa) - tool_points(true, qb), axis=1)
    bar = pd.DataFrame({"pair": np.arange(60)})
    for k in range(6):
        bar[f"a_j{k + 1}"] = np.degrees(qa[:, k])
    for k in range(6):
        bar[f"b_j{k + 1}"] = np.degrees(qb[:, k])
    bar["length_mm"] = length + rng.normal(0, SIGMAS["ballbar"], length.size)
    bar.to_csv(tmp_path / "bar.csv", index=False, float_format="%.10g")

    qt = q_of(40)
    pos = Position(TRACKER).predict(tool_points(true, qt)).reshape(-1, 3)
    pos += rng.normal(0, SIGMAS["tracker"], pos.shape)
    tr = pd.DataFrame({f"j{k + 1}": np.degrees(qt[:, k]) for k in range(6)})
    tr[["x_mm", "y_mm", "z_mm"]] = pos
    tr.to_csv(tmp_path / "tracker.csv", index=False, float_format="%.10g")

    (tmp_path / "campaign.yaml").write_text(
        "description: simulated, known truth\n"
        "parts:\n"
        f"  - {{name: wires, instrument: drawwire, file: wire.csv, sigma: {SIGMAS['drawwire']},"
        ' validate_rows: "62-81"}\n'
        f"  - {{name: bar, instrument: ballbar, file: bar.csv, sigma: {SIGMAS['ballbar']},"
        ' validate_rows: "47-61"}\n'
        f"  - {{name: tracker, instrument: tracker-position, file: tracker.csv,"
        f' sigma: {SIGMAS["tracker"]}, identify_rows: "2-31"}}\n',
        encoding="utf-8",
    )
    truth = dict(zip(true.parameter_names(), true.to_vector(), strict=True))
    for label, anchor in ANCHORS.items():
        truth.update({f"anchor[{label}].{c}": v for c, v in zip("xyz", anchor, strict=True)})
    truth.update(dict(zip(Position.parameter_names(), TRACKER, strict=True)))
    return tmp_path / "campaign.yaml", nominal, truth


@pytest.mark.slow
def test_a_mixed_campaign_recovers_the_truth(tmp_path: Path) -> None:
    path, nominal, truth = _mixed(tmp_path)
    res = calibrate_campaign(nominal, load_campaign(path), CalibrationOptions())
    z = {p.name: (p.nominal + p.error - truth[p.name]) / p.std for p in res.parameters}
    worst = max(z, key=lambda n: abs(z[n]))
    print(f"mixed campaign: {len(z)} parameters, max |z| {abs(z[worst]):.2f} ({worst})")
    assert len(z) >= 20
    assert abs(z[worst]) <= 3.5, z
    assert sum(abs(v) > 3.0 for v in z.values()) <= 1, z
    # Every instrument joined the fit and every part validated and helped.
    assert {"inst.x", "anchor[A].x", "anchor[B].z", "d[2]"} <= set(z)
    assert {v.name for v in res.validations} == {"wires", "bar", "tracker"}
    assert res.verdict.helps, res.verdict.reason
    bar = next(v for v in res.validations if v.name == "bar")
    assert bar.validation.rows.tolist() == list(range(47, 62))
    assert bar.validation.stats_after.rms < 3 * SIGMAS["ballbar"] < bar.validation.stats_tool.rms
    assert res.counts == {"wires": (60, 20), "bar": (45, 15), "tracker": (30, 10)}


@pytest.mark.slow
def test_the_mixed_campaign_through_the_cli(tmp_path: Path) -> None:
    path, _, _ = _mixed(tmp_path)
    code, output = _run("--campaign", str(path), "--robot", "er20_c10", "--tool", "0,0,100",
                        "--out", str(tmp_path / "out"))  # fmt: skip
    assert code == 0, output
    assert "bar (length, 15)" in output and "wires (distance, 20)" in output
    doc = json.loads((tmp_path / "out" / "result.json").read_text())
    assert [n for n, p in doc["parts"].items() if p["validation"]] == ["wires", "bar", "tracker"]
    assert (tmp_path / "out" / "calibrated_robot.urdf").is_file()
    # the plots: each validating part's two, the singular values, each instrument's residual
    # structure, the predicted accuracy; all embedded in the one report file
    pngs = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    parts = ("wires", "bar", "tracker")
    assert pngs == sorted([f"validation_{n}.png" for n in parts]
                          + [f"error_per_row_{n}.png" for n in parts]
                          + [f"residual_structure_{n}.png" for n in parts]
                          + ["singular_values.png", "predicted_error.png"])  # fmt: skip
    page = (tmp_path / "out" / "report.html").read_text()
    page = page.replace(plotly.offline.get_plotlyjs(), "")  # inline, holding an image of its own
    assert page.count('src="data:image/png;base64,') == len(pngs)


# --- errors ---------------------------------------------------------------------------------


def _campaign(tmp_path: Path, text: str) -> Path:
    pd.DataFrame({"j1": [0.0], "distance": [1.0]}).to_csv(tmp_path / "d.csv", index=False)
    path = tmp_path / "c.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_an_unknown_instrument_is_refused_with_a_suggestion(tmp_path: Path) -> None:
    path = _campaign(tmp_path, "parts:\n  - {instrument: drawwir, file: d.csv}\n")
    code, output = _run("--campaign", str(path), "--robot", "er20_c10", "--out",
                        str(tmp_path / "o"))  # fmt: skip
    assert code == 2
    assert "unknown 'drawwir'; did you mean 'drawwire'?" in output
    assert len(output.strip().splitlines()) == 1


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    path = _campaign(tmp_path, "parts:\n  - {instrument: drawwire, file: gone.csv}\n")
    with pytest.raises(DataError, match=r"gone\.csv: no such file"):
        load_campaign(path)


def test_an_unknown_key_is_refused_with_a_suggestion(tmp_path: Path) -> None:
    path = _campaign(tmp_path, "parts:\n  - {instrument: drawwire, file: d.csv, sigam: 0.01}\n")
    with pytest.raises(DataError, match=r"'parts\[0\]\.sigam' is unknown; did you mean "
                                        r"'parts\[0\]\.sigma'\?"):  # fmt: skip
        load_campaign(path)
    path = _campaign(tmp_path, "part:\n  - {instrument: drawwire, file: d.csv}\n")
    with pytest.raises(DataError, match=r"'part' is unknown; did you mean 'parts'\?"):
        load_campaign(path)


def test_campaign_and_data_together_are_one_line(tmp_path: Path) -> None:
    path = _campaign(tmp_path, "parts:\n  - {instrument: drawwire, file: d.csv}\n")
    code, output = _run("--campaign", str(path), "--data", str(tmp_path / "d.csv"), "--robot",
                        "er20_c10")  # fmt: skip
    assert code == 2 and "give --campaign or --data, not both" in output
    assert len(output.strip().splitlines()) == 1
    code, output = _run("--campaign", str(path), "--joints", "a,b", "--robot", "er20_c10")
    assert code == 2 and "--joints" in output


def test_bad_yaml_and_a_campaign_that_never_validates(tmp_path: Path) -> None:
    path = _campaign(tmp_path, "parts: [\n")
    code, output = _run("--campaign", str(path), "--robot", "er20_c10", "--out",
                        str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "not a YAML campaign file" in output
    path = _campaign(tmp_path, "parts:\n  - {instrument: drawwire, file: d.csv, use: identify}\n")
    with pytest.raises(DataError, match="no part validates"):
        load_campaign(path)


def test_a_pair_file_in_metres_is_refused(tmp_path: Path) -> None:
    path, nominal, _ = _mixed(tmp_path)
    bar = pd.read_csv(tmp_path / "bar.csv")
    bar["length_mm"] /= 1000.0
    bar.to_csv(tmp_path / "bar.csv", index=False)
    with pytest.raises(DataError, match=r"bar\.csv, column 'length_mm'.*length unit looks "
                                        r"wrong.*--length-unit m"):  # fmt: skip
        calibrate_campaign(nominal, load_campaign(path))


def test_row_lists() -> None:
    assert parse_rows("2-6/2, 9, 8", "x") == (2, 4, 6, 8, 9)
    assert parse_rows(5, "x") == (5,)
    for bad in ("1-5", "5-2", "a-b", "2-9/0", ""):
        with pytest.raises(DataError):
            parse_rows(bad, "x")


@pytest.mark.slow
def test_a_6d_pose_part_with_draw_wires(tmp_path: Path) -> None:
    """tracker-pose: the orientation convention and both sigmas from the campaign entry."""
    from scipy.spatial.transform import Rotation

    from robcal.kinematics import forward
    from robcal.rotations import rpy_matrix

    path, nominal, truth = _mixed(tmp_path, seed=5)
    rng = np.random.default_rng(6)
    true = nominal.with_errors({k: v for k, v in SEED_ERRORS.items() if k != "d[6]"})
    true = true.with_tool([0.4, -0.3, 100.5])
    lo, hi = np.maximum(nominal.q_min, -np.pi) * 0.8, np.minimum(nominal.q_max, np.pi) * 0.8
    q = rng.uniform(lo, hi, (40, 6))
    probe = (0.01, -0.02, 0.0)  # a turn about the flange's z axis would be theta[6]'s
    pos = Position(TRACKER).predict(tool_points(true, q)).reshape(-1, 3)
    pos += rng.normal(0, 0.02, pos.shape)
    R = rpy_matrix(*TRACKER[3:]) @ forward(true, q)[:, :3, :3] @ rpy_matrix(*probe)
    noise = Rotation.from_rotvec(rng.normal(0, np.radians(0.005), (40, 3)))
    quat = (noise * Rotation.from_matrix(R)).as_quat()  # x, y, z, w
    t = pd.DataFrame({f"j{k + 1}": np.degrees(q[:, k]) for k in range(6)})
    t[["x_mm", "y_mm", "z_mm"]] = pos
    t[["qx", "qy", "qz", "qw"]] = quat
    t.to_csv(tmp_path / "pose.csv", index=False, float_format="%.12g")
    text = path.read_text().split("  - {name: tracker")[0]
    path.write_text(text + "  - {name: probe, instrument: tracker-pose, file: pose.csv,"
                    " orientation: quat-xyzw, sigma: {position: 0.02, orientation: 0.005},"
                    ' identify_rows: "2-31"}\n')  # fmt: skip
    res = calibrate_campaign(nominal, load_campaign(path))
    truth.update(dict(zip(("probe.rx", "probe.ry", "probe.rz"), probe, strict=True)))
    z = {p.name: (p.nominal + p.error - truth[p.name]) / p.std for p in res.parameters}
    assert {"probe.rx", "probe.ry", "inst.rz", "tool.x"} <= set(z)
    # theta[6] and probe.rz are one turn about the flange's z axis: probe.rz is left out at its
    # start (the rigid fit's), and theta[6] takes the difference, so it has no truth of its own.
    assert "probe.rz" not in z and "theta[6]" in z
    others = [abs(v) for n, v in z.items() if n != "theta[6]"]
    # 34 parameters: max 3.54 (alpha[2]) at this seed, 1.9 to 2.9 at seeds 7 to 15.
    assert max(others) <= 4.0 and sum(v > 3.0 for v in others) <= 1, z
    probe_v = next(v for v in res.validations if v.name == "probe")
    assert probe_v.orientation is not None and probe_v.verdict.helps
    assert res.verdict.helps, res.verdict.reason


def test_identify_and_validate_on_the_same_rows_is_refused(tmp_path: Path) -> None:
    """Two parts of one file, one identifying and one validating on the same rows, would judge
    the fit on its own training rows (it once said "helps, p = 1.3e-56")."""
    res = CliRunner().invoke(app, ["simulate", "--poses", "60", "--seed", "4", "--out",
                                   str(tmp_path / "sim")])  # fmt: skip
    assert res.exit_code == 0, res.output
    data = tmp_path / "sim" / "data.csv"
    same = _campaign(tmp_path, f"parts:\n  - {{name: fit, instrument: drawwire, file: {data}, "
                               f"use: identify}}\n  - {{name: check, instrument: drawwire, "
                               f"file: {data}, use: validate}}\n")  # fmt: skip
    code, output = _run("--campaign", str(same), "--robot", "er20_c10", "--out",
                        str(tmp_path / "o1"))  # fmt: skip
    assert code == 2, output
    text = " ".join(output.split())
    assert "part 'check' validates on 60 row(s) of data.csv that part 'fit' identifies from" \
           in text  # fmt: skip
    assert "its own training rows" in text
    # Disjoint rows of the same file are a proper hold-out.
    text = (f"parts:\n  - {{name: fit, instrument: drawwire, file: {data}, use: identify, "
            f"rows: 2-49}}\n  - {{name: check, instrument: drawwire, file: {data}, use: "
            "validate, rows: 50-61}\n")  # fmt: skip
    split = _campaign(tmp_path, text)
    code, output = _run("--campaign", str(split), "--robot", "er20_c10", "--out",
                        str(tmp_path / "o2"), "--no-curve")  # fmt: skip
    assert code in (0, 1) and "training rows" not in output, output


@pytest.mark.slow
def test_a_campaigns_stated_tolerances_reach_its_combined_fit(tmp_path: Path) -> None:
    """``--tolerance`` on a campaign is applied to the combined problem as it is built: an
    anchor's and a link's stated tolerances appear on their rows, and the tight link stays
    within a few of its tolerances of nominal."""
    path, nominal, _ = _mixed(tmp_path)
    opts = CalibrationOptions(tolerance="a[2]=0.0001,anchor=3")
    res = calibrate_campaign(nominal, load_campaign(path), opts)
    rows = {p.name: p for p in res.parameters}
    assert rows["a[2]"].tolerance == pytest.approx(1e-4)
    assert rows["anchor[A].x"].tolerance == pytest.approx(3.0)
    assert abs(rows["a[2]"].error) < 3e-4


def _spoil(path: Path, column: str, row: int, by: float) -> None:
    """Add ``by`` to ``column`` of file row ``row`` (header = row 1)."""
    table = pd.read_csv(path)
    table.loc[row - 2, column] += by
    table.to_csv(path, index=False, float_format="%.10g")


@pytest.mark.slow
def test_a_campaigns_gross_error_stops_it_naming_the_part_and_row(tmp_path: Path) -> None:
    """A reading 50 mm off in one part stops the campaign as it stops one file: one line with
    the file, the row and the part; --drop-outliers leaves it out and says so."""
    path, nominal, _ = _mixed(tmp_path)
    _spoil(tmp_path / "bar.csv", "length_mm", 12, 50.0)
    with pytest.raises(DataError, match=r"bar\.csv row 12 \(part 'bar'\): a gross error"):
        calibrate_campaign(nominal, load_campaign(path), CalibrationOptions(curve=False))
    res = calibrate_campaign(nominal, load_campaign(path),
                             CalibrationOptions(curve=False, drop_outliers=True))  # fmt: skip
    assert ("bar", 12) in [(o.part, o.suspect.row) for o in res.outliers]
    assert any("part 'bar': 1 suspected outlier(s) left out (rows 12)" in w for w in res.warnings)
    assert res.counts["bar"] == (44, 15) and res.verdict.helps, res.verdict.reason
    # a validation row is checked too: it would make every model look alike
    (tmp_path / "v").mkdir()
    path, nominal, _ = _mixed(tmp_path / "v")
    _spoil(tmp_path / "v" / "tracker.csv", "x_mm", 35, 50.0)
    with pytest.raises(DataError, match=r"tracker\.csv row 35 \(part 'tracker'\): a gross"):
        calibrate_campaign(nominal, load_campaign(path), CalibrationOptions(curve=False))


@pytest.mark.slow
def test_a_campaigns_suspects_are_named_by_part_and_kept_unless_asked(tmp_path: Path) -> None:
    """A reading 0.3 mm off (30 sigma: a suspect, not a gross error) in the draw-wire part is
    listed with its part and row and kept, with a warning."""
    path, nominal, _ = _mixed(tmp_path)
    clean = calibrate_campaign(nominal, load_campaign(path), CalibrationOptions(curve=False))
    _spoil(tmp_path / "wire.csv", "distance", 20, 0.3)
    res = calibrate_campaign(nominal, load_campaign(path), CalibrationOptions(curve=False))
    found = [(o.part, o.suspect.row) for o in res.outliers]
    assert ("wires", 20) not in [(o.part, o.suspect.row) for o in clean.outliers]
    assert ("wires", 20) in found and len(found) == len(clean.outliers) + 1
    assert any(f"{len(found)} suspected outlier(s) kept" in w for w in res.warnings)
    assert res.counts["wires"] == (60, 20)
    doc = campaign_to_dict(res)
    assert {"part": "wires", "row": 20} in [
        {"part": o["part"], "row": o["row"]} for o in doc["suspected_outliers"]
    ]
