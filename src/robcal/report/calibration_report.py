"""What ``robcal calibrate`` writes: calibrated model (YAML, URDF), result.json, plots, report.html.

The HTML report is one self-contained file that can be mailed or archived on its own and works
offline: the figures embedded as base64 PNG, the 3D view and the residual structure also as
interactive plotly figures with plotly.js inline (:mod:`robcal.report.interactive`).
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robcal import __version__
from robcal.adequacy import Adequacy, PositionGain, Structure
from robcal.assessment import JointUse
from robcal.calibration import CalibrationResult, ParameterRow, PriorSummary, Validation, Verdict
from robcal.effective import EffectiveCount
from robcal.identifiability import IdentifiabilityReport
from robcal.io.robot_file import robot_to_yaml
from robcal.io.urdf import write_urdf
from robcal.outputs import output_dir
from robcal.report import interactive, plots
from robcal.units import display_unit, to_display


def parameters_list(rows: Sequence[ParameterRow]) -> list[dict[str, Any]]:
    """The identified parameters as the JSON lists them, in display units (mm, deg)."""
    return [
        {
            "name": p.name,
            "unit": display_unit(p.unit),
            "nominal": to_display(p.nominal, p.unit),
            "error": to_display(p.error, p.unit),
            "std": to_display(p.std, p.unit),
            "tolerance": None if p.tolerance is None else to_display(p.tolerance, p.unit),
            "determined": p.status,
        }
        for p in rows
    ]


#: The top-level keys of every ``result.json`` (``calibrate --data`` and ``--campaign``), in
#: order: one schema (docs/DESIGN.md, "One result.json"). A campaign of several parts states
#: each figure pooled over its parts here and part by part under ``parts``.
RESULT_KEYS: tuple[str, ...] = (
    "robcal_version", "input", "data", "robot", "method", "measurements", "units", "n_poses",
    "stations", "calibration_rows", "identifiability", "fit", "validation", "split", "verdict",
    "baselines", "parameters", "tolerances", "prior", "determined", "determination_sentence",
    "implausible", "implausible_details", "joint_usage", "adequacy", "residual_structure",
    "predicted_std_mm", "correlations", "suspected_outliers", "tcp_contradictions",
    "dropped_rows", "segments", "warnings", "parts",
)  # fmt: skip
#: The keys of each entry of ``parts`` (a 6D part adds ``orientation_deg``).
PART_KEYS: tuple[str, ...] = (
    "instrument", "file", "use", "sigma_mm", "noise_mm", "measurements", "n_poses",
    "identify_rows", "validate_rows", "stations", "calibration_rows", "dropped_rows",
    "validation", "verdict", "adequacy", "residual_structure", "segments",
)  # fmt: skip
UNITS_NOTE = ("each parameter in the unit its row states (lengths mm, angles deg, scales 1); "
              "rows as numbered in each data file (header = 1)")  # fmt: skip


def in_order(doc: dict[str, Any], keys: Sequence[str]) -> dict[str, Any]:
    """``doc`` with ``keys`` first, in their order; refuses a key missing (one schema)."""
    missing = [k for k in keys if k not in doc]
    if missing:
        raise KeyError(f"result.json lacks {missing}")
    return {**{k: doc[k] for k in keys}, **{k: v for k, v in doc.items() if k not in keys}}


def validation_dict(v: Validation, error: str) -> dict[str, Any]:
    """A validation's figures: error statistics (mm) of the three models, the reductions."""
    return {
        "kind": v.kind,
        "error": error,
        "n": int(v.rows.size),
        "before": v.stats_before.as_dict(),
        "before_tool": v.stats_tool.as_dict(),
        "after": v.stats_after.as_dict(),
        "rms_reduction": v.reduction,
        "rms_reduction_against": "nominal_tool",
        "rms_reduction_nominal": v.reduction_nominal,
    }


def verdict_dict(v: Verdict) -> dict[str, Any]:
    """The sign test's verdict against the better baseline."""
    return {"helps": v.helps, "reason": v.reason, "sign_test_p": v.p,
            "share_of_poses_closer": v.better}  # fmt: skip


def adequacy_dict(a: Adequacy, serial: float) -> dict[str, Any]:
    """The residual RMS (mm) against the stated sigma, and the lag-1 correlation."""
    return {"residual_rms": a.residual_rms, "sigma": a.sigma, "ratio": a.ratio,
            "explained": a.explained, "limit": a.limit,
            "serial_correlation": serial}  # fmt: skip


def rms(values: Any) -> float:
    """The RMS of an array (mm)."""
    return float(np.sqrt(np.mean(np.asarray(values) ** 2)))


def result_to_dict(res: CalibrationResult) -> dict[str, Any]:
    """A JSON-ready summary. Lengths in mm, angles in deg (as in the CLI), rows as in the file:
    :data:`RESULT_KEYS`, the file as the one entry of ``parts`` (what a one-part campaign
    writes)."""
    v = res.validation
    doc = {
        "robcal_version": __version__,
        "input": "data",
        "data": res.dataset.path,
        "robot": res.nominal.name,
        "method": res.options.method,
        "measurements": res.dataset.kind,
        "units": UNITS_NOTE,
        "n_poses": res.dataset.n_poses,
        "stations": list(res.dataset.station_labels),
        "calibration_rows": [int(r) for r in res.calibration_rows],
        "identifiability": identifiability_dict(res.report),
        "fit": {
            "rms_before": rms(res.fit_before),
            "rms_after": rms(res.fit_after),
            "iterations": res.estimate.iterations,
            "converged": res.estimate.converged,
            "wall_s": res.estimate.wall_s,
        },
        "validation": validation_dict(v, res.dataset.kind),
        "split": res.split,
        "verdict": {**verdict_dict(res.verdict), **_handout_dict(res)},
        "baselines": {"nominal": v.stats_before.as_dict(), "nominal_tool": v.stats_tool.as_dict()},
        "parameters": parameters_list(res.parameters),
        **_trust_dict(res),
        "correlations": [{"a": a, "b": b, "rho": r} for a, b, r in res.correlations],
        "suspected_outliers": [{"part": _part_name(res), "row": s.row, "reason": s.reason}
                               for s in res.outliers],
        "tcp_contradictions": [{"part": _part_name(res), "row": s.row, "reason": s.reason}
                               for s in res.tcp_flags],
        "dropped_rows": res.dropped_rows,
        "segments": None if res.segments is None else res.segments.as_dict(),
        "warnings": res.warnings,
        "parts": {_part_name(res): _file_part(res)},
    }  # fmt: skip
    return in_order(doc, RESULT_KEYS)


def identifiability_dict(r: IdentifiabilityReport) -> dict[str, Any]:
    """The identifiability analysis: candidates, rank, the chosen subset, what was left out."""
    return {
        "candidates": list(r.candidates),
        "rank": r.rank,
        "chosen": list(r.chosen),
        "condition_number": r.condition_number,
        "singular_values": r.singular_values.tolist(),
        "eliminated": [{"name": e.name, "reason": e.reason} for e in r.eliminated],
    }


def _part_name(res: CalibrationResult) -> str:
    """The file's name as a part (its stem, as a one-file campaign names it)."""
    return Path(res.dataset.path).stem


def _file_part(res: CalibrationResult) -> dict[str, Any]:
    """The file as a campaign's part: :data:`PART_KEYS`."""
    d, v, t = res.dataset, res.validation, res.trust
    part = {
        "instrument": "drawwire" if d.positions is None else "tracker-position",
        "file": d.path,
        "use": "both",
        "sigma_mm": float(res.model.sigma),
        "noise_mm": res.prior.noise,
        "measurements": d.kind,
        "n_poses": d.n_poses,
        "identify_rows": int(res.calibration_rows.size),
        "validate_rows": int(v.rows.size),
        "stations": list(d.station_labels),
        "calibration_rows": [int(r) for r in res.calibration_rows],
        "dropped_rows": res.dropped_rows,
        "validation": {**validation_dict(v, d.kind), "rows": [int(r) for r in v.rows]},
        "verdict": verdict_dict(res.verdict),
        "adequacy": adequacy_dict(t.adequacy, t.serial),
        "residual_structure": structure_list(t.structure),
        "segments": None if res.segments is None else res.segments.as_dict(),
    }
    return in_order(part, PART_KEYS)


def _handout_dict(res: CalibrationResult) -> dict[str, Any]:
    """The verdict's tail and hand-out keys: whether the model is written without --force,
    the refusals and the likely causes (:mod:`robcal.handout`)."""
    h = res.handout
    if h is None:
        return {"model_written_without_force": res.writes_model, "refusals": [], "causes": [],
                "positions": None, "tail": None}  # fmt: skip
    out: dict[str, Any] = {
        "model_written_without_force": res.writes_model,
        "refusals": list(h.refusals),
        "causes": [{"kind": c.kind, "sentence": c.sentence} for c in h.causes],
    }
    out["positions"] = positions_dict(res.trust.positions)
    out["tail"] = None
    if h.tail is not None:
        t = h.tail
        out["tail"] = {"p95_after": t.p95_after, "p95_baseline": t.p95_baseline,
                       "max_after": t.max_after, "max_baseline": t.max_baseline,
                       "factor": t.factor, "fails": t.fails}  # fmt: skip
    return out


def positions_dict(gain: PositionGain | None) -> dict[str, Any] | None:
    """The predicted position error over the joint limits before and after the campaign."""
    if gain is None:
        return None
    return {
        "prior_mm": gain.prior,
        "posterior_mm": gain.posterior,
        "ratio": gain.ratio,
        "over": "joint limits",
        "note": "predicted 1-sigma position error of the tool point over the joint limits "
        "from the tolerances alone (prior) and after the campaign (posterior), over the "
        "parameters that have a tolerance",
    }


def effective_dict(c: EffectiveCount | None) -> dict[str, Any]:
    """The readings the prior weighed them as: serially correlated ones count as fewer."""
    if c is None:
        return {}
    return {"readings": c.n, "effective_readings": c.n_eff, "lag1_correlation": c.rho1,
            "effective_note": "readings whose residual is correlated along the row order "
            "weigh as effective_readings = readings (1 - rho) / (1 + rho) independent ones "
            "(rho the lag-1 correlation; every reading when rho is within 3 standard errors "
            "of 0)"}  # fmt: skip


def prior_dict(
    prior: PriorSummary, of_poses: int, noise_mm: float | None, noise_factor: float | None
) -> dict[str, Any]:
    """The prior and its prior-strength curve (``of_poses``: the poses the curve could use),
    with the noise level the readings were whitened by, in mm (None for parts of several
    sigmas) and as a factor on the stated sigma."""
    return {
        "kind": prior.kind,
        "noise_mm": noise_mm,
        "noise_factor": noise_factor,
        "noise_note": "the noise level the prior whitened the readings by: noise_mm (null "
        "without a prior, or for parts of different sigmas: see each part's noise_mm), "
        "noise_factor the same as a factor on the stated sigma",
        "curve": [
            {
                "tolerance_factor": f,
                "blocked_validation_rms": rms,
                "converged": f not in prior.unconverged,
            }
            for f, rms in prior.curve
        ],
        "curve_baseline_rms": prior.baseline if np.isfinite(prior.baseline) else None,
        "curve_poses": prior.poses,
        "curve_of_poses": of_poses,
        "curve_note": "blocked 5-fold validation RMS (mm) of LM fits with the tolerances "
        "scaled by tolerance_factor; null: no prior; curve_baseline_rms: the nominal robot "
        "with instruments and tool point fitted, on the same folds; curve_poses: the poses "
        "the curve used, of curve_of_poses (every k-th pose of a longer campaign); converged "
        "false: a fold's fit stopped before converging, so its figure depends on where the "
        "optimizer stopped",
    }


def joint_usage_list(joints: Sequence[JointUse]) -> list[dict[str, Any]]:
    """Each joint's range in the campaign against its limits (deg)."""
    return [
        {
            "joint": u.joint,
            "min_deg": float(np.degrees(u.low)),
            "max_deg": float(np.degrees(u.high)),
            "span_deg": float(np.degrees(u.span)),
            "limit_min_deg": float(np.degrees(u.q_min)),
            "limit_max_deg": float(np.degrees(u.q_max)),
            "share_of_limits": u.fraction,
        }
        for u in joints
    ]


def structure_list(structures: Sequence[Structure]) -> list[dict[str, Any]]:
    """The residual's structure: per variable its correlation and smoothed-trend share."""
    return [
        {
            "variable": s.name,
            "unit": s.unit,
            "correlation": s.correlation,
            "trend_share": s.trend_share,
        }
        for s in structures
    ]


#: What ``prior.tolerance_scale`` is, in every result.json.
TOLERANCE_SCALE_NOTE = (
    "the common factor the data's evidence scaled every tolerance by for the fit (at most 1: "
    "the data may show the robot built better than its tolerances, never worse); the "
    "covariance and the determination are judged against the stated tolerances; null without "
    "a prior"
)


def _trust_dict(res: CalibrationResult) -> dict[str, Any]:
    """The keys of what the result can be trusted for (issue-named, stable)."""
    t = res.trust
    a = t.adequacy
    noise = res.prior.noise
    return {
        "tolerances": {
            p.name: None if p.tolerance is None else to_display(p.tolerance, p.unit)
            for p in res.parameters
        },
        "prior": {
            **prior_dict(
                res.prior,
                res.dataset.n_poses - len(res.dropped_rows),
                noise,
                None if noise is None else noise / float(res.model.sigma),
            ),
            **effective_dict(t.effective),
            "tolerance_scale": res.estimate.prior_scale,
            "tolerance_scale_note": TOLERANCE_SCALE_NOTE,
        },
        "determined": {d.name: d.status for d in t.determination},
        "determination_sentence": t.sentence,
        "implausible": [x.name for x in t.implausible],
        "implausible_details": [
            {"name": x.name, "factor": x.factor, "sentence": x.sentence} for x in t.implausible
        ],
        "joint_usage": joint_usage_list(t.joints),
        "adequacy": adequacy_dict(a, t.serial),
        "residual_structure": structure_list(t.structure),
        "predicted_std_mm": {"inside": t.outside.inside, "limits": t.outside.limits},
    }


#: The validation table's rows: label and key of ``result_to_dict(...)["validation"]``.
BASELINE_ROWS = (
    ("nominal, instruments fitted", "before"),
    ("nominal, instruments and tool point fitted", "before_tool"),
    ("calibrated", "after"),
)


def headline(d: dict[str, Any]) -> str:
    """The one-sentence verdict, against the tool-fitted baseline, with its caveats."""
    v = d["validation"]
    change = 100 * v["rms_reduction"]
    what = f"{change:.0f}% less" if change >= 0 else f"{-change:.0f}% MORE"
    text = (
        f"On {v['n']} poses the fit did not use ({v['kind']}), the calibrated model's "
        f"{d['measurements']} error is {v['after']['rms']:.4f} mm RMS against "
        f"{v['before_tool']['rms']:.4f} mm for the nominal robot with the tool point and "
        f"instruments fitted ({what}; {v['before']['rms']:.4f} mm with only the instruments "
        "fitted)."
    )
    if not d["verdict"]["helps"]:
        text += f" The fit did not help: {d['verdict']['reason']}."
    for refusal in d["verdict"].get("refusals", []):
        text += f" The model is not handed out: {refusal}."
    if d["implausible"]:
        text += f" {len(d['implausible'])} identified change(s) are physically implausible."
    if not d["adequacy"]["explained"]:
        text += " The geometric model does not explain the data to the instrument's accuracy."
    return text


def img_tag(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def instrument_positions(res: CalibrationResult) -> tuple[Any, str]:
    """Where the fitted instruments stand in the robot base frame (mm, shape (k, 3)), and their
    name: every draw-wire anchor, or the laser tracker's origin."""
    return res.model.stands_at()


def validation_index(res: CalibrationResult) -> Any:
    """Each validation pose's index into the data set (``res.validation.rows`` in order)."""
    rows = np.asarray(res.dataset.rows)
    order = np.argsort(rows, kind="stable")
    return order[np.searchsorted(rows[order], res.validation.rows)]


def validation_points(res: CalibrationResult) -> Any:
    """The nominal model's tool points (n, 3) mm at the validation poses, in their order."""
    from robcal.kinematics import tool_points

    return tool_points(res.nominal, res.dataset.q[validation_index(res)])


def interactive_figures(res: CalibrationResult) -> dict[str, Any]:
    """The report's interactive (plotly) figures, by the stem of the PNG each stands for: the
    3D view of the validation poses (hover: file row, joints in deg, errors before and after)
    and the residual structure (:mod:`robcal.report.interactive`)."""
    v = res.validation
    anchors, instrument = instrument_positions(res)
    labels = list(res.dataset.station_labels)
    view = interactive.tool_points_figure(
        validation_points(res), v.rows, np.degrees(res.dataset.q[validation_index(res)]),
        v.before, v.after, anchors, instrument, res.dataset.kind,
        labels if len(labels) == anchors.shape[0] else (),
    )  # fmt: skip
    structure = interactive.structure_figure(res.trust.structure, res.dataset.kind)
    return {"tool_points_3d": view, "residual_structure": structure}


def interactive_divs(figures: dict[str, Any]) -> dict[str, str]:
    """:func:`interactive_figures` as ``<div>`` s (ids ``<stem>_view``), by PNG stem."""
    return {stem: interactive.figure_div(fig, f"{stem}_view", f"{fig.layout.height or 680}px")
            for stem, fig in figures.items()}  # fmt: skip


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _trust_sections(d: dict[str, Any]) -> tuple[str, str, str, str, str]:
    """The report's trust parts, from :func:`result_to_dict`: the joint-range table, the prior
    curve, the adequacy sentence, the residual-structure table and the predicted accuracy."""
    joints = _table(
        ["Joint", "Campaign min (deg)", "max (deg)", "Span (deg)", "Limits (deg)", "Share"],
        [[str(u["joint"]), f"{u['min_deg']:.1f}", f"{u['max_deg']:.1f}", f"{u['span_deg']:.1f}",
          f"{u['limit_min_deg']:.0f} .. {u['limit_max_deg']:.0f}",
          f"{100 * u['share_of_limits']:.0f}%"] for u in d["joint_usage"]],
    )  # fmt: skip
    curve = curve_table(d["prior"])
    a = d["adequacy"]
    adequacy = (
        f"Residual RMS {a['residual_rms']:.4g} mm, {a['ratio']:.1f}x the stated accuracy of one "
        f"reading ({a['sigma']:g} mm): "
        + ("the geometric model explains the data." if a["explained"] else
           "the geometric model does NOT explain the data; see the residual-structure plots.")
    )  # fmt: skip
    structure = _table(
        ["Residual against", "Correlation", "Share explained by the trend"],
        [[s["variable"], f"{s['correlation']:+.2f}", f"{100 * s['trend_share']:.0f}%"]
         for s in d["residual_structure"]],
    )  # fmt: skip
    return joints, curve, adequacy, structure, predicted_sentence(d["predicted_std_mm"])


def curve_table(prior: dict[str, Any]) -> str:
    """The prior-strength curve of :func:`prior_dict` as an HTML table."""
    rows = [["none" if c["tolerance_factor"] is None else f"x{c['tolerance_factor']:g}",
             f"{c['blocked_validation_rms']:.4f}"
             + ("" if c["converged"] else " (a fold's fit did not converge)")]
            for c in prior["curve"]]  # fmt: skip
    if prior["curve_baseline_rms"] is not None:
        rows.append(["(nominal, tool point fitted)", f"{prior['curve_baseline_rms']:.4f}"])
    return _table(["Tolerances", "Blocked validation RMS (mm)"], rows)


def predicted_sentence(ps: dict[str, float]) -> str:
    """The predicted accuracy inside the campaign's joint ranges and over the limits."""
    return (
        f"Predicted 1-sigma position error of the calibrated model (from the posterior "
        f"covariance): {ps['inside']:.4g} mm inside the campaign's joint ranges, "
        f"{ps['limits']:.4g} mm over the full joint limits."
    )


#: The style sheet of robcal's HTML reports.
REPORT_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
img { max-width: 100%; } figure { margin: 1em 0; }
details summary { cursor: pointer; color: #555; font-size: 0.9em; }
.verdict { font-size: 1.15em; background: #eef6ee; padding: 0.6em 1em; }
.bad { color: #a00; }
"""


def report_html(
    res: CalibrationResult,
    figures: dict[str, Path],
    divs: dict[str, str] | None = None,
    plotly_src: str | None = None,
) -> str:
    """The self-contained HTML report: ``figures`` (caption -> PNG) embedded, each shown as
    its interactive figure where ``divs`` (PNG stem -> ``<div>``) has one, with plotly.js
    inline once (the page fetches nothing), or from the local file ``plotly_src``
    (:func:`robcal.report.interactive.plotly_script`)."""
    divs = divs or {}
    d = result_to_dict(res)
    v = d["validation"]
    e = html.escape
    when = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    verdict = headline(d)
    stats = _table(
        ["", "Max (mm)", "Mean (mm)", "RMS (mm)"],
        [[label] + [f"{v[key][k]:.4f}" for k in ("max", "mean", "rms")]
         for label, key in BASELINE_ROWS],
    )  # fmt: skip
    params = _table(
        ["Parameter", "Unit", "Nominal or start", "Identified error", "Std", "Tolerance", "Data"],
        [[p["name"], p["unit"], f"{p['nominal']:.6g}", f"{p['error']:+.5f}", f"{p['std']:.5f}",
          "free" if p["tolerance"] is None else f"{p['tolerance']:.3g}",
          p["determined"].replace("_", " ")]
         for p in d["parameters"]],
    )  # fmt: skip
    joints, curve, adequacy, structure, predicted = _trust_sections(d)
    implausible = "".join(f"<li>{e(x['sentence'])}</li>" for x in d["implausible_details"])
    eliminated = "".join(f"<li>{e(x['reason'])}</li>" for x in d["identifiability"]["eliminated"])
    suspects = (
        "".join(
            f"<li>row {s['row']}: {e(s['reason'])}</li>"
            for s in d["suspected_outliers"] + d["tcp_contradictions"]
        )
        or "<li>none</li>"
    )
    corr = "".join(f"<li>{e(c['a'])} and {e(c['b'])}: rho = {c['rho']:+.3f}</li>"
                   for c in d["correlations"]) or "<li>none</li>"  # fmt: skip
    warn = "".join(f"<li>{e(w)}</li>" for w in d["warnings"]) or "<li>none</li>"
    figs = "".join(interactive.figure_block(p.stem, k, img_tag(p, k), divs.get(p.stem))
                   for k, p in figures.items())  # fmt: skip
    script = interactive.plotly_script(plotly_src) if divs else ""
    dropped = ", ".join(str(r) for r in d["dropped_rows"]) or "none"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robcal calibration report: {e(d["robot"])}</title>
<style>{REPORT_STYLE}</style>{script}</head><body>
<h1>Calibration of {e(d["robot"])}</h1>
<p>Data <code>{e(d["data"])}</code>: {d["n_poses"]} poses, stations
{e(", ".join(s or "(one)" for s in d["stations"]))}. Method <b>{e(d["method"])}</b>.
robcal {e(d["robcal_version"])}, {when}. Lengths in mm, angles in degrees.</p>
<p class="verdict">{e(verdict)}</p>
{f'<h2 class="bad">Implausible changes</h2><ul>{implausible}</ul>' if implausible else ""}
<h2>Validation</h2><p>{e(d["split"])}.</p>{stats}
<h2>Model adequacy</h2><p>{e(adequacy)}</p>{structure}
<h2>Prior</h2><p>Prior: {e(d["prior"]["kind"])}. Validation of LM fits on 5 contiguous blocks of
the row order, with the tolerances scaled:</p>{curve}
<h2>What the data determine</h2>
<p>{e(d["determination_sentence"] or "Every identified parameter is determined by the data.")}</p>
{joints}
<h2>Accuracy outside the data</h2><p>{e(predicted)}</p>
<h2>Identifiability</h2>
<p>Rank {d["identifiability"]["rank"]} of {len(d["identifiability"]["candidates"])} candidate
parameters; condition number of the identified subset
{d["identifiability"]["condition_number"]:.1f}. Left out:</p><ul>{eliminated}</ul>
<h2>Identified parameters</h2>{params}
<h2>Correlated pairs (|rho| &gt; 0.95)</h2><ul>{corr}</ul>
<h2>Suspect rows</h2><ul>{suspects}</ul><p>Rows left out: {e(dropped)}.</p>
<h2>Warnings</h2><ul>{warn}</ul>
<h2>Figures</h2>{figs}
</body></html>
"""


#: Every file :func:`write_outputs` writes: a folder holding any of them holds earlier results.
CALIBRATION_FILES: tuple[str, ...] = (
    "calibrated_robot.yaml",
    "calibrated_robot.urdf",
    "validation_histograms.png",
    "error_per_pose.png",
    "singular_values.png",
    "residual_structure.png",
    "predicted_error.png",
    "tool_points_3d.png",
    "result.json",
    "report.html",
)


def write_outputs(
    res: CalibrationResult,
    out_dir: str | Path,
    force: bool = False,
    model: bool = True,
    extra: dict[str, Any] | None = None,
    plotly_src: str | None = None,
) -> dict[str, Path]:
    """Write every output into ``out_dir``, all or nothing; returns their final paths by name.

    ``model`` False leaves out the calibrated model (YAML and URDF) and writes only what
    explains the result (a fit that did not help is not handed out without ``--force``).
    ``extra``: keys added to ``result.json`` (``--explain``'s ranking). ``plotly_src``: the
    report loads plotly.js from this local file (``robcal batch``: one copy for the fleet)
    rather than holding it inline.

    The files are written into a temporary folder beside (or inside) ``out_dir`` and moved into
    place when complete (:func:`robcal.outputs.output_dir`): a failure, a full disk or Ctrl-C
    leaves ``out_dir`` as it was. Earlier results there (:data:`CALIBRATION_FILES`) are refused
    with an :class:`~robcal.errors.InputError` unless ``force``, and then replaced.
    """
    final = Path(out_dir)
    v = res.validation
    kind = res.dataset.kind
    files: dict[str, Path] = {}
    n_val = int(v.rows.size)
    note = plots.sample_note(n_val)
    anchors, instrument = instrument_positions(res)
    with output_dir(final, force, CALIBRATION_FILES) as out:
        if model:
            robot_path = out / "calibrated_robot.yaml"
            robot_path.write_text(
                robot_to_yaml(res.calibrated, "calibrated by robcal"), encoding="utf-8"
            )
            files["robot"] = robot_path
            files["urdf"] = write_urdf(res.calibrated, out / "calibrated_robot.urdf")
        figures = {
            f"Validation {kind} errors before and after": plots.validation_histograms(
                v.before, v.after, out / "validation_histograms.png", kind
            ),
            f"Validation error per pose{note}": plots.error_per_pose(
                v.rows, v.before, v.after, out / "error_per_pose.png", kind
            ),
            "Singular values of the scaled Jacobian": plots.singular_values(
                res.report.singular_values, res.report.rank, res.report.rtol,
                out / "singular_values.png",
            ),
            "Residual structure: fit residual against each joint, the reading and the row order"
            + plots.sample_note(max((s.x.size for s in res.trust.structure), default=0)):
                plots.residual_structure(res.trust.structure, out / "residual_structure.png",
                                         kind),
            "Predicted 1-sigma position error inside the campaign and over the joint limits":
                plots.predicted_error(res.trust.outside.inside_per_pose,
                                      res.trust.outside.limits_per_pose,
                                      out / "predicted_error.png"),
            f"Tool points of the {n_val:,} validation poses in 3D (nominal model at the measured "
            f"joints, robot base frame), coloured by |{kind} error| before and after "
            f"calibration, with the {instrument}{note}":
                plots.tool_points_3d(validation_points(res), v.before, v.after, anchors,
                                     instrument, out / "tool_points_3d.png"),
        }  # fmt: skip
        files.update({f"figure{i}": p for i, p in enumerate(figures.values())})
        result_path = out / "result.json"
        doc = {**result_to_dict(res), **(extra or {})}
        result_path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
        files["result"] = result_path
        report_path = out / "report.html"
        divs = interactive_divs(interactive_figures(res))
        report_path.write_text(report_html(res, figures, divs, plotly_src), encoding="utf-8")
        files["report"] = report_path
    return {k: final / p.name for k, p in files.items()}


def write_calibration(
    res: CalibrationResult,
    out_dir: str | Path,
    force: bool = False,
    extra: dict[str, Any] | None = None,
    plotly_src: str | None = None,
) -> dict[str, Path]:
    """What ``robcal calibrate --out`` writes: :func:`write_outputs`, with the calibrated model
    only when the fit helped (``res.verdict.helps``) or ``force``; ``extra`` joins
    ``result.json``; ``plotly_src`` as :func:`write_outputs`'s."""
    return write_outputs(res, out_dir, force=force, model=res.writes_model or force,
                         extra=extra, plotly_src=plotly_src)  # fmt: skip
