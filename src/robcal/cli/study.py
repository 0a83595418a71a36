"""``robcal study``: every method on many simulated data sets, under four noise models."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from robcal.cli.application import app
from robcal.cli.options import QuietOpt
from robcal.cli.parse import choices
from robcal.cli.progress import bar
from robcal.cli.ui import fail, out, say
from robcal.errors import InputError, RobcalError
from robcal.io import load_robot
from robcal.outputs import check_output_dir
from robcal.report.study_report import STUDY_FILES, label, study_verdict, write_study
from robcal.robot import Robot
from robcal.simulation import NOISE_KINDS
from robcal.study import ALL_METHODS, StudyRow, SummaryRow, check_size, noise_study, summarize


@app.command()
def study(
    seeds: Annotated[int, typer.Option(help="Seeds (simulated data sets) per noise model.")] = 20,
    poses: Annotated[
        int, typer.Option(help="Identification poses per data set (the paper: 50).")
    ] = 50,
    noise: Annotated[
        str, typer.Option(help="Noise models, comma-separated, or 'all': " + ", ".join(NOISE_KINDS))
    ] = "all",
    methods: Annotated[
        str, typer.Option(help="Methods, comma-separated, or 'all': " + ", ".join(ALL_METHODS))
    ] = "all",
    out_dir: Annotated[
        Path, typer.Option("--out", help="Folder for study.csv and study.png.")
    ] = Path("robcal-study"),
    workers: Annotated[
        int,
        typer.Option(
            help="Worker processes of the embedded dask cluster (default: one per core; 1: "
            "in this process, no cluster)."
        ),
    ] = 0,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Run on a running dask cluster instead: its scheduler, tcp://HOST:PORT."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace earlier study results in --out.")
    ] = False,
    quiet: QuietOpt = False,
) -> None:
    """Every method on many simulated data sets of the paper's scenario, under four noise models."""
    try:
        robot = load_robot("er20_c10")
        kinds = choices(noise, NOISE_KINDS, "--noise")
        names = choices(methods, ALL_METHODS, "--methods")
        if seeds < 1 or poses < 1:
            raise InputError("--seeds and --poses must be at least 1")
        check_output_dir(out_dir, force, STUDY_FILES)
    except RobcalError as exc:
        fail(str(exc))
        return
    n_workers = workers if workers > 0 else (os.cpu_count() or 1)
    try:
        check_size(robot, poses, n_workers)  # before the progress bar: one line
        rows = noise_study_with_progress(robot, seeds, kinds, names, poses, n_workers, scheduler,
                                         quiet)  # fmt: skip
        csv_path, png = write_study(rows, out_dir, force=force)
    except RobcalError as exc:
        fail(str(exc))
        return
    summary = summarize(rows)
    out.print(_summary_table(summary, seeds, poses))
    for sentence in study_verdict(summary, rows):
        say(f"  {sentence}")
    out.print(f"  wrote {csv_path} and {png}", markup=False)


def noise_study_with_progress(
    robot: Robot,
    seeds: int,
    kinds: list[str],
    names: list[str],
    poses: int,
    workers: int,
    scheduler: str | None = None,
    quiet: bool = False,
) -> list[StudyRow]:
    """:func:`robcal.study.noise_study` with a progress bar on stderr
    (:func:`robcal.cli.progress.bar`)."""
    with bar(f"{len(kinds)} noise models x {seeds} seeds", len(kinds) * seeds, quiet) as moved:
        return noise_study(
            robot,
            range(seeds),
            kinds,
            names,
            n_identify=poses,
            workers=workers,
            progress=moved,
            scheduler=scheduler,
        )


def _summary_table(summary: list[SummaryRow], seeds: int, poses: int) -> Table:
    """Median, P10, P90 of the validation RMS and median wall time per method and noise."""
    table = Table(title=f"Validation RMS against true distances (mm), {seeds} seeds, {poses} poses")
    for col in ("Method", "Noise", "Median", "P10", "P90", "Median wall (ms)"):
        table.add_column(col, justify="left" if col in ("Method", "Noise") else "right")
    for row in summary:
        table.add_row(
            label(row.method),
            row.noise,
            f"{row.median:.4f}",
            f"{row.p10:.4f}",
            f"{row.p90:.4f}",
            f"{row.median_wall_s * 1e3:.1f}",
        )
    return table
