"""``robcal batch``: many campaigns at once; one folder per file, the fleet table and the
parameters that drifted (written with :mod:`robcal.report.fleet_report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from robcal.cli import options as o
from robcal.cli.application import app
from robcal.cli.options import CalibrateArgs, QuietOpt, calibration_setup
from robcal.cli.progress import bar
from robcal.cli.ui import esc, fail, out, say, wrote
from robcal.errors import InputError, RobcalError

_D = CalibrateArgs  # the shared options' defaults


@app.command()
def batch(
    *,
    data: Annotated[
        list[str],
        typer.Option(
            help="Measurement files: a path or a quoted pattern ('runs/*.csv', 'runs/**/data.csv'"
            "); repeat for more."
        ),
    ],
    out_dir: Annotated[
        Path,
        typer.Option("--out", help="Folder for one folder per file and the fleet table."),
    ] = Path("robcal-batch"),
    drift: Annotated[
        str,
        typer.Option(
            help="Compare each campaign's parameters with the fleet's median (default) or "
            "with the previous file's (one robot over time, files sorting by date)."
        ),
    ] = "median",
    workers: Annotated[
        int | None, typer.Option(help="Worker processes (default: one per core).")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Address of a running dask scheduler, tcp://HOST:PORT (the workers must see "
            "the data files and --out)."
        ),
    ] = None,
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
    solver: o.SolverOpt = _D.solver, segments: o.SegmentsOpt = _D.segments,
    quiet: QuietOpt = False,
) -> None:  # fmt: skip
    """Calibrate many campaigns (a fleet, or one robot over weeks): one folder per file, the fleet
    table, the parameters that drifted."""
    from robcal.batch import DRIFT_REFERENCES, find_files, run_batch
    from robcal.report.fleet_report import write_fleet

    args = CalibrateArgs.of(locals())
    try:
        if drift not in DRIFT_REFERENCES:
            raise InputError(f"--drift must be {' or '.join(DRIFT_REFERENCES)}, got {drift!r}")
        if workers is not None and workers < 1:
            raise InputError(f"--workers must be at least 1, got {workers}")
        model, cmap, options = calibration_setup(args)
        paths, notes = find_files(data, out_dir)
        with bar(f"calibrating {len(paths)} file(s)", len(paths), quiet) as progress:
            result = run_batch(
                model, paths, cmap, options, out_dir, force=args.force, reference=drift,
                workers=workers, scheduler=scheduler, progress=progress, notes=notes,
                write=write_fleet,
            )  # fmt: skip
    except RobcalError as exc:
        fail(str(exc))
        return
    _print_batch(result)
    _finish_batch(result, args.strict)


def _print_batch(result: Any) -> None:
    """The fleet table, the failed files with their reasons, the drift, the files written."""
    from robcal.report.fleet_report import move_text

    table = Table(title=f"{esc(result.robot)}: validation RMS (mm) of {len(result.campaigns)} "
                  "campaigns", title_justify="left")  # fmt: skip
    for col in ("File", "Status", "Poses", "Nominal", "Tool fitted", "Calibrated", "Drifted"):
        table.add_column(col, justify="left" if col in ("File", "Status", "Drifted") else "right")
    for c in result.campaigns:
        status = c.status if c.status == "ok" else f"[red]{c.status}[/red]"
        cells = [f"{x:.4f}" if np.isfinite(x) else "-" for x in (c.before_rms, c.tool_rms,
                                                                 c.after_rms)]  # fmt: skip
        drifted = "; ".join(move_text(d, m) for d, m in result.drifted_in(c.name))
        table.add_row(esc(c.name), status, str(c.n_poses) if c.status != "failed" else "-",
                      *cells, esc(drifted))  # fmt: skip
    out.print(table)
    for note in result.notes:
        say(f"  note: {esc(note)}")
    for c in result.campaigns:
        if c.status != "ok":
            say(f"  [red]{c.status}[/red] {esc(c.name)}: {esc(c.reason)}")
    n_moves = sum(len(d.drifted) for d in result.drift)
    rule = ("the fleet's median" if result.reference == "median" else
            "the previous campaign")  # fmt: skip
    say(f"  drift: {n_moves} parameter move(s) beyond {result.sigmas:g} combined sigmas "
        f"from {rule} (the rule is in fleet.html)")  # fmt: skip
    say(f"  wrote {wrote(result.files.values())} and one folder per file")


def _finish_batch(result: Any, strict: bool) -> None:
    """Exit status 1, with a red line, when a file failed or was kept back, or (``--strict``) a
    campaign has an implausible change."""
    failed, kept = len(result.with_status("failed")), len(result.with_status("kept-back"))
    implausible = [c.name for c in result.campaigns if c.implausible] if strict else []
    if failed or kept:
        out.print(f"[red]{failed} of {len(result.campaigns)} file(s) failed and {kept} were kept "
                  "back (the fit did not help, or the model is not handed out); exit status "
                  "1[/red]")  # fmt: skip
    if implausible:
        out.print(f"[red]--strict: implausible changes in {esc(', '.join(implausible))}; exit "
                  "status 1[/red]")  # fmt: skip
    if failed or kept or implausible:
        raise typer.Exit(1)
