"""``robcal calibrate``: one measurement file (``--data``) or a campaign of several
(``--campaign``): read, calibrate, print, write, and exit 1 when the fit did not help."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from robcal.calibration import CalibrationResult
from robcal.calibration import calibrate as run_calibration
from robcal.cli import options as o
from robcal.cli.application import app
from robcal.cli.options import CalibrateArgs, QuietOpt, calibration_setup
from robcal.cli.progress import status
from robcal.cli.ui import esc, fail, out, print_identifiability, say, warning_line, wrote
from robcal.errors import RobcalError
from robcal.io.dataset import read_dataset
from robcal.outputs import check_output_dir
from robcal.report.against import (
    against_measured,
    against_true,
    components,
    noise_floor,
    without_noise,
)
from robcal.report.calibration_report import (
    BASELINE_ROWS,
    CALIBRATION_FILES,
    headline,
    result_to_dict,
    write_calibration,
)

_D = CalibrateArgs  # the shared options' defaults


@app.command()
def calibrate(
    *,
    data: Annotated[
        Path | None, typer.Option(help="Measurements: .csv, .xlsx or .parquet.")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the outputs.")] = Path(
        "robcal-calibration"
    ),
    campaign: Annotated[
        Path | None,
        typer.Option(help="Campaign YAML: several files and instruments (instead of --data)."),
    ] = None,
    instrument: o.ContactInstrumentOpt = None, label: o.LabelOpt = None,
    distances: o.DistancesOpt = None, probe_radius: o.ProbeRadiusOpt = 0.0,
    robot: o.RobotOpt, method: o.MethodOpt = _D.method, config: o.ConfigOpt = _D.config,
    joints: o.JointsOpt = _D.joints, distance: o.DistanceOpt = _D.distance,
    station: o.StationOpt = _D.station, tcp: o.TcpOpt = _D.tcp,
    joint_unit: o.JointUnitOpt = _D.joint_unit, length_unit: o.LengthUnitOpt = _D.length_unit,
    position: o.PositionOpt = _D.position, decimal: o.DecimalOpt = _D.decimal,
    holdout: o.HoldoutOpt = _D.holdout, kfold: o.KfoldOpt = _D.kfold,
    extras: o.ExtrasOpt = _D.extras, subset: o.SubsetOpt = _D.subset,
    drop_outliers: o.DropOutliersOpt = _D.drop_outliers, min_move: o.MinMoveOpt = _D.min_move,
    seed: o.SplitSeedOpt = _D.seed, prior: o.PriorOpt = _D.prior,
    tolerance: o.ToleranceOpt = _D.tolerance, split: o.SplitOpt = _D.split,
    sigma: o.SigmaOpt = _D.sigma, strict: o.StrictOpt = _D.strict, curve: o.CurveOpt = _D.curve,
    sheet: o.SheetOpt = _D.sheet, header_row: o.HeaderRowOpt = _D.header_row,
    force: o.CalibrateForceOpt = _D.force,
    tool: o.ToolOpt = _D.tool, payload: o.PayloadOpt = _D.payload,
    solver: o.SolverOpt = _D.solver, explain: o.ExplainOpt = False,
    segments: o.SegmentsOpt = _D.segments, quiet: QuietOpt = False,
) -> None:  # fmt: skip
    """Calibrate a robot from a measurement file and write model, report and plots."""
    args = CalibrateArgs.of(locals())
    contact = (instrument, label, distances, probe_radius)
    if instrument is not None or label is not None or distances is not None or probe_radius:
        _calibrate_contact(data, campaign, out_dir, args, contact, quiet)
        return
    if campaign is not None or data is None:
        if explain:
            fail("--explain takes one --data file; a --campaign is not explained yet (explain "
                 "each file with --data)")  # fmt: skip
        _calibrate_campaign(campaign, data, out_dir, args, quiet)
        return
    explained = None
    try:
        check_output_dir(out_dir, args.force, CALIBRATION_FILES)
        model, cmap, options = calibration_setup(args)
        dataset = read_dataset(data, model.n_joints, cmap)
        with status("calibrating", quiet) as stage:
            if explain:
                from robcal.explain import explain as run_explain

                explained = run_explain(model, dataset, options, stage)
                result = explained.base
                extra = {"explain": explained.as_list(), "explain_base": explained.summary()}
            else:
                result = run_calibration(model, dataset, options, progress=stage)
                extra = None
            stage("writing the report")
            files = write_calibration(result, out_dir, force=args.force, extra=extra)
    except RobcalError as exc:
        fail(str(exc))
        return
    _print_calibration(result, files)
    if explained is not None:
        _print_explanation(explained, data)
    _finish(result, args.force)


def _print_explanation(explained: Any, data: Path) -> None:
    """``--explain``'s ranked table, the verdict and the command line that adds the best."""
    ex = explained
    table = Table(title=f"What the model may lack: each candidate added alone, blocked "
                        f"{ex.folds}-fold validation (mm)")  # fmt: skip
    for col, justify in (("Candidate", "left"), ("Parameters added", "right"),
                         ("Blocked validation RMS", "right"), ("Change", "right"),
                         ("BIC change", "right"), ("Verdict", "left")):  # fmt: skip
        # fold: a reason such as "no temperature_c column" wraps, never ends in an ellipsis
        table.add_column(col, justify=justify, overflow="fold")  # type: ignore[arg-type]
    table.add_row("base" + (f" ({esc(','.join(ex.base.options.extras))})"
                            if ex.base.options.extras else ""),
                  "", f"{ex.base_rms:.4f}", "", "", "", end_section=True)  # fmt: skip
    for e in ex.entries:
        if e.blocked_validation_rms is None:
            table.add_row(esc(e.name), "", "", "", "", esc(e.verdict))
            continue
        word = "[green]helps[/green]" if e.helps else esc(e.verdict)
        table.add_row(esc(e.name), str(e.n_parameters), f"{e.blocked_validation_rms:.4f}",
                      f"{100 * e.change:+.1f}%", f"{e.criterion:+.1f}", word)  # fmt: skip
    out.print(table)
    s = ex.summary()
    out.print(f"  helps: {esc(s['helps_when'])}")
    if not ex.found:
        out.print("  explain: nothing found: no candidate added alone helps; the written "
                  "model is the base calibration")  # fmt: skip
        return
    best = ex.winners[0]
    out.print(f"  explain: {esc(best.name)} explains most; the written model is the base "
              f"calibration; add it with {esc(best.option)}: robcal calibrate --data "
              f"{esc(str(data))} {esc(best.option)} and the other options as before")  # fmt: skip
    others = [e.name for e in ex.winners[1:]]
    if others:
        out.print(f"  also helped alone: {esc(', '.join(others))}; rerun with "
                  f"{esc(best.option)} --explain to see whether they add anything to "
                  "it")  # fmt: skip


def _calibrate_campaign(
    campaign: Path | None, data: Path | None, out_dir: Path, args: CalibrateArgs, quiet: bool
) -> None:
    """``robcal calibrate --campaign``: read, calibrate, print, write, exit as calibrate does."""
    from robcal.campaign import load_campaign

    if campaign is None:
        fail("give --data FILE (one measurement file) or --campaign FILE (a campaign YAML)")
        return
    if data is not None:
        fail("give --campaign or --data, not both: a campaign file lists its measurement files")
        return
    given = [f"--{n.replace('_', '-')}" for n in o.SINGLE_FILE_OPTIONS
             if getattr(args, n) is not None]  # fmt: skip
    if given:
        fail(f"{', '.join(given)}: describe one --data file; a campaign file states each part's "
             "columns, units and sigma")  # fmt: skip
        return
    try:
        _run_campaign(load_campaign(campaign), out_dir, args, quiet)
    except RobcalError as exc:
        fail(str(exc))


def _calibrate_contact(
    data: Path | None, campaign: Path | None, out_dir: Path, args: CalibrateArgs,
    contact: tuple[str | None, str | None, str | None, float], quiet: bool,
) -> None:  # fmt: skip
    """``robcal calibrate --instrument plane|fixed-point --data FILE``: the file as a campaign of
    one part (split as one file is), through the campaign's stages."""
    from robcal.cli.parse import names
    from robcal.pipeline.parts import ONE_FILE, Campaign, contact_file_part

    if data is None or campaign is not None:
        fail("--instrument, --label, --distances and --probe-radius describe one --data file; "
             "a campaign file states them per part (instrument:, columns: {label: ...}, "
             "distances:, radius:)")  # fmt: skip
        return
    instrument, label, distances, radius = contact
    foreign = [f"--{n.replace('_', '-')}" for n in ("config", "distance", "station", "tcp",
                                                    "length_unit", "position")
               if getattr(args, n) is not None]  # fmt: skip
    foreign += ["--drop-outliers"] if args.drop_outliers else []
    foreign += ["--min-move"] if args.min_move is not None else []
    columns = {"label": label, "joints": names(args.joints) if args.joints else None,
               "joint_unit": args.joint_unit, "decimal": args.decimal, "sheet": args.sheet,
               "header_row": args.header_row, "sigma": args.sigma, "radius": radius or None,
               "distances": distances}  # fmt: skip
    try:
        part = contact_file_part(data, instrument, columns, foreign)
        _run_campaign(Campaign(str(data), (part,), ONE_FILE), out_dir, args, quiet)
    except RobcalError as exc:
        fail(str(exc))


def _run_campaign(plan: Any, out_dir: Path, args: CalibrateArgs, quiet: bool) -> None:
    """Calibrate, write and print a campaign, and exit as calibrate does (a
    :class:`~robcal.errors.RobcalError` goes to the caller)."""
    from robcal.campaign import calibrate_campaign
    from robcal.report.campaign_report import CAMPAIGN_FILES, write_campaign

    check_output_dir(out_dir, args.force, CAMPAIGN_FILES)
    model, _, options = calibration_setup(args)
    with status("calibrating", quiet) as stage:
        result = calibrate_campaign(model, plan, options, progress=stage)
        stage("writing the report")
        files = write_campaign(result, out_dir, force=args.force)
    _print_campaign(result, files)
    _finish_campaign(result, args.force)


def _print_campaign(result: Any, files: dict[str, Path]) -> None:
    """Parts, identifiability, the per-part validation table (80 columns), verdict, warnings."""
    from robcal.pipeline.parts import ONE_FILE
    from robcal.report.campaign_report import MODEL_ROWS, campaign_to_dict

    d = campaign_to_dict(result)
    parts = d["parts"]
    n_id = sum(p["identify_rows"] for p in parts.values())
    source = "" if result.campaign.description == ONE_FILE else "campaign "
    say(f"[bold]{esc(result.nominal.name)}[/bold] from {source}{esc(d['data'])}: "
        f"{len(parts)} part(s), {n_id} rows identify; method {d['method']}, prior "
        f"{d['prior']['kind']}")  # fmt: skip
    for name, p in parts.items():
        out.print(f"  {esc(name)}: {p['instrument']}, sigma {p['sigma_mm']:g} mm, "
                  f"{p['identify_rows']} identify, {p['validate_rows']} validate")  # fmt: skip
        _print_segments(p.get("segments"))
    print_identifiability(result.report, "Identifiability")
    table = Table(title="Validation error (mm) per part", width=80)
    for col, justify in (("Part", "left"), ("Model", "left"), ("Max", "right"),
                         ("Mean", "right"), ("RMS", "right")):  # fmt: skip
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    short = {"before": "nominal, instr. fitted", "before_tool": "+ tool point fitted",
             "after": "calibrated"}  # fmt: skip
    for part, p in parts.items():
        v = p["validation"]
        if v is None:
            continue
        for _, key in MODEL_ROWS:
            name = esc(f"{part} ({v['error']}, {v['n']})") if key == "before" else ""
            table.add_row(name, short[key], *(f"{v[key][k]:.4f}" for k in ("max", "mean",
                                                                          "rms")))  # fmt: skip
        word = "helps" if p["verdict"]["helps"] else "[red]does not help[/red]"
        table.add_row("", f"{word}, p = {p['verdict']['sign_test_p']:.2g}", "", "", "",
                      end_section=True)  # fmt: skip
    out.print(table)
    say(f"  validation errors {against_measured('readings')}: the noise alone gives about "
        "each part's stated sigma per reading")  # fmt: skip
    for part, p in parts.items():
        f = p["adequacy"]
        if f is None:
            continue
        word = "explains" if f["explained"] else "[red]does not explain[/red]"
        say(f"  {esc(part)} ({p['instrument']}): residual RMS "
            f"{f['residual_rms']:.4g} mm = {f['ratio']:.1f}x the stated {f['sigma']:g} mm; "
            f"the model {word} them")  # fmt: skip
    for w in result.warnings:
        say(warning_line(w))
    verdict = "helps" if result.verdict.helps else "[red]does not help[/red]"
    out.print(f"  verdict: the calibration {verdict}")
    say(f"  wrote {wrote(files.values())}")


def _finish_campaign(result: Any, force: bool) -> None:
    """Exit status 1 as :func:`_finish`: the fit did not help, or a change is implausible
    (``--strict`` is kept for scripts, with no effect: implausible changes fail without it)."""
    n = len(result.implausible)
    refusals = [f"{n} change(s) beyond 3 tolerances: no built robot is that far from its "
                "drawing"] if n else []  # fmt: skip
    _exit_1(result.verdict, force, refusals, [])


def _finish(result: CalibrationResult, force: bool) -> None:
    """Exit status 1, with a red line each, when the fit did not help or the model is not
    handed out (an implausible change, a grown validation tail, positions the campaign does
    not improve), with the likely causes (:mod:`robcal.handout`)."""
    h = result.handout
    refusals = [] if h is None or h.allowed else list(h.refusals)
    causes = [] if h is None else [c.sentence for c in h.causes]
    _exit_1(result.verdict, force, refusals, causes)


def _exit_1(verdict: Any, force: bool, refusals: list[str], causes: list[str]) -> None:
    """The red lines and exit status 1 of a fit that did not help or whose model is not
    handed out (``refusals``), and the likely causes."""
    written = ("written because of --force" if force else
               "not written (--force writes it)")  # fmt: skip
    failed = False
    if not verdict.helps:
        out.print(f"[red]the fit did not help: {esc(verdict.reason)}; the calibrated model was "
                  f"{written}; exit status 1[/red]")  # fmt: skip
        failed = True
    for refusal in refusals:
        say(f"[red]not handed out: {esc(refusal)}[/red]")
        failed = True
    for cause in causes:
        say(f"likely cause: {esc(cause)}")
    if failed:
        if verdict.helps:
            out.print(f"[red]the calibrated model was {written}; exit status 1[/red]")
        raise typer.Exit(1)


def _print_calibration(result: CalibrationResult, files: dict[str, Path]) -> None:
    """What ``robcal calibrate`` prints: data, identifiability, validation against both
    baselines, the prior curve, adequacy, parameters with tolerances and what the data
    determine, joint usage, predicted accuracy, flags."""
    d = result_to_dict(result)
    v = d["validation"]
    out.print(
        f"[bold]{esc(result.nominal.name)}[/bold] from {esc(result.dataset.path)}: "
        f"{result.dataset.n_poses} poses ({len(result.calibration_rows)} to identify), "
        f"method {result.options.method}, prior {result.prior.kind}"
    )
    print_identifiability(result.report, "Identifiability")
    table = Table(title=f"Validation {d['measurements']} error (mm), {esc(v['kind'])}")
    if not result.verdict.helps:
        table.caption = "[red]the calibrated model does not beat the better baseline[/red]"
    for col in ("", "Max", "Mean", "RMS"):
        table.add_column(col, justify="left" if not col else "right")
    for row_label, key in BASELINE_ROWS:
        table.add_row(row_label, *(f"{v[key][k]:.4f}" for k in ("max", "mean", "rms")))
    out.print(table)
    out.print(f"  {esc(headline(d))}")
    _print_against(d)
    _print_trust(d)
    _print_segments(d["segments"])
    out.print(_parameter_table(d["parameters"]))
    out.print(_joint_table(d["joint_usage"]))
    ps = d["predicted_std_mm"]
    out.print(
        f"  predicted 1-sigma position error of the calibrated model: {ps['inside']:.4g} "
        f"mm inside the campaign's joint ranges, {ps['limits']:.4g} mm over the limits"
    )
    _print_flags(result)
    out.print(f"  wrote {wrote(files.values())}")


def _print_against(d: dict[str, Any]) -> None:
    """What the validation RMS is against (measured readings) and the noise floor under it,
    in the words ``robcal plan`` uses for its two predictions."""
    kind, sigma, rms = d["measurements"], d["adequacy"]["sigma"], d["validation"]["after"]["rms"]
    k = components(kind)
    say(f"  validation RMS {against_measured(kind)}: {rms:.4f} mm; the noise alone gives "
        f"{noise_floor(sigma, k):.4f} mm (the stated {sigma:g} mm per reading), so "
        f"{against_true(kind)} about {without_noise(rms, sigma, k):.4f} mm")  # fmt: skip


def _joint_table(usage: list[dict[str, Any]]) -> Table:
    """The joint ranges the campaign used, against the limits."""
    jtable = Table(title="Joint ranges the campaign used (deg)")
    for col in ("Joint", "Min", "Max", "Span", "Limits", "Share"):
        jtable.add_column(col, justify="right")
    for u in usage:
        jtable.add_row(str(u["joint"]), f"{u['min_deg']:.1f}", f"{u['max_deg']:.1f}",
                       f"{u['span_deg']:.1f}",
                       f"{u['limit_min_deg']:.0f} .. {u['limit_max_deg']:.0f}",
                       f"{100 * u['share_of_limits']:.0f}%")  # fmt: skip
    return jtable


#: The parameter table's "Data" words, short, for a terminal too narrow for the long ones.
_SHORT_STATUS = {"determined": "yes", "weak": "weakly", "not determined": "no"}


def _parameter_table(parameters: list[dict[str, Any]]) -> Table:
    """The identified parameters (from ``result_to_dict``), fitted to the console's width:
    numbers are never wrapped or cut; names and units fold; on a narrow terminal the "Data"
    column says yes / weakly / no (whether the data determine the parameter)."""
    rows = []
    for p in parameters:
        tol = "free" if p["tolerance"] is None else f"{p['tolerance']:.3g}"
        small = p["unit"] not in ("mm", "deg", "1")  # 1/mm, deg/(kN m): significant digits
        err = f"{p['error']:+.4g}" if small else f"{p['error']:+.5f}"
        std = f"{p['std']:.3g}" if small else f"{p['std']:.5f}"
        rows.append([p["name"], p["unit"], f"{p['nominal']:.6g}", err, std, tol,
                     p["determined"].replace("_", " ")])  # fmt: skip
    header = ["Parameter", "Unit", "Nominal or start", "Error", "Std", "Tolerance", "Data"]
    widths = [max([len(r[k]) for r in rows] + [len(header[k])]) for k in range(7)]
    short = sum(widths) + 3 * len(widths) + 1 > (out.width or 80)
    if short:
        header[2], header[5] = "Nominal", "Tol."
        for r in rows:
            r[6] = _SHORT_STATUS.get(r[6], r[6])
    table = Table(title="Identified parameter errors")
    for k, col in enumerate(header):
        numeric = 2 <= k <= 5
        table.add_column(col, justify="left" if k in (0, 6) else "right", no_wrap=numeric,
                         overflow="fold", min_width=max(len(r[k]) for r in rows) if numeric and rows
                         else None)  # fmt: skip
    for r in rows:
        table.add_row(esc(r[0]), esc(r[1]), *r[2:])
    if short:
        table.caption = "Data: do the data determine the parameter (yes, weakly, no)"
    return table


def _print_trust(d: dict[str, Any]) -> None:
    """The prior curve and the adequacy line."""
    curve = d["prior"]["curve"]
    if curve:
        cells = ", ".join(
            ("none" if c["tolerance_factor"] is None else f"x{c['tolerance_factor']:g}")
            + f" {c['blocked_validation_rms']:.4f}"
            + ("" if c["converged"] else " (not converged)")
            for c in curve
        )
        base = d["prior"]["curve_baseline_rms"]
        used, total = d["prior"]["curve_poses"], d["prior"]["curve_of_poses"]
        on = f" (on every {-(-total // used)}th pose, {used} of {total})" if used < total else ""
        out.print(f"  blocked 5-fold validation RMS (mm, LM) with the tolerances scaled{on}: "
                  f"{cells}; nominal with tool point fitted {base:.4f}")  # fmt: skip
    prior = d["prior"]
    if (
        prior.get("effective_readings") is not None
        and prior["effective_readings"] < prior["readings"]
    ):
        say(f"  readings: {prior['readings']}, worth about {prior['effective_readings']:.0f} "
            f"independent ones (their residual's lag-1 correlation along the rows is "
            f"{prior['lag1_correlation']:.2f}): the prior weighed them as such")  # fmt: skip
    scale = prior.get("tolerance_scale")
    if scale is not None and scale < 0.995:
        say(f"  the data's evidence narrowed every tolerance to {scale:.2g}x for the fit: the "
            "robot looks built better than its tolerances, and what the data do not show "
            "beyond their noise stays at nominal")  # fmt: skip
    a = d["adequacy"]
    word = "explains" if a["explained"] else "[red]does not explain[/red]"
    say(
        f"  residual RMS {a['residual_rms']:.4g} mm = {a['ratio']:.1f}x the stated "
        f"accuracy of one reading ({a['sigma']:g} mm): the geometric model {word} the data"
    )


def _print_segments(runs: dict[str, Any] | None) -> None:
    """The runs fitted on their own (``--segments``): where each starts and its step."""
    if not runs or not runs["applied"]:
        return
    steps = ", ".join(f"row {r} ({s:+.4g} mm)" for r, s in zip(runs["rows"], runs["steps_mm"],
                                                              strict=True))  # fmt: skip
    how = "found" if runs["method"] == "auto" else "given"
    out.print(f"  runs ({how}): a new run starts at {steps}, the readings' change at each; "
              "each run has its own reading offset or tracker pose")  # fmt: skip


def _print_flags(result: CalibrationResult) -> None:
    """Correlated pairs, suspect rows (kept or left out) and warnings, one line each."""
    for a, b, rho in result.correlations:
        out.print(f"  [yellow]correlated:[/yellow] {esc(a)} and {esc(b)} (rho = {rho:+.3f})")
    for s in result.outliers + result.tcp_flags:
        kept = "left out" if s.row in result.dropped_rows else "kept"
        out.print(f"  [yellow]suspect row {s.row}[/yellow] ({kept}): {esc(s.reason)}")
    for w in result.warnings:
        out.print(warning_line(w))
