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
    v = doc["parts"]["wires"]["validation"]
    assert v["n"] == 150 and doc["parts"]["wires"]["identify_rows"] == 150
    # the compliance block was identified, with the loads of the payload_kg column
    names = [p["name"] for p in doc["parameters"]]
    assert {"c[2]", "c[3]"} <= set(names)
    c3 = next(p for p in doc["parameters"] if p["name"] == "c[3]")
    deg_per_knm = 180.0 / np.pi * 1000.0  # rad/(N m) -> deg/(kN m), robcal's display unit
    assert abs(c3["error"] / deg_per_knm - 4e-6) < 4 * c3["std"] / deg_per_knm
    # the diagnostics a single file gets
    curve = doc["prior"]
    assert [c["tolerance_factor"] for c in curve["curve"]] == [0.5, 1.0, 2.0, 4.0, None]
    assert all(np.isfinite(c["blocked_validation_rms"]) for c in curve["curve"])
    assert curve["curve_poses"] == 150
    fit = doc["parts"]["wires"]["adequacy"]
    assert fit["ratio"] > 0 and isinstance(fit["explained"], bool)
    variables = [s["variable"] for s in doc["parts"]["wires"]["residual_structure"]]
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
    assert doc["prior"]["noise_factor"] == res.noise
    assert doc["prior"]["noise_mm"] is None  # three instruments, three sigmas
    scale = doc["prior"]["tolerance_scale"]
    assert scale == res.estimate.prior_scale and 0 < scale <= 1
    sigmas = {name: (p["sigma_mm"], p["noise_mm"]) for name, p in doc["parts"].items()}
    assert res.noise is not None and res.noise > 0
    for name, (sigma, noise) in sigmas.items():
        assert noise == pytest.approx(res.noise * sigma), name
    # the one schema: --data's keys, each figure over every part, then each part's own
    from robcal.report.calibration_report import PART_KEYS, RESULT_KEYS

    assert list(doc) == list(RESULT_KEYS) and doc["input"] == "campaign"
    parts = doc["parts"]
    assert list(parts) == ["wires", "bar", "tracker"]
    assert all(list(p)[: len(PART_KEYS)] == list(PART_KEYS) for p in parts.values())
    each = [p["validation"] for p in parts.values()]
    assert doc["validation"]["n"] == sum(v["n"] for v in each) == len(
        [r for v in each for r in v["rows"]])  # fmt: skip
    pooled = sum(v["n"] * v["after"]["rms"] ** 2 for v in each) / doc["validation"]["n"]
    assert doc["validation"]["after"]["rms"] == pytest.approx(np.sqrt(pooled), rel=1e-12)
    assert doc["baselines"]["nominal_tool"] == doc["validation"]["before_tool"]
    ratios = [(p["adequacy"]["ratio"], p["adequacy"]["sigma"]) for p in parts.values()]
    assert min(r for r, _ in ratios) <= doc["adequacy"]["ratio"] <= max(r for r, _ in ratios)
    assert doc["measurements"] == "distance, length, position"
    assert doc["n_poses"] == sum(p["n_poses"] for p in parts.values())
    assert doc["calibration_rows"] == [r for p in parts.values() for r in p["calibration_rows"]]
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


def _tree(doc: object, path: str = "") -> dict[str, str]:
    """Every key path of a JSON document and its value's type (a list's items as ``[]``)."""
    out = {path: type(doc).__name__}
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.update(_tree(v, f"{path}.{k}" if path else k))
    elif isinstance(doc, list):
        for v in doc:
            out.update(_tree(v, f"{path}[]"))
    return out


def _leaves(doc: object, path: str = "") -> dict[str, object]:
    """Every leaf of a JSON document by its path (list items by index)."""
    if isinstance(doc, dict):
        return {k2: v2 for k, v in doc.items()
                for k2, v2 in _leaves(v, f"{path}.{k}" if path else k).items()}  # fmt: skip
    if isinstance(doc, list):
        return {k2: v2 for i, v in enumerate(doc) for k2, v2 in _leaves(v, f"{path}[{i}]").items()}
    return {path: doc}


#: Leaves a one-part campaign and ``--data`` state differently by design: where the input came
#: from, the split's words, the wall time.
WORDED = ("input", "data", "split", "validation.kind", "fit.wall_s", "parts.data.file",
          "parts.data.validation.kind")  # fmt: skip


@pytest.mark.slow
def test_a_one_part_campaign_is_the_file_through_data(tmp_path: Path) -> None:
    """One result.json schema: a one-part campaign writes the keys and types ``--data`` writes
    (the file as the one entry of ``parts``; the validation tail and the likely causes empty,
    which a campaign does not look for yet), and every figure of both agrees to
    1e-9: parameters and std, the validation of all three models, the prior-strength curve and
    its baseline, adequacy, residual structure, predicted accuracy, effective readings, the
    runs the residual was searched for (``segments``: none found in either). Both
    run the streamed solver (the default ``--solver``)."""
    from robcal.calibration import calibrate
    from robcal.io import load_robot, read_dataset
    from robcal.report.calibration_report import RESULT_KEYS, result_to_dict

    data = _simulated(tmp_path)
    (tmp_path / "c.yaml").write_text(f"parts:\n  - {{name: data, instrument: drawwire, "
                                     f"file: {data}}}\n")  # fmt: skip
    robot = load_robot("er20_c10")
    one = result_to_dict(calibrate(robot, read_dataset(data, 6), CalibrationOptions()))
    many = campaign_to_dict(calibrate_campaign(robot, load_campaign(tmp_path / "c.yaml")))
    assert list(one) == list(many) == list(RESULT_KEYS)
    assert {k: type(v) for k, v in one.items()} == {k: type(v) for k, v in many.items()}
    a, b = _tree(one), _tree(many)
    # what a campaign does not look for yet (robcal.handout judges a single file): the
    # validation tail, the likely causes of a poor fit
    nullable = ("verdict.tail", "verdict.causes")
    a = {k: v for k, v in a.items() if not k.startswith(nullable)}
    b = {k: v for k, v in b.items() if not k.startswith(nullable)}
    assert a == b
    assert many["segments"] is not None and not many["segments"]["applied"]
    assert many["verdict"]["tail"] is None
    assert many["verdict"]["causes"] == []
    x, y = _leaves(one), _leaves(many)
    x = {k: v for k, v in x.items() if not k.startswith(nullable)}
    y = {k: v for k, v in y.items() if not k.startswith(nullable)}
    assert set(x) == set(y)
    checked = 0
    for key in sorted(x):
        if key in WORDED or key.startswith("warnings"):
            continue
        u, v = x[key], y[key]
        if isinstance(u, float) and isinstance(v, float):
            assert abs(u - v) < 1e-9 or (np.isnan(u) and np.isnan(v)), (key, u, v)
            checked += 1
        else:
            assert u == v, (key, u, v)
    assert checked > 200  # parameters, std, validation, curve, structure, joint usage, ...
    # the file's notes, the part named (the warnings' other sentences are worded by each path)
    assert many["warnings"][0] == f"part 'data': {one['warnings'][0]}"
    assert one["verdict"]["helps"] and len(one["prior"]["curve"]) == 5
