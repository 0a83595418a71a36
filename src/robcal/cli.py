"""The ``robcal`` command. This module and ``report/`` are the only places that print."""

from __future__ import annotations

import csv
import json
import os
import sys
from dataclasses import fields
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from robcal.errors import InputError, RobcalError
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io import builtin_names, load_robot
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import PointDistance
from robcal.problem import Problem
from robcal.report.plots import study_boxplot
from robcal.robot import is_angle
from robcal.simulation import NOISE_KINDS, default_anchor, sample_configurations
from robcal.study import (
    ALL_METHODS,
    SEED_TABLE3,
    StudyResult,
    StudyRow,
    SummaryRow,
    candidate_parameters,
    noise_study,
    paired_wins,
    run_seed_study,
    summarize,
)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Kinematic calibration of serial robots from distance measurements.",
)
out = Console(highlight=False, width=None if sys.stdout.isatty() else 110)

LABELS = {
    "before": "Before (nominal)",
    "ls": "LS (one linear step)",
    "lm": "LM (iterated)",
    "lm_robust": "Robust LM (Cauchy)",
    "ekf": "EKF",
    "rpf": "RPF alone",
    "ekf+rpf": "EKF+RPF (seed's hybrid)",
}
SEED_LABELS = {"before": "before", "ls": "LS", "ekf": "EKF", "ekf+rpf": "EKF+RPF"}


def _fail(message: str) -> None:
    Console(stderr=True, highlight=False).print(f"robcal: error: {message}", soft_wrap=True)
    raise typer.Exit(2)


def _display(name: str, value: float) -> str:
    """A parameter value in display units: degrees for angles, mm for lengths."""
    return f"{np.degrees(value):+.5f}" if is_angle(name) else f"{value:+.4f}"


def _display_unit(name: str, unit: str) -> str:
    return "deg" if is_angle(name) else unit


def _parse_xyz(text: str | None, option: str = "--anchor") -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option} must be three numbers x,y,z in mm, got {text!r}") from None
    if len(values) != 3:
        raise InputError(f"{option} must be three numbers x,y,z in mm, got {text!r}")
    return values[0], values[1], values[2]


def _print_identifiability(report: IdentifiabilityReport, title: str) -> None:
    s = report.singular_values
    out.print(f"[bold]{title}[/bold]")
    out.print(
        f"  {len(report.candidates)} candidate parameters, "
        f"numerical rank [bold]{report.rank}[/bold]"
        f" (singular values of the column-scaled Jacobian above {report.rtol:g} x the largest)"
    )
    if report.rank < s.size:
        gap = s[report.rank] / s[0]
        out.print(
            f"  smallest kept singular value {s[report.rank - 1] / s[0]:.3g}, "
            f"largest dropped {gap:.3g} (relative)"
        )
    if report.weak:
        out.print(
            f"  [yellow]warning:[/yellow] {len(report.weak)} singular value(s) between "
            f"{report.rtol:g} and 1e-6: those directions are barely identifiable"
        )
    out.print(f"  identified subset ({len(report.chosen)}): {', '.join(report.chosen)}")
    out.print(f"  condition number of the subset (column-scaled): {report.condition_number:.1f}")
    if report.eliminated:
        out.print("  eliminated:")
        for e in report.eliminated:
            out.print(f"    - {e.reason}", soft_wrap=True)


def _stats_cells(stats: Any) -> list[str]:
    return [f"{stats.max:.4f}", f"{stats.mean:.4f}", f"{stats.rms:.4f}"]


def _print_study(res: StudyResult) -> None:
    sc = res.scenario
    noise = sc.noise
    out.print(
        f"[bold]robcal demo[/bold]: the seed's distance calibration of the "
        f"{sc.nominal.name.upper().replace('_', '-')}, simulated (seed {res.seed})"
    )
    out.print(
        f"  true robot = nominal + seed Table 2 errors; {sc.n_identify} poses identify, "
        f"{sc.n_validate} validate, uniform in the seed's joint ranges"
    )
    out.print(
        f"  noise: {noise.kind} {noise.scale:g} mm (std {noise.std:.4f} mm) on each distance; "
        f"true anchor at ({', '.join(f'{v:g}' for v in sc.anchor)}) mm, unknown to the estimators"
    )
    out.print()
    _print_identifiability(
        res.report,
        "Identifiability (parameter subset: "
        f"{'seed eq. 28' if res.subset_source == 'seed' else res.subset_source})",
    )
    out.print()
    table = Table(title="Validation distance error (mm), beside the seed's Table 3")
    table.add_column("Method")
    for col in ("Max", "Mean", "RMS", "RMS vs true", "RMS 1000 fresh", "Wall (ms)"):
        table.add_column(col, justify="right")
    for name, m in res.methods.items():
        table.add_row(
            LABELS.get(name, name),
            *_stats_cells(m.validation_measured),
            f"{m.validation_true.rms:.4f}",
            f"{m.fresh_true.rms:.4f}",
            f"{m.wall_s * 1e3:.1f}" if m.estimate is not None else "-",
        )
    for name, seed in SEED_TABLE3.items():
        table.add_row(
            f"[dim]seed: {SEED_LABELS[name]}[/dim]",
            *(f"[dim]{seed[k]:.4f}[/dim]" for k in ("max", "mean", "rms")),
            "", "", "",
            end_section=False,
        )  # fmt: skip
    out.print(table)
    out.print(
        f"  'RMS vs true': against noise-free distances. Noise alone gives an RMS of about "
        f"{noise.std:.4f} mm against measured distances."
    )
    for sentence in verdict(res):
        out.print(f"  {sentence}", soft_wrap=True)
    out.print()
    ptable = Table(title="Identified against true parameter errors (LM)")
    for col in ("Parameter", "Unit", "True error", "Identified", "Std", "(id - true)/std"):
        ptable.add_column(col, justify="right" if col != "Parameter" else "left")
    for p in res.parameters:
        scale = np.degrees(1.0) if is_angle(p.name) else 1.0
        ptable.add_row(
            p.name,
            _display_unit(p.name, p.unit),
            _display(p.name, p.true),
            _display(p.name, p.identified),
            f"{p.std * scale:.5f}",
            f"{p.z:+.2f}",
        )
    out.print(ptable)
    if res.subset_source != "seed":
        out.print(
            "  With a subset other than the seed's, kept parameters absorb eliminated ones, so "
            "their identified errors need not equal the true ones."
        )


def verdict(res: StudyResult) -> list[str]:
    """Plain sentences: which method won on this data, and how the seed's claim fares."""
    fitted = {k: v for k, v in res.methods.items() if v.estimate is not None}
    if not fitted:
        return []
    win = min(fitted.values(), key=lambda m: m.validation_true.rms)
    lines = [
        f"On this data {LABELS.get(win.method, win.method)} predicts the true distances best "
        f"({win.validation_true.rms:.4f} mm RMS)."
    ]
    hybrid, lm = fitted.get("ekf+rpf"), fitted.get("lm")
    if hybrid is not None and lm is not None:
        seed = SEED_TABLE3["ekf+rpf"]
        reached = (
            hybrid.validation_measured.mean <= seed["mean"]
            and hybrid.validation_measured.rms <= seed["rms"]
        )
        better = hybrid.validation_true.rms < lm.validation_true.rms
        lines.append(
            f"EKF+RPF: {hybrid.validation_measured.rms:.4f} mm RMS against measured distances, "
            f"{'within' if reached else 'outside'} the seed's own {seed['rms']:.4f} mm; against "
            f"the true distances it is {'better' if better else 'worse'} than LM "
            f"({hybrid.validation_true.rms:.4f} vs {lm.validation_true.rms:.4f} mm) and took "
            f"{hybrid.wall_s / max(lm.wall_s, 1e-9):.0f}x LM's time."
        )
    return lines


def _study_json(res: StudyResult) -> dict[str, Any]:
    methods = {
        name: {
            "validation_measured": m.validation_measured.as_dict(),
            "validation_true": m.validation_true.as_dict(),
            "fresh_true": m.fresh_true.as_dict(),
            "wall_s": m.wall_s,
            **(
                {"iterations": m.estimate.iterations, "converged": m.estimate.converged}
                if m.estimate is not None
                else {}
            ),
        }
        for name, m in res.methods.items()
    }
    return {
        "seed": res.seed,
        "rank": res.report.rank,
        "n_identify": res.scenario.n_identify,
        "n_validate": res.scenario.n_validate,
        "subset": list(res.subset),
        "subset_source": res.subset_source,
        "condition_number": res.report.condition_number,
        "noise": {"kind": res.scenario.noise.kind, "scale_mm": res.scenario.noise.scale},
        "anchor_mm": list(res.scenario.anchor),
        "units": "distances and lengths in mm, angles in rad, wall times in s",
        "methods": methods,
        "seed_table3": SEED_TABLE3,
        "parameters": [
            {
                "name": p.name,
                "unit": p.unit,
                "true_error": p.true,
                "identified_error": p.identified,
                "std": p.std,
                "z": p.z,
            }
            for p in res.parameters
        ],
    }


@app.command()
def demo(
    seed: Annotated[int, typer.Option(help="Seed of the random generator (poses and noise).")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
    subset: Annotated[
        str,
        typer.Option(
            help="'seed' (its eq. 28), 'auto' (robcal's SVD choice) or names, comma-separated."
        ),
    ] = "seed",
    anchor: Annotated[
        str | None, typer.Option(help="True anchor x,y,z in mm (default: see robcal.simulation).")
    ] = None,
) -> None:
    """Run the seed's study: calibrate the simulated ER20-C10 from distances alone."""
    try:
        robot = load_robot("er20_c10")
        kwargs: dict[str, Any] = {}
        a = _parse_xyz(anchor)
        if a is not None:
            kwargs["anchor"] = a
        chosen: str | list[str] = subset if subset in ("seed", "auto") else subset.split(",")
        res = run_seed_study(robot, seed=seed, subset=chosen, **kwargs)
    except RobcalError as exc:
        _fail(str(exc))
        return
    if as_json:
        sys.stdout.write(json.dumps(_study_json(res)) + "\n")
    else:
        _print_study(res)


@app.command()
def identifiability(
    robot: Annotated[
        str, typer.Option(help="Built-in robot name or robot YAML file.")
    ] = "er20_c10",
    poses: Annotated[
        int, typer.Option(help="Random calibration poses within the joint limits.")
    ] = 50,
    seed: Annotated[int, typer.Option(help="Seed of the pose generator.")] = 0,
    anchor: Annotated[str | None, typer.Option(help="Anchor x,y,z in mm.")] = None,
    extras: Annotated[
        str, typer.Option(help="Extra candidates, comma-separated: tool, offset, scale.")
    ] = "",
    subset: Annotated[
        str | None,
        typer.Option(help="Your own subset, comma-separated names: checked for full rank."),
    ] = None,
    method: Annotated[str, typer.Option(help="Subset choice: 'ordered' or 'qr'.")] = "ordered",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Which parameters distances to one anchor can identify, and why the others cannot."""
    try:
        model = load_robot(robot)
        if poses < 1:
            raise InputError(f"--poses must be at least 1, got {poses}")
        a = _parse_xyz(anchor) or default_anchor(model)
        rng = np.random.default_rng(seed)
        q = sample_configurations(rng, np.stack([model.q_min, model.q_max], axis=1), poses)
        sensor = PointDistance(a)
        names = candidate_parameters(model)
        for extra in filter(None, (e.strip() for e in extras.split(","))):
            if extra == "tool":
                names += ["tool.x", "tool.y", "tool.z"]
            elif extra in ("offset", "scale"):
                names.append(f"sensor.{extra}")
            else:
                raise InputError(f"--extras: unknown {extra!r}; expected tool, offset or scale")
        problem = Problem(model, sensor, q, sensor.predict(tool_points(model, q)), tuple(names))
        report = analyze(problem, subset=subset.split(",") if subset else None, method=method)
    except RobcalError as exc:
        _fail(str(exc))
        return
    if as_json:
        doc = {
            "robot": model.name,
            "poses": poses,
            "anchor_mm": list(a),
            "candidates": list(report.candidates),
            "singular_values": report.singular_values.tolist(),
            "rank": report.rank,
            "rtol": report.rtol,
            "chosen": list(report.chosen),
            "condition_number": report.condition_number,
            "eliminated": [
                {"name": e.name, "partners": [list(p) for p in e.partners], "reason": e.reason}
                for e in report.eliminated
            ],
        }
        sys.stdout.write(json.dumps(doc) + "\n")
        return
    out.print(
        f"Robot {model.name}: distances from the tool point to an anchor at "
        f"({', '.join(f'{v:g}' for v in a)}) mm, {poses} random poses within the joint limits"
    )
    _print_identifiability(report, "Identifiability at the nominal model")


@app.command()
def study(
    seeds: Annotated[int, typer.Option(help="Seeds (simulated data sets) per noise model.")] = 20,
    poses: Annotated[int, typer.Option(help="Identification poses per data set (seed: 50).")] = 50,
    noise: Annotated[
        str, typer.Option(help="Noise models, comma-separated, or 'all': " + ", ".join(NOISE_KINDS))
    ] = "all",
    methods: Annotated[
        str, typer.Option(help="Methods, comma-separated, or 'all': " + ", ".join(ALL_METHODS))
    ] = "all",
    out_dir: Annotated[
        Path, typer.Option("--out", help="Folder for study.csv and study.png.")
    ] = Path("robcal-study"),
    workers: Annotated[int, typer.Option(help="Worker processes (default: all cores).")] = 0,
) -> None:
    """Every method on many simulated data sets of the seed scenario, under four noise models."""
    try:
        robot = load_robot("er20_c10")
        kinds = list(NOISE_KINDS) if noise == "all" else [k.strip() for k in noise.split(",")]
        bad = [k for k in kinds if k not in NOISE_KINDS]
        if bad:
            raise InputError(f"--noise: unknown {bad}; expected {', '.join(NOISE_KINDS)}")
        names = list(ALL_METHODS) if methods == "all" else [m.strip() for m in methods.split(",")]
        bad = [m for m in names if m not in ALL_METHODS]
        if bad:
            raise InputError(f"--methods: unknown {bad}; expected {', '.join(ALL_METHODS)}")
        if seeds < 1 or poses < 1:
            raise InputError("--seeds and --poses must be at least 1")
        out_dir.mkdir(parents=True, exist_ok=True)
    except (RobcalError, OSError) as exc:
        _fail(str(exc))
        return
    n_workers = workers if workers > 0 else (os.cpu_count() or 1)
    err = Console(stderr=True)
    with Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err,
    ) as bar:
        task = bar.add_task(f"{len(kinds)} noise models x {seeds} seeds", total=len(kinds) * seeds)
        rows = noise_study(
            robot,
            range(seeds),
            kinds,
            names,
            n_identify=poses,
            workers=n_workers,
            progress=lambda done, total: bar.update(task, completed=done),
        )
    csv_path = out_dir / "study.csv"
    with csv_path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow([f.name for f in fields(StudyRow)])
        for r in rows:
            writer.writerow([getattr(r, f.name) for f in fields(StudyRow)])
    png = study_boxplot(rows, out_dir / "study.png", noise_floor=None)
    summary = summarize(rows)
    table = Table(title=f"Validation RMS against true distances (mm), {seeds} seeds, {poses} poses")
    for col in ("Method", "Noise", "Median", "P10", "P90", "Median wall (ms)"):
        table.add_column(col, justify="left" if col in ("Method", "Noise") else "right")
    for row in summary:
        table.add_row(
            LABELS.get(row.method, row.method),
            row.noise,
            f"{row.median:.4f}",
            f"{row.p10:.4f}",
            f"{row.p90:.4f}",
            f"{row.median_wall_s * 1e3:.1f}",
        )
    out.print(table)
    for sentence in study_verdict(summary, rows):
        out.print(f"  {sentence}", soft_wrap=True)
    out.print(f"  wrote {csv_path} and {png}")


def study_verdict(summary: list[SummaryRow], rows: list[StudyRow]) -> list[str]:
    """Plain sentences on a noise study: the best method per noise model, the seed's hybrid
    against LM data set by data set, and robustness to outliers."""
    lines = []
    by = {(r.method, r.noise): r for r in summary}
    fitted = [r for r in summary if r.method != "before"]
    for kind in dict.fromkeys(r.noise for r in summary):
        best = min((r for r in fitted if r.noise == kind), key=lambda r: r.median)
        lines.append(
            f"{kind}: best median is {LABELS.get(best.method, best.method)} ({best.median:.4f} mm)."
        )
    for kind in dict.fromkeys(r.noise for r in summary):
        hybrid, lm = by.get(("ekf+rpf", kind)), by.get(("lm", kind))
        if hybrid is not None and lm is not None:
            wins, n = paired_wins(rows, "ekf+rpf", "lm", kind)
            lines.append(
                f"{kind}: EKF+RPF against LM, median {hybrid.median:.4f} vs {lm.median:.4f} mm; "
                f"EKF+RPF was closer to the truth on {wins} of {n} data sets, at "
                f"{hybrid.median_wall_s / max(lm.median_wall_s, 1e-9):.0f}x the time."
            )
    if any(r.noise == "gaussian_outliers" for r in fitted) and any(
        r.noise == "gaussian" for r in fitted
    ):
        best = min((r for r in fitted if r.noise == "gaussian_outliers"), key=lambda r: r.median)
        clean = by.get((best.method, "gaussian"))
        if clean is not None:
            ratio = best.median / clean.median
            lines.append(
                f"With 5% outliers the best method, {LABELS.get(best.method, best.method)}, has "
                f"{ratio:.2f}x its median without outliers (Gaussian noise of the same variance)"
                f": {'within' if ratio <= 1.5 else 'beyond'} the 1.5x target."
            )
    return lines


def _names(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in text.split(",") if t.strip())


@app.command()
def calibrate(
    robot: Annotated[str, typer.Option(help="Built-in robot name or robot YAML file.")],
    data: Annotated[Path, typer.Option(help="Measurements: .csv, .xlsx or .parquet.")],
    method: Annotated[str, typer.Option(help="lm, lm_robust, ls, ekf, rpf or ekf+rpf.")] = "lm",
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the outputs.")] = Path(
        "robcal-calibration"
    ),
    config: Annotated[
        Path | None, typer.Option(help="YAML column map (columns: joints, distance, ...).")
    ] = None,
    joints: Annotated[str | None, typer.Option(help="Joint columns, comma-separated.")] = None,
    distance: Annotated[str | None, typer.Option(help="Distance column.")] = None,
    station: Annotated[str | None, typer.Option(help="Station column (several anchors).")] = None,
    tcp: Annotated[
        str | None, typer.Option(help="Controller TCP columns x,y,z, for a consistency check.")
    ] = None,
    joint_unit: Annotated[str | None, typer.Option(help="deg (default) or rad.")] = None,
    length_unit: Annotated[str | None, typer.Option(help="mm (default) or m.")] = None,
    position: Annotated[
        str | None,
        typer.Option(help="Tracker position columns x,y,z: calibrate from positions instead."),
    ] = None,
    decimal: Annotated[str | None, typer.Option(help="Decimal mark of a CSV: . or ,")] = None,
    holdout: Annotated[float, typer.Option(help="Fraction of poses kept for validation.")] = 0.2,
    kfold: Annotated[int, typer.Option(help="k-fold cross-validation instead (k > 1).")] = 0,
    extras: Annotated[str, typer.Option(help="Also identify: tool, offset, scale, beta.")] = "",
    subset: Annotated[str | None, typer.Option(help="Identify exactly these names.")] = None,
    drop_outliers: Annotated[
        bool, typer.Option("--drop-outliers", help="Leave out suspected outliers (listed).")
    ] = False,
    min_move: Annotated[
        float, typer.Option(help="Minimum tool move between consecutive poses (mm); 0: off.")
    ] = 10.0,
    seed: Annotated[int, typer.Option(help="Seed of the hold-out split.")] = 0,
    tool: Annotated[
        str | None,
        typer.Option(help="Tool point x,y,z in the flange frame (mm), if not the file's."),
    ] = None,
) -> None:
    """Calibrate a robot from a measurement file and write model, report and plots."""
    from robcal.calibration import CalibrationOptions
    from robcal.calibration import calibrate as run_calibration
    from robcal.io.dataset import ColumnMap, load_column_map, read_dataset
    from robcal.report.calibration_report import result_to_dict, write_outputs

    err = Console(stderr=True)
    try:
        model = load_robot(robot)
        if tool is not None:
            xyz = _parse_xyz(tool, "--tool")
            assert xyz is not None
            model = model.with_tool(xyz)
        cmap = load_column_map(config) if config else ColumnMap()
        cmap = ColumnMap(
            joints=_names(joints) if joints else cmap.joints,
            distance=distance or cmap.distance,
            station=station or cmap.station,
            tcp=tuple(_names(tcp)) if tcp else cmap.tcp,  # type: ignore[arg-type]
            joint_unit=joint_unit or cmap.joint_unit,
            length_unit=length_unit or cmap.length_unit,
            position=tuple(_names(position)) if position else cmap.position,  # type: ignore[arg-type]
            decimal=decimal or cmap.decimal,
        )
        if cmap.tcp is not None and len(cmap.tcp) != 3:
            raise InputError("--tcp needs three column names x,y,z")
        if cmap.position is not None and len(cmap.position) != 3:
            raise InputError("--position needs three column names x,y,z")
        options = CalibrationOptions(
            method=method, holdout=holdout, kfold=kfold, extras=_names(extras),
            subset=_names(subset) if subset else None, drop_outliers=drop_outliers,
            seed=seed, min_move_mm=min_move,
        )  # fmt: skip
        dataset = read_dataset(data, model.n_joints, cmap)
        with err.status("calibrating") as status:
            result = run_calibration(
                model, dataset, options, progress=lambda stage: status.update(stage)
            )
            status.update("writing the report")
            files = write_outputs(result, out_dir)
    except RobcalError as exc:
        _fail(str(exc))
        return
    d = result_to_dict(result)
    v = d["validation"]
    out.print(
        f"[bold]{model.name}[/bold] from {dataset.path}: {dataset.n_poses} poses "
        f"({len(result.calibration_rows)} to identify), method {method}"
    )
    _print_identifiability(result.report, "Identifiability")
    table = Table(title=f"Validation {d['measurements']} error (mm), {v['kind']}")
    for col in ("", "Max", "Mean", "RMS"):
        table.add_column(col, justify="left" if not col else "right")
    for label, key in (("before (nominal)", "before"), ("after (calibrated)", "after")):
        table.add_row(label, *(f"{v[key][k]:.4f}" for k in ("max", "mean", "rms")))
    out.print(table)
    out.print(f"  RMS reduced by {100 * v['rms_reduction']:.1f}%")
    ptable = Table(title="Identified parameter errors")
    for col in ("Parameter", "Unit", "Nominal", "Error", "Std"):
        ptable.add_column(col, justify="left" if col == "Parameter" else "right")
    for p in d["parameters"]:
        ptable.add_row(p["name"], p["unit"], f"{p['nominal']:.6g}", f"{p['error']:+.5f}",
                       f"{p['std']:.5f}")  # fmt: skip
    out.print(ptable)
    for a, b, rho in result.correlations:
        out.print(f"  [yellow]correlated:[/yellow] {a} and {b} (rho = {rho:+.3f})")
    for s in result.outliers + result.tcp_flags:
        kept = "left out" if s.row in result.dropped_rows else "kept"
        out.print(f"  [yellow]suspect row {s.row}[/yellow] ({kept}): {s.reason}")
    for w in result.warnings:
        out.print(f"  [yellow]warning:[/yellow] {w}")
    out.print(f"  wrote {', '.join(str(p) for p in files.values())}")


@app.command()
def simulate(
    robot: Annotated[
        str, typer.Option(help="Built-in robot name or robot YAML file.")
    ] = "er20_c10",
    poses: Annotated[int, typer.Option(help="Number of poses.")] = 100,
    stations: Annotated[int, typer.Option(help="Number of draw-wire stations.")] = 1,
    errors: Annotated[
        str, typer.Option(help="'seed' (Table 2, er20_c10 only) or 'random'.")
    ] = "random",
    noise: Annotated[float, typer.Option(help="Uniform noise half-width (mm).")] = 0.02,
    offset: Annotated[float, typer.Option(help="Sensor zero offset of every station (mm).")] = 0.0,
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the files.")] = Path(
        "robcal-simulation"
    ),
    fmt: Annotated[str, typer.Option("--format", help="csv, xlsx or parquet.")] = "csv",
    seed: Annotated[int, typer.Option(help="Seed of the generator.")] = 0,
) -> None:
    """Write a synthetic measurement file with the true robot beside it, to test any data path."""
    from robcal.io.dataset import write_dataset
    from robcal.io.robot_file import robot_to_yaml
    from robcal.simulation import SEED_ERRORS, NoiseModel, random_errors, simulate_stations

    try:
        nominal = load_robot(robot)
        if fmt not in ("csv", "xlsx", "parquet"):
            raise InputError(f"--format must be csv, xlsx or parquet, got {fmt!r}")
        if poses < 1 or stations < 1:
            raise InputError("--poses and --stations must be at least 1")
        rng = np.random.default_rng(seed)
        if errors == "seed":
            if nominal.name != "er20_c10":
                raise InputError("--errors seed applies to er20_c10 only; use --errors random")
            errs = dict(SEED_ERRORS)
        elif errors == "random":
            errs = random_errors(nominal, rng)
        else:
            raise InputError(f"--errors must be 'seed' or 'random', got {errors!r}")
        sim = simulate_stations(
            nominal, errs, poses, rng, n_stations=stations,
            noise=NoiseModel("uniform", noise), offsets=(offset,) * stations,
        )  # fmt: skip
        out_dir.mkdir(parents=True, exist_ok=True)
    except (RobcalError, OSError) as exc:
        _fail(str(exc))
        return
    data_path = write_dataset(
        out_dir / f"data.{fmt}",
        sim.q,
        sim.measured,
        [sim.labels[k] for k in sim.station] if stations > 1 else None,
        extra={"true_distance": sim.true},
    )
    (out_dir / "true_robot.yaml").write_text(
        robot_to_yaml(sim.true_robot, f"true robot of a robcal simulation (seed {seed})")
    )
    truth = {
        "units": "mm, deg",
        "errors": {k: float(np.degrees(v)) if is_angle(k) else v for k, v in errs.items()},
        "stations": {
            label: {"anchor": list(s.anchor), "offset": s.offset, "scale": s.scale}
            for label, s in zip(sim.labels, sim.sensors, strict=True)
        },
        "noise": {"kind": "uniform", "half_width_mm": noise},
    }
    (out_dir / "truth.json").write_text(json.dumps(truth, indent=2))
    out.print(
        f"wrote {data_path} ({poses} poses, {stations} station(s)), "
        f"{out_dir / 'true_robot.yaml'} and {out_dir / 'truth.json'}"
    )


@app.command()
def compensate(
    model: Annotated[Path, typer.Option(help="Calibrated robot YAML (from robcal calibrate).")],
    targets: Annotated[
        Path,
        typer.Option(help="Targets: joint programs (j1..jN, deg) or tool positions (x, y, z, mm)."),
    ],
    nominal: Annotated[
        str | None,
        typer.Option(
            help="The controller's nominal robot (default: the built-in the model "
            "was calibrated from)."
        ),
    ] = None,
    out_file: Annotated[
        Path, typer.Option("--out", help="CSV of corrected joint commands.")
    ] = Path("compensated.csv"),
    match: Annotated[str, typer.Option(help="pose (default) or position.")] = "pose",
) -> None:
    """Corrected joint commands that make the calibrated robot reach the nominal targets."""
    import pandas as pd

    from robcal.compensation import compensate_joints, compensate_positions
    from robcal.io.dataset import read_targets

    try:
        calibrated = load_robot(model)
        base = nominal or calibrated.name.removesuffix("_calibrated")
        if base not in builtin_names() and nominal is None:
            raise InputError(f"{model}: name the nominal robot with --nominal")
        nominal_robot = load_robot(base)
        if match not in ("pose", "position"):
            raise InputError(f"--match must be pose or position, got {match!r}")
        wanted = read_targets(targets, nominal_robot.n_joints)
        if wanted.positions is not None:
            result = compensate_positions(nominal_robot, calibrated, wanted.positions, wanted.q)
            kind = "tool positions"
        else:
            assert wanted.q is not None
            how: Literal["pose", "position"] = "pose" if match == "pose" else "position"
            result = compensate_joints(nominal_robot, calibrated, wanted.q, match=how)
            kind = "joint programs"
    except RobcalError as exc:
        _fail(str(exc))
        return
    frame = pd.DataFrame(
        np.degrees(result.q), columns=[f"j{k + 1}" for k in range(result.q.shape[1])]
    )
    frame["predicted_error_mm"] = result.predicted_error
    frame["ok"] = result.ok
    frame["reason"] = list(result.reasons)
    frame.to_csv(out_file, index=False, float_format="%.10g")
    n = result.q.shape[0]
    out.print(
        f"{n} {kind}: {n - result.n_refused} compensated (largest predicted residual "
        f"{float(np.max(result.predicted_error[result.ok], initial=0.0)):.2e} mm), "
        f"{result.n_refused} refused; wrote {out_file}"
    )
    for reason in result.reasons:
        if reason:
            out.print(f"  [yellow]refused:[/yellow] {reason}", soft_wrap=True)
    if result.n_refused:
        raise typer.Exit(1)


@app.command()
def robots() -> None:
    """List the built-in robot models and their sources."""
    table = Table(title="Built-in robots")
    table.add_column("Name")
    table.add_column("Joints", justify="right")
    table.add_column("Source")
    for name in builtin_names():
        r = load_robot(name)
        table.add_row(name, str(r.n_joints), r.source)
    out.print(table)


def main() -> None:
    """Entry point of the ``robcal`` console script."""
    app()


if __name__ == "__main__":
    main()
