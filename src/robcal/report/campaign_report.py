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
from robcal.calibration import PriorSummary, Validation
from robcal.campaign import ERROR_KIND, CampaignResult, Part
from robcal.io.robot_file import robot_to_yaml
from robcal.io.urdf import write_urdf
from robcal.outputs import output_dir
from robcal.pipeline.parts import ONE_FILE
from robcal.report import interactive, plots
from robcal.report.calibration_report import (
    PART_KEYS,
    REPORT_STYLE,
    RESULT_KEYS,
    TOLERANCE_SCALE_NOTE,
    UNITS_NOTE,
    adequacy_dict,
    curve_table,
    effective_dict,
    identifiability_dict,
    img_tag,
    in_order,
    interactive_divs,
    joint_usage_list,
    parameters_list,
    positions_dict,
    predicted_sentence,
    prior_dict,
    rms,
    structure_list,
    validation_dict,
    verdict_dict,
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


def _asked_runs(res: CampaignResult, p: Part) -> dict[str, Any] | None:
    """A draw-wire or tracker-position part's runs as ``segments`` states them (those found
    only, with ``applied`` false, when it asked for none, as for one file), else None."""
    if p.name not in res.segments:
        return None
    return res.segments[p.name].as_dict()


def _part_entry(res: CampaignResult, p: Part) -> dict[str, Any]:
    """One part's section of ``parts`` (:data:`PART_KEYS`): its file and sigma, its rows, its
    validation and verdict (None when it only identifies), how the fit explains it (None when
    it only validates)."""
    rows = res.rows.get(p.name)
    pv = next((v for v in res.validations if v.name == p.name), None)
    fit = next((f for f in res.fits if f.name == p.name), None)
    entry: dict[str, Any] = {
        "instrument": p.instrument,
        "file": str(p.file),
        "use": p.use,
        "sigma_mm": p.sigma,
        "noise_mm": None if res.noise is None else res.noise * p.sigma,
        "measurements": ERROR_KIND[p.instrument],
        "n_poses": 0 if rows is None else rows.n,
        "identify_rows": res.counts[p.name][0],
        "validate_rows": res.counts[p.name][1],
        "stations": [] if rows is None else list(rows.stations),
        "calibration_rows": [] if rows is None else [int(r) for r in rows.identify],
        "dropped_rows": [] if rows is None else list(rows.dropped),
        "validation": None if pv is None else {**validation_dict(pv.validation, pv.kind),
                                               "rows": [int(r) for r in pv.validation.rows]},
        "verdict": None if pv is None else verdict_dict(pv.verdict),
        "adequacy": None if fit is None else adequacy_dict(fit.adequacy, fit.serial),
        "residual_structure": [] if fit is None else structure_list(fit.structure),
        "segments": _asked_runs(res, p),
    }  # fmt: skip
    if pv is not None and pv.orientation is not None:
        entry["orientation_deg"] = {k: s.as_dict() for (_, k), s in zip(MODEL_ROWS, pv.orientation,
                                                                       strict=True)}  # fmt: skip
    return in_order(entry, PART_KEYS)


def _pooled_validation(res: CampaignResult) -> Validation:
    """Every validating part's rows at once (mm: distances, position lengths, bar lengths)."""
    vs = [pv.validation for pv in res.validations]
    kind = vs[0].kind if len(vs) == 1 else "; ".join(v.kind for v in vs)
    return Validation(kind, np.concatenate([v.rows for v in vs]),
                      np.concatenate([v.before for v in vs]), np.concatenate([v.after for v in vs]),
                      np.concatenate([v.tool for v in vs]))  # fmt: skip


def _prior(res: CampaignResult) -> dict[str, Any]:
    """The prior and its curve (an empty curve when none was asked for); the noise level is a
    factor on each part's sigma, in mm when the identifying parts state one sigma."""
    prior = res.prior or PriorSummary(res.options.prior, res.noise, ())
    ident = [p for p in res.campaign.parts if res.counts[p.name][0]]
    sigmas = {p.sigma for p in ident}
    mm = None if res.noise is None or len(sigmas) != 1 else res.noise * sigmas.pop()
    of = sum(r.n - len(r.dropped) for name, r in res.rows.items() if res.counts[name][0])
    return {**prior_dict(prior, of, mm, res.noise), **effective_dict(res.effective),
            "tolerance_scale": res.estimate.prior_scale,
            "tolerance_scale_note": TOLERANCE_SCALE_NOTE}  # fmt: skip


def _trust(res: CampaignResult) -> dict[str, Any]:
    """What the result can be trusted for: the keys :func:`result_to_dict` has."""
    pooled = res.pooled
    assert pooled is not None
    return {
        "tolerances": {p["name"]: p["tolerance"] for p in parameters_list(res.parameters)},
        "prior": _prior(res),
        "determined": {d.name: d.status for d in res.determination},
        "determination_sentence": res.sentence,
        "implausible": [x.name for x in res.implausible],
        "implausible_details": [
            {"name": x.name, "factor": x.factor, "sentence": x.sentence} for x in res.implausible
        ],
        "joint_usage": joint_usage_list(res.joints),
        "adequacy": adequacy_dict(pooled.adequacy, pooled.serial),
        "residual_structure": structure_list(pooled.structure),
        "predicted_std_mm": None
        if res.outside is None
        else {"inside": res.outside.inside, "limits": res.outside.limits},
    }


def _verdict(res: CampaignResult) -> dict[str, Any]:
    """The campaign's verdict (every validating part helps) with the hand-out keys."""
    n = len(res.implausible)
    refusals = [f"{n} change(s) beyond 3 tolerances: no built robot is that far from its "
                "drawing"] if n else []  # fmt: skip
    return {**verdict_dict(res.verdict), "model_written_without_force": res.verdict.helps and not n,
            "refusals": refusals, "causes": [], "positions": positions_dict(res.positions),
            "tail": None}  # fmt: skip


def campaign_to_dict(res: CampaignResult) -> dict[str, Any]:
    """A JSON-ready summary: :data:`~robcal.report.calibration_report.RESULT_KEYS`, each figure
    over every part (pooled), then each part's under ``parts``. Lengths in mm, angles in deg,
    rows as numbered in each file (``calibration_rows`` and ``dropped_rows`` part after part)."""
    v = _pooled_validation(res)
    parts = res.campaign.parts
    pooled = res.pooled
    assert pooled is not None
    rows = [res.rows[p.name] for p in parts if p.name in res.rows]
    doc = {
        "robcal_version": __version__,
        "input": "data" if res.campaign.description == ONE_FILE else "campaign",
        "data": res.campaign.path,
        "robot": res.nominal.name,
        "method": res.options.method,
        "measurements": ", ".join(dict.fromkeys(ERROR_KIND[p.instrument] for p in parts)),
        "units": UNITS_NOTE,
        "n_poses": sum(r.n for r in rows),
        "stations": list(dict.fromkeys(s for r in rows for s in r.stations)),
        "calibration_rows": [int(i) for r in rows for i in r.identify],
        "identifiability": identifiability_dict(res.report),
        "fit": {"rms_before": rms(pooled.before), "rms_after": rms(pooled.after),
                "iterations": res.estimate.iterations, "converged": res.estimate.converged,
                "wall_s": res.estimate.wall_s},
        "validation": validation_dict(v, ", ".join(dict.fromkeys(p.kind
                                                                 for p in res.validations))),
        "split": v.kind,
        "verdict": _verdict(res),
        "baselines": {"nominal": v.stats_before.as_dict(), "nominal_tool": v.stats_tool.as_dict()},
        "parameters": parameters_list(res.parameters),
        **_trust(res),
        "correlations": [{"a": a, "b": b, "rho": rho} for a, b, rho in res.correlations],
        "suspected_outliers": [
            {"part": o.part, "row": o.suspect.row, "reason": o.suspect.reason} for o in res.outliers
        ],
        "tcp_contradictions": [],
        "dropped_rows": [i for r in rows for i in r.dropped],
        "segments": _asked_runs(res, parts[0]) if len(parts) == 1 else None,
        "warnings": res.warnings,
        "parts": {p.name: _part_entry(res, p) for p in parts},
    }  # fmt: skip
    return in_order(doc, RESULT_KEYS)


def headline(d: dict[str, Any]) -> str:
    """The verdict in one sentence."""
    if d["verdict"]["helps"]:
        cells = "; ".join(
            f"{name} {v['after']['rms']:.4f} mm RMS {v['error']} error against "
            f"{v['before_tool']['rms']:.4f} mm tool-fitted"
            for name, v in _validating(d)
        )
        return f"The calibration helps on every part that validates ({cells})."
    return f"The fit did not help: {d['verdict']['reason']}."


def _validating(d: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """(name, validation) of every part of :func:`campaign_to_dict` that validates."""
    return [(name, p["validation"]) for name, p in d["parts"].items() if p["validation"]]


def _identifying(d: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """(name, part) of every part of :func:`campaign_to_dict` the fit explains."""
    return [(name, p) for name, p in d["parts"].items() if p["adequacy"]]


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                   for row in rows)  # fmt: skip
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _figures_html(figures: dict[str, Path], divs: dict[str, str]) -> str:
    """The figures (caption -> PNG), each interactive where ``divs`` (PNG stem -> div) has it."""
    if not figures:
        return ""
    body = "".join(interactive.figure_block(p.stem, k, img_tag(p, k), divs.get(p.stem))
                   for k, p in figures.items())  # fmt: skip
    return f"<h2>Figures</h2>{body}"


def _trust_html(d: dict[str, Any]) -> str:
    """The prior-strength curve, each fit's residual structure and the predicted accuracy."""
    e = html.escape
    out = []
    if d["prior"]["curve"]:
        out.append("<h2>Prior strength</h2><p>Blocked 5-fold validation RMS with the "
                   "tolerances scaled.</p>" + curve_table(d["prior"]))  # fmt: skip
    structure = _table(
        ["Identifying part", "Residual against", "Correlation", "Share explained by the trend"],
        [[name, s["variable"], f"{s['correlation']:+.2f}", f"{100 * s['trend_share']:.0f}%"]
         for name, p in _identifying(d) for s in p["residual_structure"]],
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


def campaign_html(
    res: CampaignResult, figures: dict[str, Path] | None = None, divs: dict[str, str] | None = None
) -> str:
    """The self-contained HTML report, with ``figures`` (caption -> PNG) embedded, each shown
    as its interactive figure where ``divs`` (PNG stem -> ``<div>``) has one (plotly.js inline
    once: the page fetches nothing)."""
    d = campaign_to_dict(res)
    divs = divs or {}
    e = html.escape
    when = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = _table(
        ["Part", "Instrument", "File", "Sigma (mm)", "Identify rows", "Validate rows",
         "Runs (new run from row: step)"],
        [[name, p["instrument"], p["file"], f"{p['sigma_mm']:g}", str(p["identify_rows"]),
          str(p["validate_rows"]), _runs_cell(p["segments"])] for name, p in d["parts"].items()],
    )  # fmt: skip
    rows = []
    for name, v in _validating(d):
        verdict = d["parts"][name]["verdict"]
        for label, key in MODEL_ROWS:
            rows.append([name, f"{v['error']} ({v['n']} rows)", label,
                         *(f"{v[key][k]:.4f}" for k in ("max", "mean", "rms"))])  # fmt: skip
        rows.append([name, "", "verdict", "helps" if verdict["helps"] else
                     "does not help", f"p = {verdict['sign_test_p']:.2g}", ""])  # fmt: skip
    validation = _table(["Part", "Error", "Model", "Max (mm)", "Mean (mm)", "RMS (mm)"], rows)
    fits = _table(
        ["Identifying part", "Instrument", "Residual RMS (mm)", "Stated sigma (mm)", "Ratio"],
        [[name, p["instrument"], f"{p['adequacy']['residual_rms']:.4g}",
          f"{p['adequacy']['sigma']:g}", f"{p['adequacy']['ratio']:.1f}"]
         for name, p in _identifying(d)],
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
<style>{REPORT_STYLE}</style>{interactive.plotly_script() if divs else ""}</head><body>
<h1>Calibration of {e(d["robot"])} from a campaign</h1>
<p>Campaign <code>{e(d["data"])}</code>. Method <b>{e(d["method"])}</b>, prior
{e(d["prior"]["kind"])}. robcal {e(d["robcal_version"])}, {when}. Lengths in mm, angles in
degrees.</p>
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
{_figures_html(figures or {}, divs)}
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


def campaign_interactive(res: CampaignResult) -> dict[str, Any]:
    """The campaign's interactive (plotly) figures, by the stem of the PNG each stands for
    (:func:`campaign_figures`): each identifying part's residual structure and a contact
    part's 3D view (its planes as surfaces, its sockets marked; hover: the file row)."""
    out: dict[str, Any] = {}
    for f in res.fits:
        name = _slug(f.name)
        out[f"residual_structure_{name}"] = interactive.structure_figure(
            f.structure, ERROR_KIND[f.instrument]
        )
        if f.contact is not None:
            model, points, label, axes = f.contact
            rows = f.variables.get("row order", (None, ""))[0]
            view = interactive.contact_figure(model, points, label, axes=axes, rows=rows)
            out[f"contact_3d_{name}"] = view
    return out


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
        divs = interactive_divs(campaign_interactive(res))
        report_path.write_text(campaign_html(res, figures, divs), encoding="utf-8")
        files["report"] = report_path
    return {k: final / p.name for k, p in files.items()}


def _json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
