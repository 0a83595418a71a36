"""What ``robcal calibrate --campaign`` writes: the calibrated model (YAML, URDF), result.json and
a short self-contained report.html with every part's validation."""

from __future__ import annotations

import datetime as dt
import html
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from robcal import __version__
from robcal.campaign import ERROR_KIND, CampaignResult, PartValidation
from robcal.io.robot_file import robot_to_yaml
from robcal.io.urdf import write_urdf
from robcal.outputs import output_dir
from robcal.report import plots
from robcal.report.calibration_report import (
    REPORT_STYLE,
    curve_table,
    img_tag,
    parameters_list,
    predicted_sentence,
    prior_dict,
    structure_list,
)

#: Every file :func:`write_campaign` writes: a folder holding any of them holds earlier results.
CAMPAIGN_FILES: tuple[str, ...] = (
    "calibrated_robot.yaml",
    "calibrated_robot.urdf",
    "result.json",
    "report.html",
)
#: The three models of a part's validation, as the table and the report name them.
MODEL_ROWS = (
    ("nominal, instruments fitted", "before"),
    ("nominal, instruments and tool point fitted", "before_tool"),
    ("calibrated", "after"),
)


def part_dict(pv: PartValidation) -> dict[str, Any]:
    """One part's validation: its error statistics (mm) under the three models, the reduction
    against the tool-fitted baseline and the verdict."""
    v = pv.validation
    out: dict[str, Any] = {
        "name": pv.name,
        "instrument": pv.instrument,
        "error": pv.kind,
        "n": int(v.rows.size),
        "rows": [int(r) for r in v.rows],
        "before": v.stats_before.as_dict(),
        "before_tool": v.stats_tool.as_dict(),
        "after": v.stats_after.as_dict(),
        "rms_reduction": v.reduction,
        "rms_reduction_nominal": v.reduction_nominal,
        "verdict": {"helps": pv.verdict.helps, "reason": pv.verdict.reason,
                    "sign_test_p": pv.verdict.p, "share_closer": pv.verdict.better},
    }  # fmt: skip
    if pv.orientation is not None:
        out["orientation_deg"] = {k: s.as_dict() for (_, k), s in zip(MODEL_ROWS, pv.orientation,
                                                                     strict=True)}  # fmt: skip
    return out


def campaign_to_dict(res: CampaignResult) -> dict[str, Any]:
    """A JSON-ready summary. Lengths in mm, angles in deg, rows as numbered in each file."""
    r = res.report
    return {
        "robcal_version": __version__,
        "campaign": res.campaign.path,
        "robot": res.nominal.name,
        "method": res.options.method,
        "prior": res.options.prior,
        "noise_factor": res.noise,
        "tolerance_scale": res.estimate.prior_scale,
        "noise_note": "the prior's noise level as a factor on each part's stated sigma (each "
        "part's noise_mm); null without a prior",
        "units": "each parameter in the unit its row states (lengths mm, angles deg, scales 1); "
        "rows as numbered in each data file (header = 1)",
        "parts": [
            {
                "name": p.name,
                "instrument": p.instrument,
                "file": str(p.file),
                "use": p.use,
                "sigma_mm": p.sigma,
                "noise_mm": None if res.noise is None else res.noise * p.sigma,
                "identify_rows": res.counts[p.name][0],
                "validate_rows": res.counts[p.name][1],
                "segments": res.segments[p.name].as_dict() if p.name in res.segments else None,
            }
            for p in res.campaign.parts
        ],
        "identifiability": {
            "candidates": list(r.candidates),
            "rank": r.rank,
            "chosen": list(r.chosen),
            "condition_number": r.condition_number,
            "singular_values": r.singular_values.tolist(),
            "eliminated": [{"name": e.name, "reason": e.reason} for e in r.eliminated],
        },
        "fit": {
            "iterations": res.estimate.iterations,
            "converged": res.estimate.converged,
            "residual_rms_mm": {f.name: f.adequacy.residual_rms for f in res.fits},
            "adequacy": [
                {
                    "parts": f.name,
                    "instrument": f.instrument,
                    "residual_rms": f.adequacy.residual_rms,
                    "sigma": f.adequacy.sigma,
                    "ratio": f.adequacy.ratio,
                    "explained": f.adequacy.explained,
                    "serial_correlation": f.serial,
                    "residual_structure": structure_list(f.structure),
                }
                for f in res.fits
            ],
        },
        "prior_curve": None if res.prior is None else _campaign_prior(res),
        "predicted_std_mm": None
        if res.outside is None
        else {"inside": res.outside.inside, "limits": res.outside.limits},
        "validation": [part_dict(v) for v in res.validations],
        "verdict": {
            "helps": res.verdict.helps,
            "reason": res.verdict.reason,
            "sign_test_p": res.verdict.p,
            "share_closer": res.verdict.better,
        },
        "parameters": parameters_list(res.parameters),
        "suspected_outliers": [
            {"part": o.part, "row": o.suspect.row, "reason": o.suspect.reason} for o in res.outliers
        ],
        "implausible": [x.name for x in res.implausible],
        "implausible_details": [
            {"name": x.name, "factor": x.factor, "sentence": x.sentence} for x in res.implausible
        ],
        "determination_sentence": res.sentence,
        "correlations": [{"a": a, "b": b, "rho": rho} for a, b, rho in res.correlations],
        "warnings": res.warnings,
    }


def _campaign_prior(res: CampaignResult) -> dict[str, Any]:
    """:func:`prior_dict` with the campaign's noise level stated as the factor it is."""
    assert res.prior is not None
    out = prior_dict(res.prior, sum(i for i, _ in res.counts.values()))
    out["noise_factor"] = out.pop("noise_mm")
    return out


def headline(d: dict[str, Any]) -> str:
    """The verdict in one sentence."""
    if d["verdict"]["helps"]:
        cells = "; ".join(
            f"{v['name']} {v['after']['rms']:.4f} mm RMS {v['error']} error against "
            f"{v['before_tool']['rms']:.4f} mm tool-fitted"
            for v in d["validation"]
        )
        return f"The calibration helps on every part that validates ({cells})."
    return f"The fit did not help: {d['verdict']['reason']}."


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                   for row in rows)  # fmt: skip
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _figures_html(figures: dict[str, Path]) -> str:
    if not figures:
        return ""
    e = html.escape
    body = "".join(f"<figure>{img_tag(p, k)}<figcaption>{e(k)}</figcaption></figure>"
                   for k, p in figures.items())  # fmt: skip
    return f"<h2>Figures</h2>{body}"


def _trust_html(d: dict[str, Any]) -> str:
    """The prior-strength curve, each fit's residual structure and the predicted accuracy."""
    e = html.escape
    out = []
    if d["prior_curve"] is not None:
        out.append("<h2>Prior strength</h2><p>Blocked 5-fold validation RMS with the "
                   "tolerances scaled.</p>" + curve_table(d["prior_curve"]))  # fmt: skip
    structure = _table(
        ["Identifying parts", "Residual against", "Correlation", "Share explained by the trend"],
        [[a["parts"], s["variable"], f"{s['correlation']:+.2f}", f"{100 * s['trend_share']:.0f}%"]
         for a in d["fit"]["adequacy"] for s in a["residual_structure"]],
    )  # fmt: skip
    out.append(f"<h2>Residual structure</h2>{structure}")
    if d["suspected_outliers"]:
        items = "".join(f"<li>part {e(o['part'])}, row {o['row']}: {e(o['reason'])}</li>"
                        for o in d["suspected_outliers"])  # fmt: skip
        out.append(f"<h2>Suspected outliers</h2><ul>{items}</ul>")
    if d["predicted_std_mm"] is not None:
        out.append("<h2>Accuracy outside the data</h2>"
                   f"<p>{e(predicted_sentence(d['predicted_std_mm']))}</p>")  # fmt: skip
    return "\n".join(out)


def _runs_cell(runs: dict[str, Any] | None) -> str:
    """A part's runs (``segments``): each later run's first file row and step (mm)."""
    if not runs:
        return ""
    if not runs["applied"]:
        return "none found"
    how = "found" if runs["method"] == "auto" else "given"
    return f"{how}: " + ", ".join(
        f"{r}: {s:+.4g} mm" for r, s in zip(runs["rows"], runs["steps_mm"], strict=True)
    )


def campaign_html(res: CampaignResult, figures: dict[str, Path] | None = None) -> str:
    """The self-contained HTML report, with ``figures`` (caption -> PNG) embedded."""
    d = campaign_to_dict(res)
    e = html.escape
    when = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = _table(
        ["Part", "Instrument", "File", "Sigma (mm)", "Identify rows", "Validate rows",
         "Runs (new run from row: step)"],
        [[p["name"], p["instrument"], p["file"], f"{p['sigma_mm']:g}", str(p["identify_rows"]),
          str(p["validate_rows"]), _runs_cell(p["segments"])] for p in d["parts"]],
    )  # fmt: skip
    rows = []
    for v in d["validation"]:
        for label, key in MODEL_ROWS:
            rows.append([v["name"], f"{v['error']} ({v['n']} rows)", label,
                         *(f"{v[key][k]:.4f}" for k in ("max", "mean", "rms"))])  # fmt: skip
        rows.append([v["name"], "", "verdict", "helps" if v["verdict"]["helps"] else
                     "does not help", f"p = {v['verdict']['sign_test_p']:.2g}", ""])  # fmt: skip
    validation = _table(["Part", "Error", "Model", "Max (mm)", "Mean (mm)", "RMS (mm)"], rows)
    fits = _table(
        ["Identifying parts", "Instrument", "Residual RMS (mm)", "Stated sigma (mm)", "Ratio"],
        [[a["parts"], a["instrument"], f"{a['residual_rms']:.4g}", f"{a['sigma']:g}",
          f"{a['ratio']:.1f}"] for a in d["fit"]["adequacy"]],
    )  # fmt: skip
    params = _table(
        ["Parameter", "Unit", "Nominal or start", "Identified error", "Std", "Tolerance", "Data"],
        [[p["name"], p["unit"], f"{p['nominal']:.6g}", f"{p['error']:+.5f}", f"{p['std']:.5f}",
          "free" if p["tolerance"] is None else f"{p['tolerance']:.3g}",
          p["determined"].replace("_", " ")] for p in d["parameters"]],
    )  # fmt: skip
    eliminated = "".join(f"<li>{e(x['reason'])}</li>" for x in d["identifiability"]["eliminated"])
    warn = "".join(f"<li>{e(w)}</li>" for w in d["warnings"]) or "<li>none</li>"
    idf = d["identifiability"]
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robcal campaign report: {e(d["robot"])}</title>
<style>{REPORT_STYLE}</style></head><body>
<h1>Calibration of {e(d["robot"])} from a campaign</h1>
<p>Campaign <code>{e(d["campaign"])}</code>. Method <b>{e(d["method"])}</b>, prior
{e(d["prior"])}. robcal {e(d["robcal_version"])}, {when}. Lengths in mm, angles in degrees.</p>
<p class="verdict{"" if d["verdict"]["helps"] else " bad"}">{e(headline(d))}</p>
<h2>Parts</h2>{parts}
<h2>Validation</h2><p>Each part's validation rows, under the nominal robot with the instruments
fitted, with the instruments and the tool point fitted, and calibrated (a position's error is its
length). The verdict is a one-sided sign test against the better baseline.</p>{validation}
<h2>Fit</h2>{fits}
<h2>Identifiability</h2><p>Rank {idf["rank"]} of {len(idf["candidates"])} candidate parameters;
condition number of the identified subset {idf["condition_number"]:.1f}. Left out:</p>
<ul>{eliminated}</ul>
<h2>What the data determine</h2>
<p>{e(d["determination_sentence"] or "Every identified parameter is determined by the data.")}</p>
<h2>Identified parameters</h2>{params}
{_trust_html(d)}
<h2>Warnings</h2><ul>{warn}</ul>
{_figures_html(figures or {})}
</body></html>
"""


def _slug(name: str) -> str:
    """A part's name as a file-name piece (letters, digits, ``-`` and ``_`` kept)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_") or "part"


def campaign_figures(res: CampaignResult, out: Path) -> dict[str, Path]:
    """The campaign's plots in ``out``, by caption: each validating part's error histograms
    and errors per row, the singular values, each identifying instrument's residual
    structure, and the predicted position error inside the campaign and over the limits."""
    figures: dict[str, Path] = {}
    for pv in res.validations:
        v, kind, name = pv.validation, pv.kind, _slug(pv.name)
        quantity = "position" if kind == "position" else "distance"
        caption = f"Part {pv.name}: validation {kind} errors before and after"
        path = out / f"validation_{name}.png"
        figures[caption] = plots.validation_histograms(v.before, v.after, path, quantity)
        caption = f"Part {pv.name}: validation error per row{plots.sample_note(v.rows.size)}"
        path = out / f"error_per_row_{name}.png"
        figures[caption] = plots.error_per_pose(v.rows, v.before, v.after, path, kind)
    r = res.report
    path = out / "singular_values.png"
    figures["Singular values of the scaled Jacobian"] = plots.singular_values(
        r.singular_values, r.rank, r.rtol, path
    )
    for f in res.fits:
        caption = (
            f"Residual structure of the {f.name} fit: its residual against each joint, the "
            "reading and the row order"
        )
        path = out / f"residual_structure_{_slug(f.name)}.png"
        figures[caption] = plots.residual_structure(f.structure, path, ERROR_KIND[f.instrument])
        if f.contact is not None:
            what = "planes" if f.instrument == "plane" else "sockets"
            caption = f"The {f.name} part in 3D: calibrated tool points and the identified {what}"
            path = out / f"contact_3d_{_slug(f.name)}.png"
            model, points, label, axes = f.contact
            figures[caption] = plots.contact_3d(model, points, label, path, axes=axes)
    if res.outside is not None:
        caption = "Predicted 1-sigma position error inside the campaign and over the joint limits"
        o = res.outside
        path = out / "predicted_error.png"
        figures[caption] = plots.predicted_error(o.inside_per_pose, o.limits_per_pose, path)
    return figures


def write_campaign(
    res: CampaignResult, out_dir: str | Path, force: bool = False
) -> dict[str, Path]:
    """Write the outputs into ``out_dir``, all or nothing (:func:`robcal.outputs.output_dir`);
    the calibrated model only when the fit helped and no change is implausible, or ``force``.
    Returns the final paths."""
    final = Path(out_dir)
    files: dict[str, Path] = {}
    with output_dir(final, force, CAMPAIGN_FILES) as out:
        if (res.verdict.helps and not res.implausible) or force:
            robot_path = out / "calibrated_robot.yaml"
            robot_path.write_text(robot_to_yaml(res.calibrated, "calibrated by robcal"),
                                  encoding="utf-8")  # fmt: skip
            files["robot"] = robot_path
            files["urdf"] = write_urdf(res.calibrated, out / "calibrated_robot.urdf")
        figures = campaign_figures(res, out)
        files.update({f"figure{i}": f for i, f in enumerate(figures.values())})
        doc = campaign_to_dict(res)
        result_path = out / "result.json"
        result_path.write_text(json.dumps(doc, indent=2, default=_json), encoding="utf-8")
        files["result"] = result_path
        report_path = out / "report.html"
        report_path.write_text(campaign_html(res, figures), encoding="utf-8")
        files["report"] = report_path
    return {k: final / p.name for k, p in files.items()}


def _json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
