"""What ``robcal calibrate`` writes: calibrated model (YAML, URDF), result.json, plots, report.html.

The HTML report is one self-contained file (figures embedded as base64 PNG) that can be mailed
or archived on its own.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from robcal import __version__
from robcal.calibration import CalibrationResult
from robcal.io.robot_file import robot_to_yaml
from robcal.io.urdf import write_urdf
from robcal.report import plots
from robcal.units import display_unit, to_display


def result_to_dict(res: CalibrationResult) -> dict[str, Any]:
    """A JSON-ready summary. Lengths in mm, angles in deg (as in the CLI), rows as in the file."""
    v = res.validation
    return {
        "robcal_version": __version__,
        "data": res.dataset.path,
        "robot": res.nominal.name,
        "method": res.options.method,
        "measurements": res.dataset.kind,
        "units": "each parameter in the unit its row states (lengths mm, angles deg, scales 1); "
        "rows as numbered in the data file (header = 1)",
        "n_poses": res.dataset.n_poses,
        "stations": list(res.dataset.station_labels),
        "calibration_rows": [int(r) for r in res.calibration_rows],
        "identifiability": {
            "candidates": list(res.report.candidates),
            "rank": res.report.rank,
            "chosen": list(res.report.chosen),
            "condition_number": res.report.condition_number,
            "singular_values": res.report.singular_values.tolist(),
            "eliminated": [{"name": e.name, "reason": e.reason} for e in res.report.eliminated],
        },
        "fit": {
            "rms_before": float(np.sqrt(np.mean(res.fit_before**2))),
            "rms_after": float(np.sqrt(np.mean(res.fit_after**2))),
            "iterations": res.estimate.iterations,
            "converged": res.estimate.converged,
            "wall_s": res.estimate.wall_s,
        },
        "validation": {
            "kind": v.kind,
            "n": int(v.rows.size),
            "before": v.stats_before.as_dict(),
            "after": v.stats_after.as_dict(),
            "rms_reduction": v.reduction,
        },
        "parameters": [
            {
                "name": p.name,
                "unit": display_unit(p.unit),
                "nominal": to_display(p.nominal, p.unit),
                "error": to_display(p.error, p.unit),
                "std": to_display(p.std, p.unit),
            }
            for p in res.parameters
        ],
        "correlations": [{"a": a, "b": b, "rho": r} for a, b, r in res.correlations],
        "suspected_outliers": [{"row": s.row, "reason": s.reason} for s in res.outliers],
        "tcp_contradictions": [{"row": s.row, "reason": s.reason} for s in res.tcp_flags],
        "dropped_rows": res.dropped_rows,
        "warnings": res.warnings,
    }


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def report_html(res: CalibrationResult, figures: dict[str, Path]) -> str:
    """The self-contained HTML report."""
    d = result_to_dict(res)
    v = d["validation"]
    e = html.escape
    when = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    verdict = (
        f"The calibrated model cuts the validation {d['measurements']} error from "
        f"{v['before']['rms']:.4f} "
        f"to {v['after']['rms']:.4f} mm RMS ({100 * v['rms_reduction']:.0f}% less), on "
        f"{v['n']} poses the fit did not use ({e(v['kind'])})."
    )
    stats = _table(
        ["", "Max (mm)", "Mean (mm)", "RMS (mm)"],
        [[label] + [f"{v[key][k]:.4f}" for k in ("max", "mean", "rms")]
         for label, key in (("before (nominal)", "before"), ("after (calibrated)", "after"))],
    )  # fmt: skip
    params = _table(
        ["Parameter", "Unit", "Nominal or start", "Identified error", "Std"],
        [[p["name"], p["unit"], f"{p['nominal']:.6g}", f"{p['error']:+.5f}", f"{p['std']:.5f}"]
         for p in d["parameters"]],
    )  # fmt: skip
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
    figs = "".join(f"<figure>{_img(p, k)}<figcaption>{e(k)}</figcaption></figure>"
                   for k, p in figures.items())  # fmt: skip
    dropped = ", ".join(str(r) for r in d["dropped_rows"]) or "none"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robcal calibration report: {e(d["robot"])}</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
th, td {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; }}
th:first-child, td:first-child {{ text-align: left; }}
img {{ max-width: 100%; }} figure {{ margin: 1em 0; }}
.verdict {{ font-size: 1.15em; background: #eef6ee; padding: 0.6em 1em; }}
</style></head><body>
<h1>Calibration of {e(d["robot"])}</h1>
<p>Data <code>{e(d["data"])}</code>: {d["n_poses"]} poses, stations
{e(", ".join(s or "(one)" for s in d["stations"]))}. Method <b>{e(d["method"])}</b>.
robcal {e(d["robcal_version"])}, {when}. Lengths in mm, angles in degrees.</p>
<p class="verdict">{e(verdict)}</p>
<h2>Validation</h2>{stats}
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


def write_outputs(res: CalibrationResult, out_dir: str | Path) -> dict[str, Path]:
    """Write every output into ``out_dir``; returns their paths by name."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    v = res.validation
    kind = res.dataset.kind
    files: dict[str, Path] = {}
    robot_path = out / "calibrated_robot.yaml"
    robot_path.write_text(robot_to_yaml(res.calibrated, "calibrated by robcal"), encoding="utf-8")
    files["robot"] = robot_path
    files["urdf"] = write_urdf(res.calibrated, out / "calibrated_robot.urdf")
    figures = {
        f"Validation {kind} errors before and after": plots.validation_histograms(
            v.before, v.after, out / "validation_histograms.png", kind
        ),
        "Validation error per pose": plots.error_per_pose(
            v.rows, v.before, v.after, out / "error_per_pose.png", kind
        ),
        "Singular values of the scaled Jacobian": plots.singular_values(
            res.report.singular_values, res.report.rank, res.report.rtol,
            out / "singular_values.png",
        ),
    }  # fmt: skip
    files.update({f"figure{i}": p for i, p in enumerate(figures.values())})
    result_path = out / "result.json"
    result_path.write_text(json.dumps(result_to_dict(res), indent=2), encoding="utf-8")
    files["result"] = result_path
    report_path = out / "report.html"
    report_path.write_text(report_html(res, figures), encoding="utf-8")
    files["report"] = report_path
    return files
