"""``robcal identifiability``: which parameters distances to one anchor can identify."""

from __future__ import annotations

import json
import sys
from typing import Annotated

import typer

from robcal.calibration import known_extras, parse_extras, station_problem
from robcal.cli.application import app
from robcal.cli.options import AnchorOpt, JsonOpt, LoadPayloadOpt, RobotOpt
from robcal.cli.parse import parse_xyz, with_tool_and_payload
from robcal.cli.ui import fail, out, print_identifiability
from robcal.errors import RobcalError
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.report.identifiability_report import identifiability_json
from robcal.simulation import default_anchor


@app.command()
def identifiability(
    robot: RobotOpt = "er20_c10",
    poses: Annotated[
        int, typer.Option(help="Random calibration poses within the joint limits.")
    ] = 50,
    seed: Annotated[int, typer.Option(help="Seed of the pose generator.")] = 0,
    anchor: AnchorOpt = None,
    extras: Annotated[
        str,
        typer.Option(help="Extra candidates, comma-separated: " + ", ".join(known_extras()) + "."),
    ] = "",
    subset: Annotated[
        str | None,
        typer.Option(help="Your own subset, comma-separated names: checked for full rank."),
    ] = None,
    method: Annotated[str, typer.Option(help="Subset choice: 'ordered' or 'qr'.")] = "ordered",
    as_json: JsonOpt = False,
    payload: LoadPayloadOpt = None,
) -> None:
    """Which parameters distances to one anchor can identify, and why the others cannot."""
    try:
        model = with_tool_and_payload(load_robot(robot), None, payload)
        a = parse_xyz(anchor) or default_anchor(model)
        problem = station_problem(model, a, poses, parse_extras(extras), seed)
        report = analyze(problem, subset=subset.split(",") if subset else None, method=method)
    except RobcalError as exc:
        fail(str(exc))
        return
    if as_json:
        sys.stdout.write(json.dumps(identifiability_json(report, model.name, poses, a)) + "\n")
        return
    out.print(
        f"Robot {model.name}: distances from the tool point to an anchor at "
        f"({', '.join(f'{v:g}' for v in a)}) mm, {poses} random poses within the joint limits"
    )
    print_identifiability(report, "Identifiability at the nominal model")
