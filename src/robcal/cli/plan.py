"""``robcal plan``: plan a campaign before measuring, or audit a measured one. The options
become a :class:`robcal.planning.request.PlanRequest`; what fits together is decided there."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from robcal.calibration import parse_extras
from robcal.cli.application import app
from robcal.cli.options import (
    JointUnitOpt,
    LengthUnitOpt,
    LoadPayloadOpt,
    QuietOpt,
    RobotOpt,
    SigmaOpt,
)
from robcal.cli.parse import (
    column_map,
    length_box,
    parse_anchors,
    parse_range,
    with_tool_and_payload,
)
from robcal.cli.progress import status
from robcal.cli.ui import esc, fail, out, say, wrote
from robcal.errors import RobcalError
from robcal.io import load_robot
from robcal.outputs import check_output_dir
from robcal.report.against import against_measured, against_true, components, with_noise
from robcal.units import display_unit, to_display

# The command's own options (help texts), in the order of its signature.
_Instrument = Annotated[
    str,
    typer.Option(
        help="drawwire (distances to an anchor), tracker (positions), ballbar (distances "
        "between pairs of poses), plane (touches of planes) or fixed-point (a ball seated in "
        "sockets)."
    ),
]
_BarLength = Annotated[float | None, typer.Option(help="Ballbar length (mm; default 150).")]
_Planes = Annotated[
    int | None,
    typer.Option(help="plane: how many of robcal's default planes are touched (1-3; default 3)."),
]
_Points = Annotated[
    int | None,
    typer.Option(help="fixed-point: how many of robcal's default sockets (1-3; default 2)."),
]
_ProbeRadius = Annotated[
    float | None, typer.Option(help="plane: the probe ball's radius (mm; default 3).")
]
_Poses = Annotated[int, typer.Option(help="Poses to plan (with --audit: extra poses to add).")]
_OutDir = Annotated[Path, typer.Option("--out", help="Folder for the plan.")]
_Anchor = Annotated[
    str | None,
    typer.Option(help="Fixed anchor(s) x,y,z in mm, base frame; several: x,y,z;x,y,z."),
]
_AnchorRegion = Annotated[
    str | None,
    typer.Option(help="Box xmin,xmax,ymin,ymax,zmin,zmax (mm) in which robcal places each anchor."),
]
_Stations = Annotated[int, typer.Option(help="Draw-wire stations (anchors).")]
_JointBox = Annotated[
    str | None,
    typer.Option(help="Joint ranges in deg, e.g. 1:-30:90,4:-4:4 (others: the limits)."),
]
_Workspace = Annotated[
    str | None,
    typer.Option(help="Box xmin,xmax,ymin,ymax,zmin,zmax (mm) for the tool point."),
]
_Floor = Annotated[
    float | None, typer.Option(help="Height (mm, base frame) no joint or tool may go below.")
]
_Singularity = Annotated[
    float | None,
    typer.Option(
        help="Minimum singularity margin (smallest singular value of the scaled "
        "joint Jacobian; default 0.0025, 0 for none)."
    ),
]
_Cable = Annotated[str | None, typer.Option(help="Draw-wire cable length range min,max (mm).")]
_Criterion = Annotated[
    str, typer.Option(help="D (log det, recommended), E, O1 (Borm and Menq) or I.")
]
_Candidates = Annotated[
    int | None,
    typer.Option(
        help="Candidate poses drawn inside the constraints (default 20000; contacts 3000)."
    ),
]
_Extras = Annotated[
    str, typer.Option(help="Also identify: tool, offset, scale, beta (as calibrate).")
]
_Tolerance = Annotated[
    str | None, typer.Option(help="Tolerances overriding the robot's (as calibrate).")
]
_Audit = Annotated[
    Path | None,
    typer.Option(help="A measured campaign to evaluate; --poses extra poses are planned."),
]
_Config = Annotated[Path | None, typer.Option(help="YAML column map of --audit.")]
_Joints = Annotated[str | None, typer.Option(help="Joint columns of --audit.")]
_Distance = Annotated[str | None, typer.Option(help="Distance column of --audit.")]
_Station = Annotated[str | None, typer.Option(help="Station column of --audit.")]
_Position = Annotated[str | None, typer.Option(help="Tracker position columns x,y,z of --audit.")]
_Decimal = Annotated[str | None, typer.Option(help="Decimal mark of --audit: . or ,")]
_Tool = Annotated[
    str | None,
    typer.Option(help="Tool point x,y,z in the flange frame (mm), if not the robot file's."),
]
_Curve = Annotated[
    bool, typer.Option(help="Predict the accuracy against the number of poses (10-200).")
]
_Seed = Annotated[int, typer.Option(help="Seed of the candidate pool.")]
_Workers = Annotated[
    int,
    typer.Option(
        help="Worker processes for the curve's designs (default 1: here; a cluster's start "
        "costs more than it saves on a small machine)."
    ),
]
_Scheduler = Annotated[
    str | None,
    typer.Option(help="Run the curve's designs on a running dask cluster: tcp://HOST:PORT."),
]
_Force = Annotated[bool, typer.Option("--force", help="Replace an earlier plan in --out.")]
_Mix = Annotated[
    str | None,
    typer.Option(
        help="Plan several instruments in one design, NAME:COUNT[:SIGMA_MM] each, e.g. "
        "drawwire:30,ballbar:20:0.005 (replaces --instrument, --poses and --sigma; no curve)."
    ),
]


@app.command()
def plan(
    ctx: typer.Context,
    robot: RobotOpt = "er20_c10",
    instrument: _Instrument = "drawwire",
    bar_length: _BarLength = None,
    planes: _Planes = None,
    points: _Points = None,
    probe_radius: _ProbeRadius = None,
    poses: _Poses = 30,
    out_dir: _OutDir = Path("robcal-plan"),
    anchor: _Anchor = None,
    anchor_region: _AnchorRegion = None,
    stations: _Stations = 1,
    joint_box: _JointBox = None,
    workspace: _Workspace = None,
    floor: _Floor = None,
    singularity: _Singularity = None,
    cable: _Cable = None,
    criterion: _Criterion = "D",
    sigma: SigmaOpt = None,
    candidates: _Candidates = None,
    extras: _Extras = "",
    tolerance: _Tolerance = None,
    audit: _Audit = None,
    config: _Config = None,
    joints: _Joints = None,
    distance: _Distance = None,
    station: _Station = None,
    position: _Position = None,
    joint_unit: JointUnitOpt = None,
    length_unit: LengthUnitOpt = None,
    decimal: _Decimal = None,
    tool: _Tool = None,
    payload: LoadPayloadOpt = None,
    curve: _Curve = True,
    seed: _Seed = 0,
    workers: _Workers = 1,
    scheduler: _Scheduler = None,
    force: _Force = False,
    mix: _Mix = None,
    quiet: QuietOpt = False,
) -> None:
    """Plan a campaign before measuring: which poses, where the anchor, how many are enough."""
    from robcal.planning.candidates import DEFAULT_SINGULARITY, Constraints, joint_box_from_text
    from robcal.planning.request import PlanRequest, run_plan
    from robcal.report.mix_report import MIX_FILES
    from robcal.report.plan_report import PLAN_FILES, write_plan

    try:
        check_output_dir(out_dir, force, MIX_FILES if mix else PLAN_FILES)
        model = with_tool_and_payload(load_robot(robot), tool, payload)
        ext = parse_extras(extras)
        box = (joint_box_from_text(model, joint_box) if joint_box else
               np.stack([model.q_min, model.q_max], axis=1))  # fmt: skip
        cons = Constraints(
            joint_box=box, workspace=length_box(workspace, "--workspace"), floor=floor,
            singularity=DEFAULT_SINGULARITY if singularity is None else (singularity or None),
            cable=parse_range(cable, "--cable"),
        )  # fmt: skip
        cmap = (column_map(config, joints, distance, station, None, joint_unit, length_unit,
                           position, decimal) if audit is not None else None)  # fmt: skip
        request = PlanRequest(
            cons, instrument, poses, parse_anchors(anchor),
            length_box(anchor_region, "--anchor-region"), stations, bar_length, criterion, sigma,
            candidates, ext, tolerance or "", curve, seed, workers, scheduler, audit, cmap,
            planes, points, probe_radius,
        )  # fmt: skip
        if mix is not None:
            _refuse_with_mix(ctx, "instrument", "poses")
            return _plan_mix(model, request, mix, out_dir, force, quiet)
        with status("drawing candidates and planning", quiet) as stage:
            result = run_plan(model, request, progress=stage)
            stage("writing the plan")
            files = write_plan(result, out_dir, force=force)
    except RobcalError as exc:
        fail(str(exc))
        return
    _print_plan(result, files)


def _refuse_with_mix(ctx: typer.Context, *names: str) -> None:
    """Refuse options that ``--mix`` replaces when they were given on the command line."""
    given = [
        f"--{n}"
        for n in names
        if getattr(ctx.get_parameter_source(n), "name", None) == "COMMANDLINE"
    ]
    if given:
        fail(f"--mix names each instrument and its count (NAME:COUNT,...); drop "
             f"{' and '.join(given)}")  # fmt: skip


def _print_plan(result: Any, files: dict[str, Path]) -> None:
    """The set-up, candidates, stations, anchor search or audit, the table, the advice."""
    s = result.setup
    what = (
        f"ballbar distances between pairs of poses {s.bar_length:g} mm apart"
        if s.pairs
        else "draw-wire distances"
        if s.instrument == "drawwire"
        else f"touches of {len(s.labels)} plane(s) ({', '.join(s.labels)})"
        if s.instrument == "plane"
        else f"a ball seated in {len(s.labels)} socket(s) ({', '.join(s.labels)})"
        if s.fixture is not None
        else "laser-tracker positions"
    )
    out.print(f"[bold]Campaign plan[/bold] for {esc(result.robot.name)}: {what}, sigma "
              f"{s.sigma:g} mm per reading, criterion {result.criterion}")  # fmt: skip
    _print_pool(result)
    if result.audit is not None:
        _print_audit(result.audit, result.setup.instrument)
    _print_plan_table(result)
    if result.sentence:
        say(f"[yellow]{esc(result.sentence)}[/yellow]")
    for w in result.warnings:
        say(f"[yellow]warning:[/yellow] {esc(w)}")
    if result.curve:
        cells = "  ".join(f"{c.n_poses}: {c.planned:.3g}/{c.random:.3g}" for c in result.curve)
        say(f"  predicted validation RMS (mm) {against_true(s.instrument)}, planned/random, "
            f"by poses: {cells}")  # fmt: skip
    say("wrote " + wrote(files.values()))
    if s.pairs:
        say("  each row of poses.csv is a pair: measure the bar between pose a and pose b; "
            "robcal.problems.PairProblem calibrates from the readings (Python)")  # fmt: skip
    if s.fixture is not None:
        _print_contact_next(result, files)
    if s.anchors is not None:
        say(f"  next: robcal simulate --poses-file {esc(files['poses.csv'])} checks the plan "
            "against a known truth; then measure the poses, add a 'distance' column (mm) "
            "and run robcal calibrate on the file (it holds 20% of the poses out to "
            "validate: plan for them, or validate with --kfold 5)")  # fmt: skip


def _print_contact_next(result: Any, files: dict[str, Path]) -> None:
    """What a contact plan's validation RMS is of, and the loop through simulate and
    calibrate."""
    from robcal.planning.contact import LABEL_COLUMN, VALIDATION_WORDS

    s = result.setup
    model = s.fixture.model
    told = (
        f"--probe-radius {model.radius:g}"
        if s.instrument == "plane"
        else "".join(f" --distances {a}-{b}:{d:.6g}" for a, b, d in model.distances).strip()
    )
    say(f"  predicted validation RMS: of {esc(VALIDATION_WORDS[s.instrument])}")
    say(f"  next: robcal simulate --instrument {s.instrument} --poses-file "
        f"{esc(files['poses.csv'])} checks the plan against a known truth (the {s.instrument}s "
        f"from plan.json); then make the contacts, keep the '{LABEL_COLUMN[s.instrument]}' "
        f"column, and run robcal calibrate --instrument {s.instrument} {esc(told)} on the "
        "file (it holds 20% of the poses out to validate: plan for them, or validate with "
        "--kfold 5)")  # fmt: skip


def _print_pool(result: Any) -> None:
    """The candidate pool, what is identified, the stations and the anchor search."""
    s, pool = result.setup, result.pool
    rej = ", ".join(f"{k} {v:,}" for k, v in pool.rejected.items() if v) or "none"
    unit = "pairs" if s.pairs else "contacts" if s.fixture is not None else "poses"
    measurable = (f"; {result.n_units:,} measurable pose-station pairs" if s.anchors is not None
                  else "")  # fmt: skip
    out.print(f"  candidates: {pool.q.shape[0]:,} {unit} inside the constraints ({pool.drawn:,} "
              f"poses drawn; rejected: {rej}){measurable}")  # fmt: skip
    out.print(f"  identified: {len(result.free)} parameters; the instrument cannot see "
              f"{len(result.eliminated)} (see plan.json)")  # fmt: skip
    if s.anchors is not None:
        for lab, a in zip(s.labels, s.anchors, strict=True):
            name = f"station {esc(lab)}" if lab else "anchor"
            out.print(f"  {name}: ({a[0]:.1f}, {a[1]:.1f}, {a[2]:.1f}) mm")
    a = result.anchor_search
    if a is not None:
        out.print(f"  anchor search: {a.evaluated} placements tried in the region; criterion "
                  f"{a.chosen_value:.4g} against {a.centre_value:.4g} at the region's centre "
                  f"(predicted validation RMS {against_true(s.instrument)}: "
                  f"{result.planned.validation_rms:.4g} mm, "
                  f"{a.centre_prediction.validation_rms:.4g} mm there)")  # fmt: skip


def _print_audit(audit: dict[str, Any], kind: str) -> None:
    """The audited campaign's prediction and the fit of its readings."""
    m = audit["measured"]
    say(f"  audited campaign: {audit['n_measured']} poses; predicted validation RMS "
        f"{against_true(kind)} {m.validation_rms:.4g} mm, tool point {m.position_rms:.4g} "
        "mm")  # fmt: skip
    if audit["measured_sentence"]:
        say(f"  [yellow]{esc(audit['measured_sentence'])}[/yellow]")
    fit = audit.get("fit")
    if fit is not None:
        words = fit.sentence()
        say(f"  [red]{esc(words)}[/red]" if words else
            f"  a fit of the measured readings leaves {fit.rms:.3g} mm RMS, "
            f"{fit.ratio:.1f}x the stated sigma")  # fmt: skip


def _print_plan_table(result: Any) -> None:
    """Predicted accuracy and each parameter's std: planned and random (and measured)."""
    n = result.q.shape[0]
    preds = [("planned", result.planned), ("random", result.random)]
    title = f"{n} poses: planned and random"
    if result.audit is not None:
        m = result.audit["n_measured"]
        preds = [("measured", result.audit["measured"]), (f"+{n} planned", result.planned),
                 (f"+{n} random", result.random)]  # fmt: skip
        title = f"the {m} measured poses, and with {n} extra poses planned or random"
    t = Table(title=title, title_justify="left")
    t.add_column("")
    for name, _ in preds:
        t.add_column(name, justify="right")
    t.add_column("tolerance", justify="right")
    kind, sigma = result.setup.instrument, result.setup.sigma
    t.add_row("predicted validation RMS vs true (mm)",
              *[f"{p.validation_rms:.4g}" for _, p in preds], "")  # fmt: skip
    t.add_row("predicted validation RMS vs measured (mm)",
              *[f"{with_noise(p.validation_rms, sigma, components(kind)):.4g}" for _, p in preds],
              "")  # fmt: skip
    t.add_row("predicted tool-point error RMS (mm)", *[f"{p.position_rms:.4g}" for _, p in preds],
              "")  # fmt: skip
    c = result.criterion
    t.add_row(f"criterion {c}", *[f"{p.criteria[c]:.4g}" for _, p in preds], "")
    for i, rec in enumerate(result.records):
        tol = "free" if rec.tolerance is None else f"{to_display(rec.tolerance, rec.unit):.3g}"
        cells = []
        for _, p in preds:
            f = p.found[i]
            mark = "" if f.status == "determined" else f" ({f.status.replace('_', ' ')})"
            cells.append(f"{to_display(f.std, rec.unit):.3g}{mark}")
        t.add_row(esc(f"std {rec.name} ({display_unit(rec.unit)})"), *cells, tol)
    out.print(t)
    if kind == "tracker-position":  # per coordinate here; calibrate: the 3D error's length
        first = with_noise(preds[0][1].validation_rms, sigma)
        say(f"  vs true: {against_true(kind)}; vs measured: {against_measured(kind)}, with "
            f"sigma {sigma:g} mm per coordinate; both per coordinate: robcal calibrate "
            "reports the length of each position's error, sqrt(3) times these "
            f"({preds[0][0]}: {math.sqrt(3) * first:.4g} mm vs measured)")  # fmt: skip
        return
    say(f"  vs true: {against_true(kind)}; vs measured: {against_measured(kind)}, with "
        f"sigma {sigma:g} mm per reading: what robcal calibrate reports")  # fmt: skip


def _plan_mix(model: Any, request: Any, mix: str, out_dir: Path, force: bool, quiet: bool) -> None:
    """Plan and write a mix, and print each instrument's prediction: planned jointly, alone,
    planned alone but calibrated together, random."""
    from robcal.planning.mix import run_mix
    from robcal.report.mix_report import validation_words, write_mix

    with status("drawing candidates and planning the mix", quiet):
        result = run_mix(model, request, mix)
        files = write_mix(result, out_dir, force=force)
    out.print(f"[bold]Mixed campaign plan[/bold] for {esc(result.robot.name)}: "
              f"{', '.join(f'{p.setup.instrument} {p.q.shape[0]}' for p in result.parts)}; "
              f"{len(result.free)} parameters identified together, criterion "
              f"{result.criterion} {result.joint_value:.4g} (instruments planned separately: "
              f"{result.separate_value:.4g})")  # fmt: skip
    t = Table(title="predicted validation RMS / tool-point error RMS (mm)", title_justify="left")
    for col in ("", "joint", "alone", "separate", "random"):
        t.add_column(col, justify="right" if col else "left")
    for plan, alone in zip(result.parts, result.alone, strict=True):
        name = plan.setup.instrument
        preds = (result.joint[name], alone, result.separate[name], result.random[name])
        cells = [f"{p.validation_rms:.4g} / {p.position_rms:.4g}" for p in preds]
        t.add_row(f"{name} ({plan.q.shape[0]})", *cells)
    out.print(t)
    for plan in result.parts:
        say(f"  {plan.setup.instrument}: predicted validation RMS "
            f"{against_true(plan.setup.instrument)}, of {esc(validation_words(plan))}")  # fmt: skip
        for w in plan.warnings:
            say(f"  [yellow]warning:[/yellow] {esc(w)}")
    say("  joint: planned together; alone: planned and calibrated alone; separate: planned "
        "alone, calibrated together; random: random units, calibrated together")  # fmt: skip
    say("wrote " + wrote(files.values()))
    say(f"  next: measure each folder's poses.csv, save it with its readings as "
        f"NAME/measured.csv, and run robcal calibrate --campaign "
        f"{esc(files['campaign.yaml'])} (--kfold 5 validates on every unit)")  # fmt: skip
