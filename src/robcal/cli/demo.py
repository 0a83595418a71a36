"""``robcal demo``: the paper's simulated study of the ER20-C10, printed or as JSON."""

from __future__ import annotations

import json
import sys
from typing import Annotated, Any

import typer
from rich.table import Table

from robcal.cli.application import app
from robcal.cli.options import SUBSET_PAPER, QuietOpt
from robcal.cli.parse import parse_xyz
from robcal.cli.progress import status
from robcal.cli.ui import display, esc, fail, out, print_identifiability, say, stats_cells
from robcal.errors import RobcalError
from robcal.io import load_robot
from robcal.report.study_report import PAPER_ROW_LABELS, label, study_json, verdict
from robcal.study import SEED_TABLE3, StudyResult, run_seed_study
from robcal.units import display_unit, to_display


@app.command()
def demo(
    seed: Annotated[int, typer.Option(help="Seed of the random generator (poses and noise).")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
    subset: Annotated[
        str,
        typer.Option(
            help="'paper' or 'seed' (the paper's eq. 28), 'auto' (robcal's SVD choice) or "
            "names, comma-separated."
        ),
    ] = "paper",
    anchor: Annotated[
        str | None, typer.Option(help="True anchor x,y,z in mm (default: see robcal.simulation).")
    ] = None,
    quiet: QuietOpt = False,
) -> None:
    """Run the paper's study: calibrate the simulated ER20-C10 from distances alone."""
    try:
        robot = load_robot("er20_c10")
        kwargs: dict[str, Any] = {}
        a = parse_xyz(anchor)
        if a is not None:
            kwargs["anchor"] = a
        chosen: str | list[str] = (
            "seed" if subset in SUBSET_PAPER else subset if subset == "auto" else subset.split(",")
        )
        with status("simulating the data", quiet) as stage:
            res = run_seed_study(robot, seed=seed, subset=chosen, progress=stage, **kwargs)
    except RobcalError as exc:
        fail(str(exc))
        return
    if as_json:
        sys.stdout.write(json.dumps(study_json(res)) + "\n")
    else:
        print_study(res)


def _print_scenario(res: StudyResult) -> None:
    """The demo's first lines: robot, data, noise and anchor of the simulated study."""
    sc = res.scenario
    noise = sc.noise
    out.print(
        f"[bold]robcal demo[/bold]: the hybrid identification paper's distance calibration of "
        f"the {sc.nominal.name.upper().replace('_', '-')}, simulated (seed {res.seed})"
    )
    out.print(
        f"  true robot = nominal + the paper's Table 2 errors; {sc.n_identify} poses identify, "
        f"{sc.n_validate} validate, uniform in the paper's joint ranges"
    )
    out.print(
        f"  noise: {noise.kind} {noise.scale:g} mm (std {noise.std:.4f} mm) on each distance; "
        f"true anchor at ({', '.join(f'{v:g}' for v in sc.anchor)}) mm, unknown to the estimators"
    )


def _method_table(res: StudyResult) -> Table:
    """Validation errors of every method, with the paper's Table 3 beside them (mm)."""
    table = Table(title="Validation distance error (mm), beside the paper's Table 3")
    table.add_column("Method")
    for col in ("Max", "Mean", "RMS", "RMS vs true", "RMS 1000 fresh", "Wall (ms)"):
        table.add_column(col, justify="right")
    for name, m in res.methods.items():
        table.add_row(
            label(name),
            *stats_cells(m.validation_measured),
            f"{m.validation_true.rms:.4f}",
            f"{m.fresh_true.rms:.4f}",
            f"{m.wall_s * 1e3:.1f}" if m.estimate is not None else "-",
        )
    for name, paper in SEED_TABLE3.items():
        table.add_row(
            f"[dim]paper: {PAPER_ROW_LABELS[name]}[/dim]",
            *(f"[dim]{paper[k]:.4f}[/dim]" for k in ("max", "mean", "rms")),
            "", "", "",
            end_section=False,
        )  # fmt: skip
    return table


def _recovery_table(res: StudyResult) -> Table:
    """The LM estimate of each parameter error against the true one (deg or mm)."""
    ptable = Table(title="Identified against true parameter errors (LM)")
    for col in ("Parameter", "Unit", "True error", "Identified", "Std", "(id - true)/std"):
        ptable.add_column(col, justify="right" if col != "Parameter" else "left")
    for p in res.parameters:
        ptable.add_row(
            esc(p.name),
            display_unit(p.unit),
            display(p.unit, p.true),
            display(p.unit, p.identified),
            f"{to_display(p.std, p.unit):.5f}",
            f"{p.z:+.2f}",
        )
    return ptable


def print_study(res: StudyResult) -> None:
    """The demo's text: scenario, identifiability, method table, verdict, parameter table."""
    _print_scenario(res)
    out.print()
    subset = "the paper's eq. 28" if res.subset_source == "seed" else res.subset_source
    print_identifiability(res.report, f"Identifiability (parameter subset: {esc(subset)})")
    out.print()
    out.print(_method_table(res))
    out.print(
        f"  'RMS vs true': against noise-free distances. Noise alone gives an RMS of about "
        f"{res.scenario.noise.std:.4f} mm against measured distances."
    )
    for sentence in verdict(res):
        say(f"  {sentence}")
    out.print()
    out.print(_recovery_table(res))
    if res.subset_source != "seed":
        out.print(
            "  With a subset other than the paper's, kept parameters absorb eliminated ones, so "
            "their identified errors need not equal the true ones."
        )
