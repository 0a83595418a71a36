"""What ``robcal batch`` writes beside the campaigns' folders: the fleet table
(``fleet.csv``), every identified parameter per campaign with its move (``fleet_parameters.csv``),
the figure of the validation RMS per campaign (``fleet.png``) and one self-contained
``fleet.html`` with the table, the figure, the failed files and the drift table.

Lengths in mm, angles in degrees (the display units of :mod:`robcal.units`).
"""

from __future__ import annotations

import csv
import datetime as dt
import html
import math
from pathlib import Path

import numpy as np

from robcal._version import __version__
from robcal.batch import FLEET_FILES as FLEET_FILES  # the files write_fleet writes
from robcal.batch import BatchResult, CampaignSummary, Move, ParameterDrift
from robcal.report import interactive, plots
from robcal.report.calibration_report import REPORT_STYLE, img_tag
from robcal.units import display_unit, to_display

#: The columns of ``fleet.csv``.
FLEET_COLUMNS: tuple[str, ...] = (
    "file", "folder", "status", "n_poses",
    "before_rms_mm", "before_max_mm", "tool_rms_mm", "tool_max_mm",
    "after_rms_mm", "after_max_mm", "verdict", "model_written", "drifted", "implausible",
    "reason",
)  # fmt: skip

#: The columns of ``fleet_parameters.csv``.
PARAMETER_COLUMNS: tuple[str, ...] = (
    "campaign", "parameter", "unit", "estimate", "std", "reference", "move", "sigmas", "drifted",
)  # fmt: skip


def _num(x: float) -> str:
    return "" if not math.isfinite(x) else f"{x:.6g}"


def move_text(d: ParameterDrift, m: Move) -> str:
    """``a[2] +1.002 mm (17.3 sigma)``: a move in display units."""
    unit = display_unit(d.unit)
    return f"{d.name} {to_display(m.move, d.unit):+.4g} {unit} ({abs(m.z):.1f} sigma)"


def rule_text(result: BatchResult) -> str:
    """The drift rule, in one paragraph."""
    if result.reference == "median":
        ref = ("the median of its estimates over the calibrated campaigns, whose standard error "
               "(sqrt(pi/2) x the median posterior std / sqrt(n)) is combined with the "
               "campaign's posterior std")  # fmt: skip
    else:
        ref = ("its estimate in the previous calibrated campaign (file order), the two "
               "posterior stds combined")  # fmt: skip
    return (
        f"A robot parameter drifted in a campaign when its estimate there is more than "
        f"{result.sigmas:g} combined standard deviations from {ref}. Only campaigns whose fit "
        "helped (status ok) take part; instrument parameters (anchors, sensor errors, a "
        "tracker's pose) belong to each campaign's set-up and are not judged."
    )


def _campaign_row(c: CampaignSummary, result: BatchResult) -> list[str]:
    drifted = "; ".join(move_text(d, m) for d, m in result.drifted_in(c.name))
    return [
        c.file, c.name, c.status, str(c.n_poses) if c.status != "failed" else "",
        _num(c.before_rms), _num(c.before_max), _num(c.tool_rms), _num(c.tool_max),
        _num(c.after_rms), _num(c.after_max), c.verdict,
        "yes" if c.model_written else "no", drifted, " ".join(c.implausible), c.reason or "",
    ]  # fmt: skip


def _parameter_rows(result: BatchResult) -> list[list[str]]:
    rows = []
    for d in result.drift:
        moves = {m.campaign: m for m in d.moves}
        flagged = {m.campaign for m in d.drifted}
        for campaign, (value, std) in d.estimates.items():
            m = moves.get(campaign)
            judged = ["", "", "", "-"]
            if m is not None:
                judged = [_num(to_display(m.reference, d.unit)), _num(to_display(m.move, d.unit)),
                          _num(m.z), "yes" if campaign in flagged else "no"]  # fmt: skip
            rows.append([campaign, d.name, display_unit(d.unit), _num(to_display(value, d.unit)),
                         _num(to_display(std, d.unit)), *judged])  # fmt: skip
    return rows


def _write_csv(path: Path, header: tuple[str, ...], rows: list[list[str]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def _table(header: list[str], rows: list[list[str]]) -> str:
    """An HTML table of cells already escaped (they may hold links)."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _fleet_table(result: BatchResult, out: Path) -> str:
    e = html.escape
    rows = []
    for c in result.campaigns:
        folder = e(c.name)
        if (out / c.name / "report.html").is_file():
            folder = f'<a href="{e(c.name)}/report.html">{folder}</a>'
        status = e(c.status) if c.status == "ok" else f'<span class="bad">{e(c.status)}</span>'
        drifted = "<br>".join(e(move_text(d, m)) for d, m in result.drifted_in(c.name))
        rows.append([
            e(c.file), folder, status, str(c.n_poses) if c.status != "failed" else "",
            *(e(f"{x:.4f}") if math.isfinite(x) else "" for x in
              (c.before_rms, c.before_max, c.tool_rms, c.tool_max, c.after_rms, c.after_max)),
            e(c.verdict), drifted, e(c.reason or ""),
        ])  # fmt: skip
    return _table(["File", "Folder", "Status", "Poses", "Nominal RMS", "max",
                   "Tool fitted RMS", "max", "Calibrated RMS", "max", "Verdict", "Drifted",
                   "Reason"], rows)  # fmt: skip


def _drift_table(result: BatchResult) -> str:
    e = html.escape
    rows = []
    for d in result.drift:
        unit = display_unit(d.unit)
        values = [to_display(v, d.unit) for v, _ in d.estimates.values()]
        stds = [to_display(s, d.unit) for _, s in d.estimates.values()]
        moved = "<br>".join(e(f"{m.campaign}: {to_display(m.move, d.unit):+.4g} {unit} "
                              f"({abs(m.z):.1f} sigma)") for m in d.drifted)  # fmt: skip
        rows.append([
            e(d.name), e(unit), str(len(values)), e(f"{float(np.median(values)):.6g}"),
            e(f"{min(values):.6g} .. {max(values):.6g}"), e(f"{float(np.median(stds)):.3g}"),
            moved or ("" if d.note else "none"), e(d.note or ""),
        ])  # fmt: skip
    return _table(["Parameter", "Unit", "Campaigns", "Median", "Range", "Median std",
                   "Drifted (move from the reference)", "Note"], rows)  # fmt: skip


def _estimates_table(result: BatchResult) -> str:
    """Campaigns by rows, parameters by columns: estimate (display units)."""
    e = html.escape
    names = [c.name for c in result.campaigns if c.status == "ok"]
    header = ["Campaign", *(f"{d.name} ({display_unit(d.unit)})" for d in result.drift)]
    rows = []
    for name in names:
        cells = [e(name)]
        for d in result.drift:
            got = d.estimates.get(name)
            flagged = any(m.campaign == name for m in d.drifted)
            text = "" if got is None else e(f"{to_display(got[0], d.unit):.6g}")
            cells.append(f"<b class='bad'>{text}</b>" if flagged else text)
        rows.append(cells)
    return _table(header, rows)


def fleet_html(result: BatchResult, out: Path, figure: Path) -> str:
    """The self-contained summary page (``out``: the folder holding the campaigns' folders)."""
    e = html.escape
    when = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    n = len(result.campaigns)
    ok, failed, kept = (len(result.with_status(s)) for s in ("ok", "failed", "kept-back"))
    failed_list = "".join(
        f"<li><code>{e(c.file)}</code>: {e(c.reason or '')}</li>"
        for c in result.campaigns if c.status != "ok"
    ) or "<li>none</li>"  # fmt: skip
    notes = "".join(f"<li>{e(x)}</li>" for x in result.notes)
    n_drift = sum(len(d.drifted) for d in result.drift)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robcal batch: {e(result.robot)}, {n} campaigns</title>
<style>{REPORT_STYLE}</style></head><body>
<h1>Fleet calibration of {e(result.robot)}: {n} campaigns</h1>
<p>robcal {e(__version__)}, {when}. Lengths in mm, angles in degrees. Each campaign was
calibrated as <code>robcal calibrate</code> does; its folder holds the same files (the
calibrated model only when the fit helped, or with --force).</p>
<p class="verdict">{ok} calibrated, {kept} kept back (the fit did not help), {failed}
failed; {n_drift} parameter move(s) beyond the drift rule.</p>
{f"<h2>Notes</h2><ul>{notes}</ul>" if notes else ""}
<h2>Validation RMS per campaign</h2>
<p>Validation on poses each fit did not use (mm): the nominal robot with the instruments fitted,
with the tool point fitted too (the baseline of the verdict), and the calibrated model.</p>
<figure>{img_tag(figure, "validation RMS per campaign")}</figure>
<h2>Fleet table</h2>{_fleet_table(result, out)}
<h2>Failed or kept back</h2><ul>{failed_list}</ul>
<h2>Parameters that drifted between campaigns</h2>
<p>{e(rule_text(result))}</p>
{_drift_table(result)}
<details><summary>Every estimate per calibrated campaign (drifted ones in bold; also in
fleet_parameters.csv with the std, the reference and the move)</summary>
{_estimates_table(result)}</details>
</body></html>
"""


def write_fleet(result: BatchResult, out: str | Path) -> dict[str, Path]:
    """Write :data:`FLEET_FILES` into the folder ``out``; their paths by name."""
    folder = Path(out)
    cs = result.campaigns
    figure = plots.fleet_rms(
        [c.name for c in cs],
        np.array([c.before_rms for c in cs]),
        np.array([c.tool_rms for c in cs]),
        np.array([c.after_rms for c in cs]),
        folder / "fleet.png",
    )
    files = {
        "table": _write_csv(folder / "fleet.csv", FLEET_COLUMNS,
                            [_campaign_row(c, result) for c in cs]),
        "parameters": _write_csv(folder / "fleet_parameters.csv", PARAMETER_COLUMNS,
                                 _parameter_rows(result)),
        "figure": figure,
    }  # fmt: skip
    page = folder / "fleet.html"
    page.write_text(fleet_html(result, folder, figure), encoding="utf-8")
    files["html"] = page
    files["plotly"] = interactive.write_plotly_js(folder)  # the campaigns' reports load it
    return files
