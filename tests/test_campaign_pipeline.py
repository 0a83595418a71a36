"""A campaign gets every option and every diagnosis a single file gets, for any mix of parts.

A draw-wire campaign with k-fold validation, the compliance block and a payload; the simulated
draw-wire + ballbar + tracker campaign of tests/test_campaign.py with the same diagnostics per
part; and a one-part campaign against the same file through ``--data``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.calibration import CalibrationOptions
from robcal.campaign import calibrate_campaign, load_campaign
from robcal.cli import app
from robcal.report.campaign_report import campaign_html, campaign_to_dict
from test_campaign import _mixed

RUN = CliRunner()


def _simulated(tmp: Path, poses: int = 150) -> Path:
    out = tmp / "sim"
    res = RUN.invoke(app, ["simulate", "--errors", "paper", "--poses", str(poses),
                           "--compliance", "2:2e-6,3:4e-6", "--payload", "20,0,0,100",
                           "--second-payload", "5", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out / "data.csv"


@pytest.mark.slow
def test_a_drawwire_campaign_takes_kfold_compliance_and_a_payload(tmp_path: Path) -> None:
    data = _simulated(tmp_path)
    (tmp_path / "c.yaml").write_text(f"parts:\n  - {{name: wires, instrument: drawwire, "
                                     f"file: {data}}}\n")  # fmt: skip
    out = tmp_path / "out"
    res = RUN.invoke(app, ["calibrate", "--campaign", str(tmp_path / "c.yaml"), "--robot",
                           "er20_c10", "--kfold", "5", "--extras", "compliance", "--payload",
                           "20,0,0,100", "--out", str(out)])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    doc = json.loads((out / "result.json").read_text())
    # every row validated by a fit on the other four folds
    v = doc["validation"][0]
    assert v["n"] == 150 and doc["parts"][0]["identify_rows"] == 150
    # the compliance block was identified, with the loads of the payload_kg column
    names = [p["name"] for p in doc["parameters"]]
    assert {"c[2]", "c[3]"} <= set(names)
    c3 = next(p for p in doc["parameters"] if p["name"] == "c[3]")
    deg_per_knm = 180.0 / np.pi * 1000.0  # rad/(N m) -> deg/(kN m), robcal's display unit
    assert abs(c3["error"] / deg_per_knm - 4e-6) < 4 * c3["std"] / deg_per_knm
    # the diagnostics a single file gets
    curve = doc["prior_curve"]
    assert [c["tolerance_factor"] for c in curve["curve"]] == [0.5, 1.0, 2.0, 4.0, None]
    assert all(np.isfinite(c["blocked_validation_rms"]) for c in curve["curve"])
    assert curve["curve_poses"] == 150
    fit = doc["fit"]["adequacy"][0]
    assert fit["ratio"] > 0 and isinstance(fit["explained"], bool)
    variables = [s["variable"] for s in fit["residual_structure"]]
    assert variables == [f"joint {j}" for j in range(1, 7)] + ["reading", "row order"]
    ps = doc["predicted_std_mm"]
    assert 0 < ps["inside"] <= ps["limits"]


@pytest.mark.slow
def test_a_mixed_campaign_gets_every_diagnosis_per_part(tmp_path: Path) -> None:
    path, nominal, _ = _mixed(tmp_path)
    res = calibrate_campaign(nominal, load_campaign(path), CalibrationOptions())
    assert [f.instrument for f in res.fits] == ["drawwire", "ballbar", "tracker-position"]
    for f in res.fits:
        assert f.adequacy.explained, f
        names = [s.name for s in f.structure]
        assert names == [f"joint {j}" for j in range(1, 7)] + ["reading", "row order"], f.name
        assert -1.0 <= f.serial <= 1.0
    assert res.prior is not None and len(res.prior.curve) == 5
    assert all(np.isfinite(rms) for _, rms in res.prior.curve)
    assert res.prior.baseline > dict(res.prior.curve)[1.0]  # the fit beats the tool-only one
    assert res.outside is not None and 0 < res.outside.inside <= res.outside.limits
    # result.json and the report state them; the noise level as the factor it is, in mm per part
    doc = campaign_to_dict(res)
    assert doc["noise_factor"] == res.noise and doc["prior_curve"]["noise_factor"] == res.noise
    assert "noise_mm" not in doc["prior_curve"]
    assert doc["tolerance_scale"] == res.estimate.prior_scale and 0 < doc["tolerance_scale"] <= 1
    sigmas = {p["name"]: (p["sigma_mm"], p["noise_mm"]) for p in doc["parts"]}
    assert res.noise is not None and res.noise > 0
    for name, (sigma, noise) in sigmas.items():
        assert noise == pytest.approx(res.noise * sigma), name
    page = campaign_html(res)
    assert "<h2>Prior strength</h2>" in page and "<h2>Accuracy outside the data</h2>" in page
    assert page.count("<td>bar</td><td>joint 1</td>") == 1  # the structure, part by part
    assert "Not computed for campaigns (yet): the prior-strength curve" not in page


@pytest.mark.slow
def test_a_mixed_campaign_cross_validates_every_part(tmp_path: Path) -> None:
    path, nominal, _ = _mixed(tmp_path)
    text = path.read_text()
    for cut in (', validate_rows: "62-81"', ', validate_rows: "47-61"', ', identify_rows: "2-31"'):
        text = text.replace(cut, "")
    path.write_text(text)
    res = calibrate_campaign(nominal, load_campaign(path),
                             CalibrationOptions(kfold=5, curve=False))  # fmt: skip
    kinds = {v.name: v.validation.kind for v in res.validations}
    assert kinds == {
        "wires": "5-fold cross-validation over the 80 rows of part 'wires'",
        "bar": "5-fold cross-validation over the 60 rows of part 'bar'",
        "tracker": "5-fold cross-validation over the 40 rows of part 'tracker'",
    }
    assert res.counts == {"wires": (80, 80), "bar": (60, 60), "tracker": (40, 40)}
    assert res.verdict.helps, res.verdict.reason
    for v in res.validations:  # each row once, predicted by a fit that did not see it
        assert np.unique(v.validation.rows).size == v.validation.rows.size


@pytest.mark.slow
def test_a_one_part_campaign_is_the_file_through_data(tmp_path: Path) -> None:
    """The same figures: parameters, their std, the validation of the calibrated and nominal
    models and the predicted accuracy to 1e-9 mm. The tool-fitted baseline and the
    prior-strength curve agree to the LM fits' stopping tolerance (1e-6 mm): ``--data`` runs
    the streamed solver, a campaign the dense one."""
    from robcal.calibration import calibrate
    from robcal.io import load_robot, read_dataset
    from robcal.report.calibration_report import result_to_dict
    from robcal.report.campaign_report import campaign_to_dict

    data = _simulated(tmp_path)
    (tmp_path / "c.yaml").write_text(f"parts:\n  - {{name: d, instrument: drawwire, "
                                     f"file: {data}}}\n")  # fmt: skip
    robot = load_robot("er20_c10")
    one = result_to_dict(calibrate(robot, read_dataset(data, 6), CalibrationOptions()))
    many = campaign_to_dict(calibrate_campaign(robot, load_campaign(tmp_path / "c.yaml")))
    assert [p["name"] for p in one["parameters"]] == [p["name"] for p in many["parameters"]]
    for a, b in zip(one["parameters"], many["parameters"], strict=True):
        assert abs(a["error"] - b["error"]) < 1e-9 and abs(a["std"] - b["std"]) < 1e-9, a["name"]
    v = many["validation"][0]
    assert v["n"] == one["validation"]["n"]
    for key, tol in (("after", 1e-9), ("before", 1e-9), ("before_tool", 1e-6)):
        for stat in ("max", "mean", "rms"):
            assert abs(one["validation"][key][stat] - v[key][stat]) < tol, (key, stat)
    for side in ("inside", "limits"):
        assert abs(one["predicted_std_mm"][side] - many["predicted_std_mm"][side]) < 1e-9
    assert abs(one["adequacy"]["ratio"] - many["fit"]["adequacy"][0]["ratio"]) < 1e-9
    curve_a, curve_b = one["prior"]["curve"], many["prior_curve"]["curve"]
    for a, b in zip(curve_a, curve_b, strict=True):
        assert a["tolerance_factor"] == b["tolerance_factor"]
        assert abs(a["blocked_validation_rms"] - b["blocked_validation_rms"]) < 1e-6
    assert one["verdict"]["helps"] == many["verdict"]["helps"]
