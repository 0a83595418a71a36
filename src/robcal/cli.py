"""The ``robcal`` command. This module and ``report/`` are the only places that print."""

from __future__ import annotations

import functools
import inspect
import json
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from types import FrameType
from typing import Annotated, Any, Literal, NoReturn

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

from robcal.calibration import (
    CalibrationOptions,
    CalibrationResult,
    known_extras,
    parse_extras,
    station_problem,
)
from robcal.calibration import calibrate as run_calibration
from robcal.errors import InputError, RobcalError
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io import builtin_names, load_robot
from robcal.io.dataset import ColumnMap, load_column_map, read_dataset
from robcal.outputs import check_output_dir, check_output_file
from robcal.report.calibration_report import (
    BASELINE_ROWS,
    CALIBRATION_FILES,
    headline,
    result_to_dict,
    write_calibration,
)
from robcal.report.identifiability_report import identifiability_json
from robcal.report.simulation_files import SIMULATION_FILES
from robcal.report.study_report import (
    PAPER_ROW_LABELS,
    STUDY_FILES,
    label,
    study_json,
    study_verdict,
    verdict,
    write_study,
)
from robcal.robot import Robot
from robcal.simulation import NOISE_KINDS, default_anchor
from robcal.study import (
    ALL_METHODS,
    SEED_TABLE3,
    StudyResult,
    StudyRow,
    SummaryRow,
    noise_study,
    run_seed_study,
    summarize,
)
from robcal.units import display_unit, to_display

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Kinematic calibration of serial robots from distance measurements.",
)


def _width() -> int | None:
    """The terminal's width: ``COLUMNS`` when set (also when stdout is piped), else the
    terminal's own, else 110 for a pipe or a file."""
    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit() and int(columns) > 0:
        return int(columns)
    return None if sys.stdout.isatty() else 110


out = Console(highlight=False, width=_width())

#: About how long the first run of an installation compiles robcal's kernels (s, two cores).
COMPILE_SECONDS = 10
#: Commands that compute nothing, so compile nothing.
_NO_KERNELS = ("robots",)


def _versions() -> str:
    """``robcal X`` and the versions of numpy, scipy and numba, on one line."""
    from importlib.metadata import PackageNotFoundError, version

    def of(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    from robcal import __version__

    try:
        robcal_version = version("robcal")
    except PackageNotFoundError:  # run from a source tree
        robcal_version = __version__
    deps = ", ".join(f"{name} {of(name)}" for name in ("numpy", "scipy", "numba"))
    return f"robcal {robcal_version} ({deps}; Python {sys.version.split()[0]})"


def _print_version(value: bool) -> None:
    if value:
        sys.stdout.write(_versions() + "\n")
        raise typer.Exit()


@app.callback()
def _main(
    ctx: typer.Context,
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            is_eager=True,
            callback=_print_version,
            help="Print robcal's version and numpy's, scipy's and numba's, then exit.",
        ),
    ] = False,
) -> None:
    """Kinematic calibration of serial robots from distance measurements."""
    if ctx.invoked_subcommand in _NO_KERNELS or ctx.resilient_parsing:
        return
    if "--help" in ctx.args or "--help" in sys.argv[1:]:
        return
    from robcal._jit import cold_kernels

    if cold_kernels():
        Console(stderr=True, highlight=False).print(
            f"robcal: compiling robcal's kernels (first run only, about {COMPILE_SECONDS} s)...",
            markup=False,
            soft_wrap=True,
        )


#: The help of every ``--robot`` option.
ROBOT_HELP = "A built-in robot name (robcal robots), a robot YAML file or a URDF file."
#: ``--subset`` values that mean the paper's eq. 28 (``seed`` kept for existing scripts).
SUBSET_PAPER = ("paper", "seed")
#: ``--errors`` values of ``robcal simulate`` that mean the paper's Table 2.
ERRORS_PAPER = ("paper", "seed")


def _fail(message: str) -> None:
    """Print ``robcal: error: message`` as one line on stderr (no markup) and exit 2."""
    line = " ".join(part.strip() for part in f"robcal: error: {message}".splitlines())
    Console(stderr=True, highlight=False).print(line, soft_wrap=True, markup=False)
    raise typer.Exit(2)


def _say(text: str, hang: int = 2) -> None:
    """Print one message wrapped at the console's width, its continuation lines indented
    ``hang`` more than its first (``out.print`` would start them at column 0)."""
    import textwrap

    indent = len(text) - len(text.lstrip(" "))
    wrapped = textwrap.wrap(text, width=out.width, subsequent_indent=" " * (indent + hang),
                            break_long_words=False, break_on_hyphens=False)  # fmt: skip
    out.print("\n".join(wrapped), soft_wrap=True)


def _display(unit: str, value: float) -> str:
    """A parameter value (internal ``unit``) in its display unit: degrees for angles."""
    shown = to_display(value, unit)
    if unit == "rad":
        return f"{shown:+.5f}"
    if unit in ("mm", "1"):
        return f"{shown:+.4f}"
    return f"{shown:+.4g}"  # 1/mm, deg/(kN m): values far from 1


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
            _say(f"    - {e.reason}")


def _stats_cells(stats: Any) -> list[str]:
    return [f"{stats.max:.4f}", f"{stats.mean:.4f}", f"{stats.rms:.4f}"]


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
            *_stats_cells(m.validation_measured),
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
            p.name,
            display_unit(p.unit),
            _display(p.unit, p.true),
            _display(p.unit, p.identified),
            f"{to_display(p.std, p.unit):.5f}",
            f"{p.z:+.2f}",
        )
    return ptable


def _print_study(res: StudyResult) -> None:
    """The demo's text: scenario, identifiability, method table, verdict, parameter table."""
    _print_scenario(res)
    out.print()
    subset = "the paper's eq. 28" if res.subset_source == "seed" else res.subset_source
    _print_identifiability(res.report, f"Identifiability (parameter subset: {subset})")
    out.print()
    out.print(_method_table(res))
    out.print(
        f"  'RMS vs true': against noise-free distances. Noise alone gives an RMS of about "
        f"{res.scenario.noise.std:.4f} mm against measured distances."
    )
    for sentence in verdict(res):
        _say(f"  {sentence}")
    out.print()
    out.print(_recovery_table(res))
    if res.subset_source != "seed":
        out.print(
            "  With a subset other than the paper's, kept parameters absorb eliminated ones, so "
            "their identified errors need not equal the true ones."
        )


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
) -> None:
    """Run the paper's study: calibrate the simulated ER20-C10 from distances alone."""
    try:
        robot = load_robot("er20_c10")
        kwargs: dict[str, Any] = {}
        a = _parse_xyz(anchor)
        if a is not None:
            kwargs["anchor"] = a
        chosen: str | list[str] = (
            "seed" if subset in SUBSET_PAPER else subset if subset == "auto" else subset.split(",")
        )
        res = run_seed_study(robot, seed=seed, subset=chosen, **kwargs)
    except RobcalError as exc:
        _fail(str(exc))
        return
    if as_json:
        sys.stdout.write(json.dumps(study_json(res)) + "\n")
    else:
        _print_study(res)


@app.command()
def identifiability(
    robot: Annotated[str, typer.Option(help=ROBOT_HELP)] = "er20_c10",
    poses: Annotated[
        int, typer.Option(help="Random calibration poses within the joint limits.")
    ] = 50,
    seed: Annotated[int, typer.Option(help="Seed of the pose generator.")] = 0,
    anchor: Annotated[str | None, typer.Option(help="Anchor x,y,z in mm.")] = None,
    extras: Annotated[
        str,
        typer.Option(help="Extra candidates, comma-separated: " + ", ".join(known_extras()) + "."),
    ] = "",
    subset: Annotated[
        str | None,
        typer.Option(help="Your own subset, comma-separated names: checked for full rank."),
    ] = None,
    method: Annotated[str, typer.Option(help="Subset choice: 'ordered' or 'qr'.")] = "ordered",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    payload: Annotated[
        str | None,
        typer.Option(
            help="Payload KG[,x,y,z] (kg; mm, flange frame) loading the joints, for "
            "--extras compliance."
        ),
    ] = None,
) -> None:
    """Which parameters distances to one anchor can identify, and why the others cannot."""
    try:
        model = _with_tool_and_payload(load_robot(robot), None, payload)
        a = _parse_xyz(anchor) or default_anchor(model)
        problem = station_problem(model, a, poses, parse_extras(extras), seed)
        report = analyze(problem, subset=subset.split(",") if subset else None, method=method)
    except RobcalError as exc:
        _fail(str(exc))
        return
    if as_json:
        sys.stdout.write(json.dumps(identifiability_json(report, model.name, poses, a)) + "\n")
        return
    out.print(
        f"Robot {model.name}: distances from the tool point to an anchor at "
        f"({', '.join(f'{v:g}' for v in a)}) mm, {poses} random poses within the joint limits"
    )
    _print_identifiability(report, "Identifiability at the nominal model")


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
) -> None:
    """Every method on many simulated data sets of the paper's scenario, under four noise models."""
    try:
        robot = load_robot("er20_c10")
        kinds = _choices(noise, NOISE_KINDS, "--noise")
        names = _choices(methods, ALL_METHODS, "--methods")
        if seeds < 1 or poses < 1:
            raise InputError("--seeds and --poses must be at least 1")
        check_output_dir(out_dir, force, STUDY_FILES)
    except RobcalError as exc:
        _fail(str(exc))
        return
    n_workers = workers if workers > 0 else (os.cpu_count() or 1)
    try:
        rows = _noise_study_with_progress(robot, seeds, kinds, names, poses, n_workers, scheduler)
        csv_path, png = write_study(rows, out_dir, force=force)
    except RobcalError as exc:
        _fail(str(exc))
        return
    summary = summarize(rows)
    out.print(_summary_table(summary, seeds, poses))
    for sentence in study_verdict(summary, rows):
        _say(f"  {sentence}")
    out.print(f"  wrote {csv_path} and {png}")


def _choices(text: str, known: Sequence[str], option: str) -> list[str]:
    """Comma-separated names out of ``known``, or all of them for ``'all'``."""
    names = list(known) if text == "all" else [k.strip() for k in text.split(",")]
    bad = [k for k in names if k not in known]
    if bad:
        raise InputError(f"{option}: unknown {bad}; expected {', '.join(known)}")
    return names


def _noise_study_with_progress(
    robot: Robot,
    seeds: int,
    kinds: list[str],
    names: list[str],
    poses: int,
    workers: int,
    scheduler: str | None = None,
) -> list[StudyRow]:
    """:func:`robcal.study.noise_study` with a progress bar on stderr."""
    with Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task(f"{len(kinds)} noise models x {seeds} seeds", total=len(kinds) * seeds)
        return noise_study(
            robot,
            range(seeds),
            kinds,
            names,
            n_identify=poses,
            workers=workers,
            progress=lambda done, total: bar.update(task, completed=done),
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


def _names(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in text.split(",") if t.strip())


@dataclass(frozen=True)
class _CalibrateArgs:
    """The options ``robcal calibrate`` and ``robcal batch`` share, as typed (see
    :func:`_calibrate_options` for their meaning)."""

    robot: str
    method: str
    config: Path | None
    joints: str | None
    distance: str | None
    station: str | None
    tcp: str | None
    joint_unit: str | None
    length_unit: str | None
    position: str | None
    decimal: str | None
    holdout: float
    kfold: int
    extras: str
    subset: str | None
    drop_outliers: bool
    min_move: float | None
    seed: int
    prior: str
    tolerance: str | None
    split: str
    sigma: float | None
    strict: bool
    curve: bool
    sheet: str | None
    header_row: int | None
    force: bool
    tool: str | None
    payload: str | None
    solver: str


def _calibrate_options(
    robot: Annotated[str, typer.Option(help=ROBOT_HELP)],
    method: Annotated[str, typer.Option(help="lm, lm_robust, ls, ekf, rpf or ekf+rpf.")] = "lm",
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
    extras: Annotated[
        str, typer.Option(help="Also identify, comma-separated: " + ", ".join(known_extras()) + ".")
    ] = "",
    subset: Annotated[str | None, typer.Option(help="Identify exactly these names.")] = None,
    drop_outliers: Annotated[
        bool, typer.Option("--drop-outliers", help="Leave out suspected outliers (listed).")
    ] = False,
    min_move: Annotated[
        float | None,
        typer.Option(
            help="Leave out poses closer than MM to the last kept one (listed); "
            "default: count poses closer than 10 mm in a warning; 0: silent."
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the hold-out split.")] = 0,
    prior: Annotated[
        str, typer.Option(help="tolerance: fit with the tolerances as prior (MAP); none: without.")
    ] = "tolerance",
    tolerance: Annotated[
        str | None,
        typer.Option(
            help="Tolerances overriding the robot's, e.g. a=1,alpha=0.1,d[4]=0.5,tool=2 "
            "(mm, deg; by name, block or kind; 'free' removes one)."
        ),
    ] = None,
    split: Annotated[
        str,
        typer.Option(help="Validation split: random, blocked (contiguous rows) or column:NAME."),
    ] = "random",
    sigma: Annotated[
        float | None,
        typer.Option(help="Accuracy of one reading, mm (default: draw-wire 0.01, tracker 0.02)."),
    ] = None,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit 1 when an identified change is implausible.")
    ] = False,
    curve: Annotated[
        bool, typer.Option(help="Compute the prior-strength curve (5 blocked folds x 5 fits).")
    ] = True,
    sheet: Annotated[str | None, typer.Option(help="Sheet of an .xlsx file to read.")] = None,
    header_row: Annotated[
        int | None,
        typer.Option(
            help="Row holding the column names (default 1); title rows above it are skipped."
        ),
    ] = None,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Write the model even if the fit did not help; replace earlier results in --out.",
        ),
    ] = False,
    tool: Annotated[
        str | None,
        typer.Option(help="Tool point x,y,z in the flange frame (mm), if not the file's."),
    ] = None,
    payload: Annotated[
        str | None,
        typer.Option(
            help="Payload KG[,x,y,z] (kg; centre of mass in mm, flange frame) for "
            "--extras compliance; a payload_kg column overrides its mass per pose."
        ),
    ] = None,
    solver: Annotated[
        str,
        typer.Option(
            help="streamed (default, method lm): the readings reduced a chunk of poses at a "
            "time, for any length of campaign; dense: the whole Jacobian at once."
        ),
    ] = "streamed",
) -> _CalibrateArgs:
    """The calibration options, declared once: :func:`_with_calibrate_options` adds them to
    every command that calibrates."""
    return _CalibrateArgs(**locals())


def _with_calibrate_options(command: Callable[..., None]) -> Callable[..., None]:
    """``command(own options..., args: _CalibrateArgs)`` as a command that takes its own options
    and every option of :func:`_calibrate_options`, which it receives gathered in ``args``."""
    own = [p for p in inspect.signature(command, eval_str=True).parameters.values()
           if p.name != "args"]  # fmt: skip
    shared = list(inspect.signature(_calibrate_options, eval_str=True).parameters.values())

    @functools.wraps(command)
    def wrapper(**kwargs: Any) -> None:
        args = _calibrate_options(**{p.name: kwargs.pop(p.name) for p in shared})
        command(**kwargs, args=args)

    params = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in [*own, *shared]]
    wrapper.__signature__ = inspect.Signature(params, return_annotation=None)  # type: ignore[attr-defined]
    wrapper.__annotations__ = {p.name: p.annotation for p in params}
    return wrapper


def _calibration_setup(args: _CalibrateArgs) -> tuple[Robot, ColumnMap, CalibrationOptions]:
    """The nominal robot (with ``--tool``, ``--payload``), the column map and the
    :class:`~robcal.calibration.CalibrationOptions` the options give; a bad one raises a
    one-line :class:`~robcal.errors.RobcalError`."""
    model = _with_tool_and_payload(load_robot(args.robot), args.tool, args.payload)
    cmap = _column_map(args.config, args.joints, args.distance, args.station, args.tcp,
                       args.joint_unit, args.length_unit, args.position, args.decimal)  # fmt: skip
    cmap = replace(cmap, sheet=args.sheet or cmap.sheet,
                   header_row=args.header_row or cmap.header_row)  # fmt: skip
    options = CalibrationOptions(
        method=args.method, holdout=args.holdout, kfold=args.kfold,
        extras=parse_extras(args.extras), subset=_names(args.subset) if args.subset else None,
        drop_outliers=args.drop_outliers, seed=args.seed, min_move_mm=args.min_move,
        prior=args.prior, tolerance=args.tolerance or "", split=args.split, sigma=args.sigma,
        curve=args.curve, solver=args.solver,
    )  # fmt: skip
    return model, cmap, options


@app.command()
@_with_calibrate_options
def calibrate(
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
    *,
    args: _CalibrateArgs,
) -> None:
    """Calibrate a robot from a measurement file and write model, report and plots."""
    if campaign is not None or data is None:
        _calibrate_campaign(campaign, data, out_dir, args)
        return
    try:
        check_output_dir(out_dir, args.force, CALIBRATION_FILES)
        model, cmap, options = _calibration_setup(args)
        dataset = read_dataset(data, model.n_joints, cmap)
        with Console(stderr=True).status("calibrating") as status:
            result = run_calibration(
                model, dataset, options, progress=lambda stage: status.update(stage)
            )
            status.update("writing the report")
            files = write_calibration(result, out_dir, force=args.force)
    except RobcalError as exc:
        _fail(str(exc))
        return
    _print_calibration(result, files)
    _finish(result, args.force, args.strict)


#: Options of ``calibrate`` that describe one file: a campaign file states them per part.
_SINGLE_FILE_OPTIONS = ("config", "joints", "distance", "station", "tcp", "joint_unit",
                        "length_unit", "position", "decimal", "sheet", "sigma",
                        "header_row")  # fmt: skip


def _calibrate_campaign(
    campaign: Path | None, data: Path | None, out_dir: Path, args: _CalibrateArgs
) -> None:
    """``robcal calibrate --campaign``: read, calibrate, print, write, exit as calibrate does."""
    from robcal.campaign import calibrate_campaign, load_campaign
    from robcal.report.campaign_report import CAMPAIGN_FILES, write_campaign

    if campaign is None:
        _fail("give --data FILE (one measurement file) or --campaign FILE (a campaign YAML)")
        return
    if data is not None:
        _fail("give --campaign or --data, not both: a campaign file lists its measurement files")
        return
    given = [f"--{n.replace('_', '-')}" for n in _SINGLE_FILE_OPTIONS
             if getattr(args, n) is not None]  # fmt: skip
    if given:
        _fail(f"{', '.join(given)}: describe one --data file; a campaign file states each part's "
              "columns, units and sigma")  # fmt: skip
        return
    try:
        check_output_dir(out_dir, args.force, CAMPAIGN_FILES)
        model, _, options = _calibration_setup(args)
        plan = load_campaign(campaign)
        with Console(stderr=True).status("calibrating") as status:
            result = calibrate_campaign(model, plan, options,
                                        progress=lambda stage: status.update(stage))  # fmt: skip
            status.update("writing the report")
            files = write_campaign(result, out_dir, force=args.force)
    except RobcalError as exc:
        _fail(str(exc))
        return
    _print_campaign(result, files)
    _finish_campaign(result, args.force, args.strict)


def _print_campaign(result: Any, files: dict[str, Path]) -> None:
    """Parts, identifiability, the per-part validation table (80 columns), verdict, warnings."""
    from robcal.report.campaign_report import MODEL_ROWS, campaign_to_dict

    d = campaign_to_dict(result)
    n_id = sum(p["identify_rows"] for p in d["parts"])
    _say(f"[bold]{result.nominal.name}[/bold] from campaign {d['campaign']}: "
         f"{len(d['parts'])} part(s), {n_id} rows identify; method {d['method']}, prior "
         f"{d['prior']}")  # fmt: skip
    for p in d["parts"]:
        out.print(f"  {p['name']}: {p['instrument']}, sigma {p['sigma_mm']:g} mm, "
                  f"{p['identify_rows']} identify, {p['validate_rows']} validate")  # fmt: skip
    _print_identifiability(result.report, "Identifiability")
    table = Table(title="Validation error (mm) per part", width=80)
    for col, justify in (("Part", "left"), ("Model", "left"), ("Max", "right"),
                         ("Mean", "right"), ("RMS", "right")):  # fmt: skip
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    short = {"before": "nominal, instr. fitted", "before_tool": "+ tool point fitted",
             "after": "calibrated"}  # fmt: skip
    for v in d["validation"]:
        for _, key in MODEL_ROWS:
            name = f"{v['name']} ({v['error']}, {v['n']})" if key == "before" else ""
            table.add_row(name, short[key], *(f"{v[key][k]:.4f}" for k in ("max", "mean",
                                                                          "rms")))  # fmt: skip
        word = "helps" if v["verdict"]["helps"] else "[red]does not help[/red]"
        table.add_row("", f"{word}, p = {v['verdict']['sign_test_p']:.2g}", "", "", "",
                      end_section=True)  # fmt: skip
    out.print(table)
    for f in d["fit"]["adequacy"]:
        word = "explains" if f["explained"] else "[red]does not explain[/red]"
        out.print(f"  {f['parts']} ({f['instrument']}): residual RMS {f['residual_rms']:.4g} mm "
                  f"= {f['ratio']:.1f}x the stated {f['sigma']:g} mm; the model {word} "
                  "them")  # fmt: skip
    for w in result.warnings:
        colour = "red" if w.startswith("implausible") else "yellow"
        _say(f"  [{colour}]warning:[/{colour}] {w}")
    verdict = "helps" if result.verdict.helps else "[red]does not help[/red]"
    out.print(f"  verdict: the calibration {verdict}")
    _say(f"  wrote {', '.join(str(p) for p in files.values())}")


def _finish_campaign(result: Any, force: bool, strict: bool) -> None:
    """Exit status 1 as :func:`_finish`: the fit did not help, or (``--strict``) a change is
    implausible."""
    failed = False
    if not result.verdict.helps:
        written = ("written because of --force" if force else
                   "not written (--force writes it)")  # fmt: skip
        out.print(f"[red]the fit did not help: {result.verdict.reason}; the calibrated model was "
                  f"{written}; exit status 1[/red]")  # fmt: skip
        failed = True
    if strict and result.implausible:
        out.print(f"[red]--strict: {len(result.implausible)} implausible change(s); exit status "
                  "1[/red]")  # fmt: skip
        failed = True
    if failed:
        raise typer.Exit(1)


@app.command()
@_with_calibrate_options
def batch(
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
    *,
    args: _CalibrateArgs,
) -> None:
    """Calibrate many campaigns (a fleet, or one robot over weeks): one folder per file, the fleet
    table, the parameters that drifted."""
    from robcal.batch import DRIFT_REFERENCES, find_files, run_batch

    try:
        if drift not in DRIFT_REFERENCES:
            raise InputError(f"--drift must be {' or '.join(DRIFT_REFERENCES)}, got {drift!r}")
        if workers is not None and workers < 1:
            raise InputError(f"--workers must be at least 1, got {workers}")
        model, cmap, options = _calibration_setup(args)
        paths, notes = find_files(data, out_dir)
        with _batch_progress(len(paths)) as progress:
            result = run_batch(
                model, paths, cmap, options, out_dir, force=args.force, reference=drift,
                workers=workers, scheduler=scheduler, progress=progress, notes=notes,
            )  # fmt: skip
    except RobcalError as exc:
        _fail(str(exc))
        return
    _print_batch(result)
    _finish_batch(result, args.strict)


@contextmanager
def _batch_progress(total: int) -> Iterator[Callable[[int, int], None]]:
    """``(done, total)`` told to stderr: a live line on a terminal, else one line per file."""
    err = Console(stderr=True, highlight=False)
    if not err.is_terminal:
        yield lambda done, n: err.print(f"calibrated {done} of {n}")
        return
    with err.status(f"calibrating {total} file(s)") as status:
        yield lambda done, n: status.update(f"calibrated {done} of {n}")


def _print_batch(result: Any) -> None:
    """The fleet table, the failed files with their reasons, the drift, the files written."""
    from robcal.report.fleet_report import move_text

    table = Table(title=f"{result.robot}: validation RMS (mm) of {len(result.campaigns)} "
                  "campaigns", title_justify="left")  # fmt: skip
    for col in ("File", "Status", "Poses", "Nominal", "Tool fitted", "Calibrated", "Drifted"):
        table.add_column(col, justify="left" if col in ("File", "Status", "Drifted") else "right")
    for c in result.campaigns:
        status = c.status if c.status == "ok" else f"[red]{c.status}[/red]"
        cells = [f"{x:.4f}" if np.isfinite(x) else "-" for x in (c.before_rms, c.tool_rms,
                                                                 c.after_rms)]  # fmt: skip
        drifted = "; ".join(move_text(d, m) for d, m in result.drifted_in(c.name))
        table.add_row(c.name, status, str(c.n_poses) if c.status != "failed" else "-", *cells,
                      drifted)  # fmt: skip
    out.print(table)
    for note in result.notes:
        _say(f"  note: {note}")
    for c in result.campaigns:
        if c.status != "ok":
            _say(f"  [red]{c.status}[/red] {c.name}: {c.reason}")
    n_moves = sum(len(d.drifted) for d in result.drift)
    rule = ("the fleet's median" if result.reference == "median" else
            "the previous campaign")  # fmt: skip
    _say(f"  drift: {n_moves} parameter move(s) beyond {result.sigmas:g} combined sigmas "
         f"from {rule} (the rule is in fleet.html)")  # fmt: skip
    _say(f"  wrote {', '.join(str(p) for p in result.files.values())} and one folder per file")


def _finish_batch(result: Any, strict: bool) -> None:
    """Exit status 1, with a red line, when a file failed or was kept back, or (``--strict``) a
    campaign has an implausible change."""
    failed, kept = len(result.with_status("failed")), len(result.with_status("kept-back"))
    implausible = [c.name for c in result.campaigns if c.implausible] if strict else []
    if failed or kept:
        out.print(f"[red]{failed} of {len(result.campaigns)} file(s) failed and {kept} were kept "
                  "back (the fit did not help); exit status 1[/red]")  # fmt: skip
    if implausible:
        out.print(f"[red]--strict: implausible changes in {', '.join(implausible)}; exit status "
                  "1[/red]")  # fmt: skip
    if failed or kept or implausible:
        raise typer.Exit(1)


def _finish(result: CalibrationResult, force: bool, strict: bool) -> None:
    """Exit status 1, with a red line each, when the fit did not help or (``--strict``) an
    identified change is implausible."""
    failed = False
    if not result.verdict.helps:
        written = ("written because of --force" if force else
                   "not written (--force writes it)")  # fmt: skip
        out.print(f"[red]the fit did not help: {result.verdict.reason}; the calibrated model was "
                  f"{written}; exit status 1[/red]")  # fmt: skip
        failed = True
    if strict and result.trust.implausible:
        out.print(f"[red]--strict: {len(result.trust.implausible)} implausible change(s); "
                  "exit status 1[/red]")  # fmt: skip
        failed = True
    if failed:
        raise typer.Exit(1)


def _column_map(
    config: Path | None,
    joints: str | None,
    distance: str | None,
    station: str | None,
    tcp: str | None,
    joint_unit: str | None,
    length_unit: str | None,
    position: str | None,
    decimal: str | None,
) -> ColumnMap:
    """The column map of ``--config`` (or the defaults), overridden by the column options."""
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
        sigma=cmap.sigma,
        sheet=cmap.sheet,
        station_named=bool(station) or cmap.station_named,
        header_row=cmap.header_row,
    )
    if cmap.tcp is not None and len(cmap.tcp) != 3:
        raise InputError("--tcp needs three column names x,y,z")
    if cmap.position is not None and len(cmap.position) != 3:
        raise InputError("--position needs three column names x,y,z")
    return cmap


def _print_calibration(result: CalibrationResult, files: dict[str, Path]) -> None:
    """What ``robcal calibrate`` prints: data, identifiability, validation against both
    baselines, the prior curve, adequacy, parameters with tolerances and what the data
    determine, joint usage, predicted accuracy, flags."""
    d = result_to_dict(result)
    v = d["validation"]
    out.print(
        f"[bold]{result.nominal.name}[/bold] from {result.dataset.path}: "
        f"{result.dataset.n_poses} poses ({len(result.calibration_rows)} to identify), "
        f"method {result.options.method}, prior {result.prior.kind}"
    )
    _print_identifiability(result.report, "Identifiability")
    table = Table(title=f"Validation {d['measurements']} error (mm), {v['kind']}")
    if not result.verdict.helps:
        table.caption = "[red]the calibrated model does not beat the better baseline[/red]"
    for col in ("", "Max", "Mean", "RMS"):
        table.add_column(col, justify="left" if not col else "right")
    for row_label, key in BASELINE_ROWS:
        table.add_row(row_label, *(f"{v[key][k]:.4f}" for k in ("max", "mean", "rms")))
    out.print(table)
    out.print(f"  {headline(d)}")
    _print_trust(d)
    out.print(_parameter_table(d["parameters"]))
    jtable = Table(title="Joint ranges the campaign used (deg)")
    for col in ("Joint", "Min", "Max", "Span", "Limits", "Share"):
        jtable.add_column(col, justify="right")
    for u in d["joint_usage"]:
        jtable.add_row(str(u["joint"]), f"{u['min_deg']:.1f}", f"{u['max_deg']:.1f}",
                       f"{u['span_deg']:.1f}",
                       f"{u['limit_min_deg']:.0f} .. {u['limit_max_deg']:.0f}",
                       f"{100 * u['share_of_limits']:.0f}%")  # fmt: skip
    out.print(jtable)
    ps = d["predicted_std_mm"]
    out.print(
        f"  predicted 1-sigma position error of the calibrated model: {ps['inside']:.4g} "
        f"mm inside the campaign's joint ranges, {ps['limits']:.4g} mm over the limits"
    )
    _print_flags(result)
    out.print(f"  wrote {', '.join(str(p) for p in files.values())}")


#: The parameter table's "Data" words, short, for a terminal too narrow for the long ones.
_SHORT_STATUS = {"determined": "yes", "weakly determined": "weakly", "not determined": "no"}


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
    widths = [max([len(r[k]) for r in rows] + [min(len(header[k]), 9)]) for k in range(7)]
    short = sum(widths) + 3 * len(widths) + 1 > (out.width or 80)
    if short:
        header[5] = "Tol."
        for r in rows:
            r[6] = _SHORT_STATUS.get(r[6], r[6])
    table = Table(title="Identified parameter errors")
    for k, col in enumerate(header):
        numeric = 2 <= k <= 5
        table.add_column(col, justify="left" if k in (0, 6) else "right", no_wrap=numeric,
                         overflow="fold", min_width=max(len(r[k]) for r in rows) if numeric and rows
                         else None)  # fmt: skip
    for r in rows:
        table.add_row(*r)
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
    a = d["adequacy"]
    word = "explains" if a["explained"] else "[red]does not explain[/red]"
    out.print(
        f"  residual RMS {a['residual_rms']:.4g} mm = {a['ratio']:.1f}x the stated "
        f"accuracy of one reading ({a['sigma']:g} mm): the geometric model {word} the data"
    )


def _print_flags(result: CalibrationResult) -> None:
    """Correlated pairs, suspect rows (kept or left out) and warnings, one line each."""
    for a, b, rho in result.correlations:
        out.print(f"  [yellow]correlated:[/yellow] {a} and {b} (rho = {rho:+.3f})")
    for s in result.outliers + result.tcp_flags:
        kept = "left out" if s.row in result.dropped_rows else "kept"
        out.print(f"  [yellow]suspect row {s.row}[/yellow] ({kept}): {s.reason}")
    for w in result.warnings:
        colour = "red" if w.startswith("implausible") else "yellow"
        out.print(f"  [{colour}]warning:[/{colour}] {w}")


@app.command()
def simulate(
    robot: Annotated[str, typer.Option(help=ROBOT_HELP)] = "er20_c10",
    poses: Annotated[int, typer.Option(help="Number of poses.")] = 100,
    stations: Annotated[int, typer.Option(help="Number of draw-wire stations.")] = 1,
    errors: Annotated[
        str,
        typer.Option(help="'paper' or 'seed' (the paper's Table 2, er20_c10 only) or 'random'."),
    ] = "random",
    noise: Annotated[float, typer.Option(help="Uniform noise half-width (mm).")] = 0.02,
    offset: Annotated[float, typer.Option(help="Sensor zero offset of every station (mm).")] = 0.0,
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the files.")] = Path(
        "robcal-simulation"
    ),
    fmt: Annotated[str, typer.Option("--format", help="csv, xlsx or parquet.")] = "csv",
    seed: Annotated[int, typer.Option(help="Seed of the generator.")] = 0,
    path: Annotated[
        str,
        typer.Option(
            help="'random' (poses uniform within the limits) or 'trajectory' (a continuous "
            "path in a small region, one station: an ill-conditioned campaign)."
        ),
    ] = "random",
    unmodelled: Annotated[
        float | None,
        typer.Option(
            help="RMS (mm) of a smooth reading error that depends on the cable direction, "
            "which the geometric model cannot represent (--path trajectory only; default 1.0)."
        ),
    ] = None,
    poses_file: Annotated[
        Path | None,
        typer.Option(
            "--poses-file",
            help="Read at these poses, in file order, instead of drawing them: a plan's "
            "poses.csv (j1..jN in deg, optional station column). Anchors: --anchor, else "
            "anchors_mm of the plan.json beside it, else the default placement.",
        ),
    ] = None,
    anchor: Annotated[
        str | None,
        typer.Option(help="Anchor x,y,z (mm) of the one station of --poses-file."),
    ] = None,
    compliance: Annotated[
        str | None,
        typer.Option(
            help="True joint compliance JOINT:VALUE,... in rad/(N m), e.g. "
            "2:2e-6,3:4e-6: the joints bend under gravity (with --payload)."
        ),
    ] = None,
    payload: Annotated[
        str | None, typer.Option(help="Payload KG[,x,y,z] (kg; centre of mass in mm, flange).")
    ] = None,
    second_payload: Annotated[
        float | None,
        typer.Option(
            help="Every other pose carries this payload instead (kg), written to the "
            "payload_kg column: two loads tell compliance from geometry."
        ),
    ] = None,
    pulley: Annotated[
        float,
        typer.Option(
            help="Radius (mm) of every true station's guide pulley, swivelling about the base "
            "z axis: the cable's exit point moves with its direction (--extras pulley fits it)."
        ),
    ] = 0.0,
    sensor_quad: Annotated[
        float,
        typer.Option(
            "--sensor-quad",
            help="Quadratic term (1/mm) of every true station's reading, quad * L**2 "
            "(--extras sensor-poly fits it).",
        ),
    ] = 0.0,
    force: Annotated[
        bool, typer.Option("--force", help="Replace earlier simulation files in --out.")
    ] = False,
) -> None:
    """Write a synthetic measurement file with the true robot beside it, to test any data path."""
    from robcal.io.dataset import read_poses
    from robcal.report.simulation_files import write_simulation
    from robcal.simulation import (
        SEED_ERRORS,
        NoiseModel,
        random_errors,
        simulate_at_poses,
        simulate_stations,
        trajectory_campaign,
    )

    notes: list[str] = []
    station_column: bool | None = None
    try:
        check_output_dir(out_dir, force, SIMULATION_FILES)
        nominal = load_robot(robot)
        if fmt not in ("csv", "xlsx", "parquet"):
            raise InputError(f"--format must be csv, xlsx or parquet, got {fmt!r}")
        if poses < 1 or stations < 1:
            raise InputError("--poses and --stations must be at least 1")
        if path not in ("random", "trajectory"):
            raise InputError(f"--path must be 'random' or 'trajectory', got {path!r}")
        if poses_file is not None and path != "random":
            raise InputError("--poses-file sets the poses; drop --path trajectory")
        if poses_file is not None and poses != 100:  # 100: the default of --poses
            raise InputError("--poses-file sets the poses; drop --poses")
        if poses_file is None and anchor is not None:
            raise InputError("--anchor applies to --poses-file only")
        if path == "random" and unmodelled is not None:
            raise InputError("--unmodelled applies to --path trajectory only")
        if path == "trajectory" and stations != 1:
            raise InputError(f"--path trajectory reads one station, got --stations {stations}")
        if path == "trajectory" and offset != 0.0:
            raise InputError("--offset applies to --path random only")
        if path == "trajectory" and (pulley != 0.0 or sensor_quad != 0.0):
            raise InputError("--pulley and --sensor-quad apply to --path random or --poses-file")
        if not (np.isfinite(pulley) and pulley >= 0.0):
            raise InputError(f"--pulley must be a radius of 0 or more mm, got {pulley:g}")
        if not np.isfinite(sensor_quad):
            raise InputError(f"--sensor-quad must be a number (1/mm), got {sensor_quad:g}")
        anchor_xyz = _parse_xyz(anchor)
        given = read_poses(poses_file, nominal.n_joints) if poses_file is not None else None
        if path == "trajectory" and (compliance or payload or second_payload is not None):
            raise InputError("--compliance and --payload apply to --path random or --poses-file")
        n_sim = given.n_poses if given is not None else poses
        loading = _loading(nominal, compliance, payload, second_payload, n_sim)
        rng = np.random.default_rng(seed)
        if errors in ERRORS_PAPER:
            if nominal.name != "er20_c10":
                raise InputError(f"--errors {errors} applies to er20_c10 only; use --errors random")
            errs = dict(SEED_ERRORS)
        elif errors == "random":
            errs = random_errors(nominal, rng)
        else:
            raise InputError(f"--errors must be 'paper', 'seed' or 'random', got {errors!r}")
        if given is not None:
            assert poses_file is not None
            labels, anchors, source, station_column = _poses_file_stations(
                poses_file, given, anchor_xyz, stations, nominal, notes
            )
            sim = simulate_at_poses(
                nominal, errs, given.q, given.station, anchors, rng,
                noise=NoiseModel("uniform", noise), offsets=(offset,) * len(anchors),
                labels=labels,
                description={"path": {"kind": "poses_file", "file": str(poses_file),
                                      "poses": given.n_poses, "anchors": source}},
                loading=loading, pulley=pulley, quad=sensor_quad,
            )  # fmt: skip
            what = f"{given.n_poses} poses from {poses_file}, {len(labels)} station(s)"
        elif path == "trajectory":
            rms = 1.0 if unmodelled is None else unmodelled
            sim = trajectory_campaign(
                nominal, errs, rng, poses, noise=NoiseModel("uniform", noise),
                unmodelled_rms_mm=rms,
            )  # fmt: skip
            what = f"{poses} poses along a trajectory, 1 station, unmodelled error {rms:g} mm RMS"
        else:
            sim = simulate_stations(
                nominal, errs, poses, rng, n_stations=stations,
                noise=NoiseModel("uniform", noise), offsets=(offset,) * stations,
                loading=loading, pulley=pulley, quad=sensor_quad,
            )  # fmt: skip
            what = f"{poses} poses, {stations} station(s)"
        if pulley or sensor_quad:
            what += f", pulley radius {pulley:g} mm, quadratic term {sensor_quad:g} /mm"
        if loading is not None:
            what += (
                ", compliance "
                + ", ".join(f"c[{j + 1}] {v:g}" for j, v in enumerate(loading.compliance) if v)
                + " rad/(N m)"
            )
        data_path, robot_path, truth_path = write_simulation(
            sim, errs, out_dir, fmt, seed, noise, force=force, station_column=station_column
        )
    except RobcalError as exc:
        _fail(str(exc))
        return
    for note in notes:
        _say(note)
    out.print(f"wrote {data_path} ({what}), {robot_path} and {truth_path}")


def _poses_file_stations(
    poses_file: Path,
    given: Any,
    anchor_xyz: tuple[float, float, float] | None,
    stations: int,
    nominal: Robot,
    notes: list[str],
) -> tuple[tuple[str, ...], tuple[tuple[float, float, float], ...], str, bool]:
    """The stations of a ``--poses-file``: labels, anchors (``--anchor``, the ``plan.json``
    beside the file, or the default placement), where they came from, and whether the file has
    a station column."""
    from robcal.errors import DataError
    from robcal.io.dataset import read_plan_anchors
    from robcal.simulation import station_anchors

    station_column = given.station_labels != ("",)  # the file has a station column
    labels = given.station_labels if station_column else ("A",)
    if stations not in (1, len(labels)):
        raise InputError(f"{poses_file} has {len(labels)} station(s); --poses-file sets "
                         "the stations, drop --stations")  # fmt: skip
    plan_path = poses_file.parent / "plan.json"
    planned = None
    if anchor_xyz is None and plan_path.is_file():
        planned = read_plan_anchors(plan_path)
    if anchor_xyz is not None:
        if len(labels) > 1:
            raise InputError(f"--anchor places one station, but {poses_file} has "
                             f"{len(labels)} ({', '.join(labels)}); drop "
                             "--anchor")  # fmt: skip
        anchors: tuple[tuple[float, float, float], ...] = (anchor_xyz,)
        source = "--anchor"
    elif planned is not None:
        if not station_column:
            if len(planned) != 1:
                raise DataError(f"{poses_file}: no station column, but {plan_path} "
                                f"plans {len(planned)} stations ({', '.join(planned)}); "
                                "add a station column")  # fmt: skip
            labels = tuple(planned)
        for k, name in enumerate(labels):
            if name not in planned:
                row = int(given.rows[given.station == k][0])
                raise DataError(f"{poses_file} row {row}, column 'station': station "
                                f"{name!r} has no anchor in {plan_path} (anchors_mm "
                                f"has {', '.join(planned)})")  # fmt: skip
        anchors = tuple(planned[name] for name in labels)
        source = str(plan_path)
        notes.append(f"anchors from {plan_path}")
    else:
        anchors = station_anchors(nominal, len(labels))
        source = "default placement"
        notes.append(f"anchors: the default placement (no --anchor, no anchors_mm in "
                     f"{plan_path})")  # fmt: skip
    return labels, anchors, source, station_column


def _with_tool_and_payload(model: Robot, tool: str | None, payload: str | None) -> Robot:
    """``model`` with ``--tool x,y,z`` (mm, flange frame) and ``--payload KG[,x,y,z]``."""
    if tool is not None:
        xyz = _parse_xyz(tool, "--tool")
        assert xyz is not None
        model = model.with_tool(xyz)
    if payload is not None:
        model = replace(model, payload=_parse_payload(payload))
    return model


#: Above the heaviest payload any serial industrial robot is rated for (about 2.3 t): a mass
#: given in grams.
_HEAVIEST_PAYLOAD_KG = 2500.0


def _parse_payload(text: str | None) -> Any:
    """``KG[,x,y,z]`` (kg; mm in the flange frame) as a :class:`robcal.gravity.Payload`."""
    from robcal.gravity import Payload

    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--payload must be KG or KG,x,y,z (kg, mm), got {text!r}") from None
    if len(values) not in (1, 4) or not values[0] >= 0:
        raise InputError(f"--payload must be KG or KG,x,y,z with KG >= 0 (kg, mm), got {text!r}")
    if values[0] > _HEAVIEST_PAYLOAD_KG:
        raise InputError(f"--payload {values[0]:g} kg: no serial robot carries more than "
                         f"{_HEAVIEST_PAYLOAD_KG:g} kg; robcal reads kg here: did you give "
                         "grams?")  # fmt: skip
    com = values[1:] if len(values) == 4 else [0.0, 0.0, 0.0]
    return Payload(values[0], np.array(com))


def _parse_compliance(text: str, n_joints: int) -> Any:
    """``JOINT:VALUE,...`` (rad/(N m)) as an array of one compliance per joint."""
    out = np.zeros(n_joints)
    for part in (p.strip() for p in text.split(",") if p.strip()):
        try:
            joint, value = part.split(":")
            j, v = int(joint), float(value)
        except ValueError:
            raise InputError(f"--compliance: {part!r} must be JOINT:VALUE (rad/(N m)), e.g. "
                             "2:2e-6") from None  # fmt: skip
        if not 1 <= j <= n_joints:
            raise InputError(f"--compliance: joint {j} is not among 1..{n_joints}")
        if not (np.isfinite(v) and 0 <= v < 1e-3):
            raise InputError(f"--compliance: {v:g} rad/(N m) for joint {j} is not a compliance "
                             "(0 to 1e-3; industrial joints are about 1e-7 to 1e-5)")  # fmt: skip
        out[j - 1] = v
    return out


def _loading(
    nominal: Robot, compliance: str | None, payload: str | None, second: float | None, n: int
) -> Any:
    """The simulation's :class:`robcal.simulation.Loading`, or None without --compliance."""
    from robcal.simulation import Loading, alternating_payloads

    pay = _parse_payload(payload)
    if compliance is None:
        if pay is not None or second is not None:
            raise InputError("--payload and --second-payload load a compliant robot: add "
                             "--compliance")  # fmt: skip
        return None
    if second is not None and not second >= 0:
        raise InputError(f"--second-payload must be 0 kg or more, got {second}")
    c = _parse_compliance(compliance, nominal.n_joints)
    first = 0.0 if pay is None else pay.mass
    com = (0.0, 0.0, 0.0) if pay is None else tuple(float(v) for v in pay.com)
    return Loading(c, alternating_payloads(n, first, second), com)  # type: ignore[arg-type]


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
            help="The controller's nominal robot: a built-in name, a robot YAML file or a URDF "
            "file (default: the built-in the model was calibrated from)."
        ),
    ] = None,
    out_file: Annotated[
        Path, typer.Option("--out", help="CSV of corrected joint commands.")
    ] = Path("compensated.csv"),
    match: Annotated[str, typer.Option(help="pose (default) or position.")] = "pose",
    sheet: Annotated[str | None, typer.Option(help="Sheet of an .xlsx targets file.")] = None,
    length_unit: Annotated[
        str, typer.Option(help="Unit of the x, y, z targets: mm (default) or m.")
    ] = "mm",
) -> None:
    """Corrected joint commands that make the calibrated robot reach the nominal targets."""
    from robcal.compensation import check_same_robot, compensate_joints, compensate_positions
    from robcal.io.dataset import read_targets
    from robcal.report.compensation_report import write_compensation_csv

    try:
        check_output_file(out_file)
        calibrated = load_robot(model)
        base = nominal or calibrated.name.removesuffix("_calibrated")
        if base not in builtin_names() and nominal is None:
            raise InputError(f"{model}: name the nominal robot with --nominal")
        nominal_robot = load_robot(base)
        check_same_robot(nominal_robot, calibrated)
        if match not in ("pose", "position"):
            raise InputError(f"--match must be pose or position, got {match!r}")
        wanted = read_targets(targets, nominal_robot.n_joints, length_unit=length_unit,
                              sheet=sheet)  # fmt: skip
        if wanted.positions is not None:
            result = compensate_positions(nominal_robot, calibrated, wanted.positions, wanted.q,
                                          labels=wanted.rows)  # fmt: skip
            kind = "tool positions"
        else:
            assert wanted.q is not None
            how: Literal["pose", "position"] = "pose" if match == "pose" else "position"
            result = compensate_joints(nominal_robot, calibrated, wanted.q, match=how,
                                       labels=wanted.rows)  # fmt: skip
            kind = "joint programs"
        write_compensation_csv(result, out_file, rows=wanted.rows)
    except RobcalError as exc:
        _fail(str(exc))
        return
    n = result.q.shape[0]
    out.print(
        f"{n} {kind}: {n - result.n_refused} compensated (largest predicted residual "
        f"{float(np.max(result.predicted_error[result.ok], initial=0.0)):.2e} mm), "
        f"{result.n_refused} refused; wrote {out_file}"
    )
    if np.any(calibrated.compliance):
        kg = 0.0 if calibrated.payload is None else calibrated.payload.mass
        _say(f"  the model's joint compliance is included: the joints bend under gravity "
             f"with a {kg:g} kg payload"
             f"{' and the link masses' if calibrated.masses else ''}; a different load needs "
             "a model calibrated (or stated) with it")  # fmt: skip
    for reason in result.reasons:
        if reason:
            _say(f"  [yellow]refused:[/yellow] {reason}")
    if result.n_refused:
        raise typer.Exit(1)


@app.command()
def plan(
    robot: Annotated[str, typer.Option(help=ROBOT_HELP)] = "er20_c10",
    instrument: Annotated[
        str,
        typer.Option(
            help="drawwire (distances to an anchor), tracker (positions) or ballbar (distances "
            "between pairs of poses)."
        ),
    ] = "drawwire",
    bar_length: Annotated[
        float | None, typer.Option(help="Ballbar length (mm; default 150).")
    ] = None,
    poses: Annotated[
        int, typer.Option(help="Poses to plan (with --audit: extra poses to add).")
    ] = 30,
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the plan.")] = Path(
        "robcal-plan"
    ),
    anchor: Annotated[
        str | None,
        typer.Option(help="Fixed anchor(s) x,y,z in mm, base frame; several: x,y,z;x,y,z."),
    ] = None,
    anchor_region: Annotated[
        str | None,
        typer.Option(
            help="Box xmin,xmax,ymin,ymax,zmin,zmax (mm) in which robcal places each anchor."
        ),
    ] = None,
    stations: Annotated[int, typer.Option(help="Draw-wire stations (anchors).")] = 1,
    joint_box: Annotated[
        str | None,
        typer.Option(help="Joint ranges in deg, e.g. 1:-30:90,4:-4:4 (others: the limits)."),
    ] = None,
    workspace: Annotated[
        str | None,
        typer.Option(help="Box xmin,xmax,ymin,ymax,zmin,zmax (mm) for the tool point."),
    ] = None,
    floor: Annotated[
        float | None, typer.Option(help="Height (mm, base frame) no joint or tool may go below.")
    ] = None,
    singularity: Annotated[
        float | None,
        typer.Option(
            help="Minimum singularity margin (smallest singular value of the scaled "
            "joint Jacobian; default 0.0025, 0 for none)."
        ),
    ] = None,
    cable: Annotated[
        str | None, typer.Option(help="Draw-wire cable length range min,max (mm).")
    ] = None,
    criterion: Annotated[
        str, typer.Option(help="D (log det, recommended), E, O1 (Borm and Menq) or I.")
    ] = "D",
    sigma: Annotated[
        float | None,
        typer.Option(help="Accuracy of one reading, mm (default: draw-wire 0.01, tracker 0.02)."),
    ] = None,
    candidates: Annotated[
        int, typer.Option(help="Candidate poses drawn inside the constraints.")
    ] = 20000,
    extras: Annotated[
        str, typer.Option(help="Also identify: tool, offset, scale, beta (as calibrate).")
    ] = "",
    tolerance: Annotated[
        str | None, typer.Option(help="Tolerances overriding the robot's (as calibrate).")
    ] = None,
    audit: Annotated[
        Path | None,
        typer.Option(help="A measured campaign to evaluate; --poses extra poses are planned."),
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML column map of --audit.")] = None,
    joints: Annotated[str | None, typer.Option(help="Joint columns of --audit.")] = None,
    distance: Annotated[str | None, typer.Option(help="Distance column of --audit.")] = None,
    station: Annotated[str | None, typer.Option(help="Station column of --audit.")] = None,
    position: Annotated[
        str | None, typer.Option(help="Tracker position columns x,y,z of --audit.")
    ] = None,
    joint_unit: Annotated[str | None, typer.Option(help="deg (default) or rad.")] = None,
    length_unit: Annotated[str | None, typer.Option(help="mm (default) or m.")] = None,
    decimal: Annotated[str | None, typer.Option(help="Decimal mark of --audit: . or ,")] = None,
    tool: Annotated[
        str | None,
        typer.Option(help="Tool point x,y,z in the flange frame (mm), if not the robot file's."),
    ] = None,
    payload: Annotated[
        str | None,
        typer.Option(
            help="Payload KG[,x,y,z] (kg; mm, flange frame) loading the joints, for "
            "--extras compliance."
        ),
    ] = None,
    curve: Annotated[
        bool, typer.Option(help="Predict the accuracy against the number of poses (10-200).")
    ] = True,
    seed: Annotated[int, typer.Option(help="Seed of the candidate pool.")] = 0,
    workers: Annotated[
        int,
        typer.Option(
            help="Worker processes for the curve's designs (default 1: here; a cluster's start "
            "costs more than it saves on a small machine)."
        ),
    ] = 1,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Run the curve's designs on a running dask cluster: tcp://HOST:PORT."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace an earlier plan in --out.")
    ] = False,
) -> None:
    """Plan a campaign before measuring: which poses, where the anchor, how many are enough."""
    from robcal.planning.candidates import (
        DEFAULT_SINGULARITY,
        Constraints,
        joint_box_from_text,
    )
    from robcal.planning.plan import (
        audit_campaign,
        fit_measured,
        make_setup,
        plan_campaign,
        setup_from_data,
    )
    from robcal.report.plan_report import PLAN_FILES, write_plan

    try:
        check_output_dir(out_dir, force, PLAN_FILES)
        model = load_robot(robot)
        model = _with_tool_and_payload(model, tool, payload)
        ext = parse_extras(extras)
        box = (joint_box_from_text(model, joint_box) if joint_box else
               np.stack([model.q_min, model.q_max], axis=1))  # fmt: skip
        cons = Constraints(
            joint_box=box,
            workspace=_length_box(workspace, "--workspace"),
            floor=floor,
            singularity=DEFAULT_SINGULARITY if singularity is None else (singularity or None),
            cable=_parse_range(cable, "--cable"),
        )
        if candidates < 100:
            raise InputError(f"--candidates must be at least 100, got {candidates}")
        rng = np.random.default_rng(seed)
        tol = tolerance or ""
        with Console(stderr=True).status("drawing candidates and planning") as status:

            def drawn(accepted: int, wanted: int) -> None:
                status.update(f"drawing candidates: {accepted:,} of {wanted:,}"
                              if accepted < wanted else "planning")  # fmt: skip

            if audit is not None:
                if anchor or anchor_region:
                    raise InputError("--audit takes the anchors from the data; drop --anchor "
                                     "and --anchor-region")  # fmt: skip
                cmap = _column_map(config, joints, distance, station, None, joint_unit,
                                   length_unit, position, decimal)  # fmt: skip
                data = read_dataset(audit, model.n_joints, cmap)
                setup = setup_from_data(model, data, sigma, ext)
                result = audit_campaign(model, setup, data.q, data.station, cons, rng, poses,
                                        criterion, candidates, ext, tol, drawn)  # fmt: skip
                assert result.audit is not None
                result.audit["file"] = str(audit)
                status.update("fitting the measured readings")
                result.audit["fit"] = fit_measured(model, data, result.free, setup.sigma)
            else:
                if cable is not None and instrument != "drawwire":
                    raise InputError("--cable applies to --instrument drawwire only")
                fixed = _parse_anchors(anchor)
                if fixed is not None and anchor_region:
                    raise InputError("give --anchor (fixed) or --anchor-region (robcal "
                                     "chooses), not both")  # fmt: skip
                if fixed is not None and stations not in (1, len(fixed)):
                    raise InputError(f"--stations {stations} but {len(fixed)} anchor(s) in "
                                     "--anchor")  # fmt: skip
                n_st = len(fixed) if fixed is not None else stations
                setup = make_setup(model, instrument, sigma, fixed, n_st, bar_length)
                region = _length_box(anchor_region, "--anchor-region")
                result = plan_campaign(
                    model, setup, poses, cons, rng, criterion, candidates, region, ext, tol,
                    curve=None if not curve else PLAN_CURVE, workers=workers, scheduler=scheduler,
                    progress=drawn,
                )  # fmt: skip
            status.update("writing the plan")
            files = write_plan(result, out_dir, force=force)
    except RobcalError as exc:
        _fail(str(exc))
        return
    _print_plan(result, files)


#: Pose counts of ``robcal plan``'s predicted-accuracy curve.
PLAN_CURVE = (10, 15, 20, 25, 30, 40, 50, 75, 100, 150, 200)


def _parse_range(text: str | None, option: str) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option} must be two numbers min,max in mm, got {text!r}") from None
    if not 0 < lo < hi:
        raise InputError(f"{option} must be min,max with 0 < min < max (mm), got {text!r}")
    _not_metres((lo, hi), option, text)
    return lo, hi


#: Lengths (mm) below which every value of a length option reads as metres typed for mm.
_METRES_HINT_MM = 20.0


def _not_metres(values: Sequence[float], option: str, text: str) -> None:
    """Refuse a length option whose every value is below 20 mm: metres typed for mm."""
    if values and max(abs(v) for v in values) < _METRES_HINT_MM:
        raise InputError(f"{option} {text!r}: every value is below {_METRES_HINT_MM:g} mm; "
                         "robcal reads mm here: did you give metres?")  # fmt: skip


def _length_box(text: str | None, option: str) -> Any:
    """A (3, 2) box in mm from ``xmin,xmax,ymin,ymax,zmin,zmax``, refused when it reads as
    metres."""
    from robcal.planning.candidates import box_from_text

    if not text:
        return None
    box = box_from_text(text, option)
    _not_metres([float(v) for v in box.reshape(-1)], option, text)
    return box


def _parse_anchors(text: str | None) -> list[tuple[float, float, float]] | None:
    if text is None:
        return None
    out = []
    for part in text.split(";"):
        xyz = _parse_xyz(part.strip(), "--anchor")
        assert xyz is not None
        _not_metres(xyz, "--anchor", part.strip())
        out.append(xyz)
    return out


def _print_plan(result: Any, files: dict[str, Path]) -> None:
    s = result.setup
    pool = result.pool
    what = (
        f"ballbar distances between pairs of poses {s.bar_length:g} mm apart"
        if s.pairs
        else "draw-wire distances"
        if s.instrument == "drawwire"
        else "laser-tracker positions"
    )
    out.print(f"[bold]Campaign plan[/bold] for {result.robot.name}: {what}, sigma {s.sigma:g} mm "
              f"per reading, criterion {result.criterion}")  # fmt: skip
    rej = ", ".join(f"{k} {v:,}" for k, v in pool.rejected.items() if v) or "none"
    unit = "pairs" if s.pairs else "poses"
    measurable = (f"; {result.n_units:,} measurable pose-station pairs" if s.anchors is not None
                  else "")  # fmt: skip
    out.print(f"  candidates: {pool.q.shape[0]:,} {unit} inside the constraints ({pool.drawn:,} "
              f"poses drawn; rejected: {rej}){measurable}")  # fmt: skip
    out.print(f"  identified: {len(result.free)} parameters; the instrument cannot see "
              f"{len(result.eliminated)} (see plan.json)")  # fmt: skip
    if s.anchors is not None:
        for lab, a in zip(s.labels, s.anchors, strict=True):
            name = f"station {lab}" if lab else "anchor"
            out.print(f"  {name}: ({a[0]:.1f}, {a[1]:.1f}, {a[2]:.1f}) mm")
    a = result.anchor_search
    if a is not None:
        out.print(f"  anchor search: {a.evaluated} placements tried in the region; criterion "
                  f"{a.chosen_value:.4g} against {a.centre_value:.4g} at the region's centre "
                  f"(predicted validation RMS {result.planned.validation_rms:.4g} mm against "
                  f"{a.centre_prediction.validation_rms:.4g} mm there)")  # fmt: skip
    if result.audit is not None:
        m = result.audit["measured"]
        out.print(f"  audited campaign: {result.audit['n_measured']} poses; predicted validation "
                  f"RMS {m.validation_rms:.4g} mm, tool point {m.position_rms:.4g} mm")  # fmt: skip
        if result.audit["measured_sentence"]:
            _say(f"  [yellow]{result.audit['measured_sentence']}[/yellow]")
        fit = result.audit.get("fit")
        if fit is not None:
            words = fit.sentence()
            _say(f"  [red]{words}[/red]" if words else
                 f"  a fit of the measured readings leaves {fit.rms:.3g} mm RMS, "
                 f"{fit.ratio:.1f}x the stated sigma")  # fmt: skip
    _print_plan_table(result)
    if result.sentence:
        _say(f"[yellow]{result.sentence}[/yellow]")
    for w in result.warnings:
        _say(f"[yellow]warning:[/yellow] {w}")
    if result.curve:
        cells = "  ".join(f"{c.n_poses}: {c.planned:.3g}/{c.random:.3g}" for c in result.curve)
        _say(f"  predicted validation RMS (mm), planned/random, by poses: {cells}")  # fmt: skip
    _say("wrote " + ", ".join(str(p) for p in files.values()))
    if s.pairs:
        _say("  each row of poses.csv is a pair: measure the bar between pose a and pose b; "
             "robcal.problems.PairProblem calibrates from the readings (Python)")  # fmt: skip
    if s.anchors is not None:
        _say(f"  next: robcal simulate --poses-file {files['poses.csv']} checks the plan "
             "against a known truth; then measure the poses, add a 'distance' column (mm) "
             "and run robcal calibrate on the file (it holds 20% of the poses out to "
             "validate: plan for them, or validate with --kfold 5)")  # fmt: skip


def _print_plan_table(result: Any) -> None:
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
    t.add_row("predicted validation RMS (mm)", *[f"{p.validation_rms:.4g}" for _, p in preds], "")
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
        t.add_row(f"std {rec.name} ({display_unit(rec.unit)})", *cells, tol)
    out.print(t)


@app.command("import-bag")
def import_bag(
    bag: Annotated[Path, typer.Argument(help="A ROS 2 bag: its folder (sqlite3 or mcap).")],
    joints_topic: Annotated[
        str, typer.Option("--joints", help="The sensor_msgs/msg/JointState topic.")
    ],
    measure: Annotated[
        str,
        typer.Option(
            help="The measurement topic: geometry_msgs/msg/PointStamped or PoseStamped, "
            "std_msgs/msg/Float64 or sensor_msgs/msg/Range (metres)."
        ),
    ],
    out_file: Annotated[Path, typer.Option("--out", help="The CSV file to write.")],
    tolerance_ms: Annotated[
        float,
        typer.Option(help="Largest time to the nearer joint state while the robot moves (ms)."),
    ] = 5.0,
    still_deg: Annotated[
        float,
        typer.Option(
            help="The robot counts as still across two joint states when no joint differs "
            "by more than this (deg); then the tolerance does not apply."
        ),
    ] = 0.001,
    robot: Annotated[
        str | None,
        typer.Option(help="Robot name or file: order the joints by its names and check them."),
    ] = None,
    distro: Annotated[str, typer.Option(help="Message definitions: humble or jazzy.")] = "humble",
    stamps: Annotated[
        str, typer.Option(help="auto (header stamps when set), header or receive (bag time).")
    ] = "auto",
) -> None:
    """Pair a bag's measurements with the joint states nearest in time; write a CSV for
    calibrate."""
    from robcal.io.bag import read_bag, write_bag_csv

    try:
        check_output_file(out_file)
        names: tuple[str, ...] | None = None
        n_joints: int | None = None
        if robot is not None:
            model = load_robot(robot)
            n_joints = model.n_joints
            default = tuple(f"j{k + 1}" for k in range(n_joints))
            names = None if model.joint_names == default else model.joint_names
        result = read_bag(
            bag, joints_topic, measure, tolerance_ms=tolerance_ms, still_deg=still_deg,
            joint_names=names, n_joints=n_joints, distro=distro, stamps=stamps,
        )  # fmt: skip
        written = write_bag_csv(result, out_file)
    except RobcalError as exc:
        _fail(str(exc))
        return
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("rosbags"):
            raise
        _fail("import-bag needs the rosbags package: pip install 'robcal[ros]'")
        return
    for note in result.notes:
        out.print(note, soft_wrap=True, markup=False)
    out.print(result.summary(), soft_wrap=True, markup=False)
    position = "" if result.kind == "length" else " --position x_mm,y_mm,z_mm"
    out.print(f"wrote {written} ({result.n_paired} rows); calibrate with: robcal calibrate "
              f"--robot {robot or 'ROBOT'} --data {written}{position}", soft_wrap=True,
              markup=False)  # fmt: skip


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


#: Exit status of a run stopped by Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130


def main() -> None:
    """Entry point of the ``robcal`` console script.

    Ctrl-C ends any command with exit status 130 and the one line ``robcal: interrupted`` on
    stderr, no traceback; the commands' writers leave no partial output (:mod:`robcal.outputs`).
    Typer turns ``KeyboardInterrupt`` into exit status 130 itself; one that escapes it (raised
    while Typer sets up or winds down) is caught here. Further Ctrl-C while the first one stops
    the command are ignored, so they cannot break the stopping (which is bounded: workers get a
    second to end before they are killed).
    """
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        app()
    except SystemExit as exc:
        if exc.code == EXIT_INTERRUPTED:
            _interrupted()
        raise
    except KeyboardInterrupt:
        _interrupted()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _interrupted() -> NoReturn:
    # On a terminal the line follows the echoed ^C; start it afresh.
    sys.stderr.write(("\n" if sys.stderr.isatty() else "") + "robcal: interrupted\n")
    sys.stderr.flush()
    raise SystemExit(EXIT_INTERRUPTED)


if __name__ == "__main__":
    main()
