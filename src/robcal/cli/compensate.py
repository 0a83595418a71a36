"""``robcal compensate``: corrected joint commands that make the calibrated robot reach the
nominal targets."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import typer

from robcal.cli.application import app
from robcal.cli.ui import esc, fail, say, warning_line
from robcal.errors import InputError, RobcalError
from robcal.io import builtin_names, load_robot
from robcal.outputs import check_output_file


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
        if wanted.q is not None and np.all(np.abs(np.degrees(wanted.q)) <= 2 * np.pi):
            say(warning_line(f"{targets}: every joint value is within +-6.3: j1..j"
                             f"{nominal_robot.n_joints} are read in deg; convert a file in "
                             "radians to degrees"))  # fmt: skip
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
        write_compensation_csv(result, out_file, rows=wanted.rows, others=wanted.others)
    except RobcalError as exc:
        fail(str(exc))
        return
    n = result.q.shape[0]
    say(
        f"{n} {kind}: {n - result.n_refused} compensated (largest predicted residual "
        f"{float(np.max(result.predicted_error[result.ok], initial=0.0)):.2e} mm), "
        f"{result.n_refused} refused; wrote {esc(out_file)}"
    )
    if np.any(calibrated.compliance):
        kg = 0.0 if calibrated.payload is None else calibrated.payload.mass
        say(f"  the model's joint compliance is included: the joints bend under gravity "
            f"with a {kg:g} kg payload"
            f"{' and the link masses' if calibrated.masses else ''}; a different load needs "
            "a model calibrated (or stated) with it")  # fmt: skip
    for reason in result.reasons:
        if reason:
            say(f"  [yellow]refused:[/yellow] {esc(reason)}")
    if result.n_refused:
        raise typer.Exit(1)
