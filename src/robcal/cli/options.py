"""Options several commands share, each declared once as a typer ``Annotated`` alias, and the
calibration options of ``robcal calibrate`` and ``robcal batch`` gathered in
:class:`CalibrateArgs`.

A command lists an alias with its default (typer takes defaults from the signature, not from
``Annotated``); the calibration options' defaults are :class:`CalibrateArgs`'s, and
``tests/test_cli_ergonomics.py`` checks that both commands show the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Annotated, Any

import typer

from robcal.calibration import CalibrationOptions, known_extras, parse_extras
from robcal.cli.parse import column_map, names, with_tool_and_payload
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap
from robcal.robot import Robot

#: The help of every ``--robot`` option.
ROBOT_HELP = "A built-in robot name (robcal robots), a robot YAML file or a URDF file."
#: ``--subset`` values that mean the paper's eq. 28 (``seed`` kept for existing scripts).
SUBSET_PAPER = ("paper", "seed")
#: ``--errors`` values of ``robcal simulate`` that mean the paper's Table 2.
ERRORS_PAPER = ("paper", "seed")
#: The help of ``--sigma`` (calibrate, batch, plan).
SIGMA_HELP = "Accuracy of one reading, mm (default: draw-wire 0.01, tracker 0.02)."

RobotOpt = Annotated[str, typer.Option(help=ROBOT_HELP)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
AnchorOpt = Annotated[str | None, typer.Option(help="Anchor x,y,z in mm.")]
#: ``--payload`` of the commands that only analyse or plan (identifiability, plan).
LoadPayloadOpt = Annotated[
    str | None,
    typer.Option(
        help="Payload KG[,x,y,z] (kg; mm, flange frame) loading the joints, for "
        "--extras compliance."
    ),
]
JointUnitOpt = Annotated[str | None, typer.Option(help="deg (default) or rad.")]
LengthUnitOpt = Annotated[str | None, typer.Option(help="mm (default) or m.")]
SigmaOpt = Annotated[float | None, typer.Option(help=SIGMA_HELP)]
QuietOpt = Annotated[
    bool,
    typer.Option(
        "--quiet",
        help="Show no progress on stderr (none is shown either when stderr is not a terminal).",
    ),
]

# --- the calibration options (calibrate, batch) ----------------------------------------------
MethodOpt = Annotated[str, typer.Option(help="lm, lm_robust, ls, ekf, rpf or ekf+rpf.")]
ConfigOpt = Annotated[
    Path | None, typer.Option(help="YAML column map (columns: joints, distance, ...).")
]
JointsOpt = Annotated[str | None, typer.Option(help="Joint columns, comma-separated.")]
DistanceOpt = Annotated[str | None, typer.Option(help="Distance column.")]
StationOpt = Annotated[str | None, typer.Option(help="Station column (several anchors).")]
TcpOpt = Annotated[
    str | None, typer.Option(help="Controller TCP columns x,y,z, for a consistency check.")
]
PositionOpt = Annotated[
    str | None,
    typer.Option(help="Tracker position columns x,y,z: calibrate from positions instead."),
]
DecimalOpt = Annotated[str | None, typer.Option(help="Decimal mark of a CSV: . or ,")]
HoldoutOpt = Annotated[float, typer.Option(help="Fraction of poses kept for validation.")]
KfoldOpt = Annotated[int, typer.Option(help="k-fold cross-validation instead (k > 1).")]
ExtrasOpt = Annotated[
    str, typer.Option(help="Also identify, comma-separated: " + ", ".join(known_extras()) + ".")
]
SubsetOpt = Annotated[str | None, typer.Option(help="Identify exactly these names.")]
DropOutliersOpt = Annotated[
    bool, typer.Option("--drop-outliers", help="Leave out suspected outliers (listed).")
]
MinMoveOpt = Annotated[
    float | None,
    typer.Option(
        help="Leave out poses closer than MM to the last kept one (listed); "
        "default: count poses closer than 10 mm in a warning; 0: silent."
    ),
]
SplitSeedOpt = Annotated[int, typer.Option(help="Seed of the hold-out split.")]
PriorOpt = Annotated[
    str, typer.Option(help="tolerance: fit with the tolerances as prior (MAP); none: without.")
]
ToleranceOpt = Annotated[
    str | None,
    typer.Option(
        help="Tolerances overriding the robot's, e.g. a=1,alpha=0.1,d[4]=0.5,tool=2 "
        "(mm, deg; by name, block or kind; 'free' removes one)."
    ),
]
SplitOpt = Annotated[
    str,
    typer.Option(help="Validation split: random, blocked (contiguous rows) or column:NAME."),
]
StrictOpt = Annotated[
    bool,
    typer.Option(
        "--strict",
        help="Kept for scripts: an implausible change now always fails "
        "(exit 1, no model without --force).",
    ),
]
CurveOpt = Annotated[
    bool, typer.Option(help="Compute the prior-strength curve (5 blocked folds x 5 fits).")
]
SheetOpt = Annotated[str | None, typer.Option(help="Sheet of an .xlsx file to read.")]
HeaderRowOpt = Annotated[
    int | None,
    typer.Option(help="Row holding the column names (default 1); title rows above it are skipped."),
]
CalibrateForceOpt = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Write the model even if the fit did not help; replace earlier results in --out.",
    ),
]
ToolOpt = Annotated[
    str | None,
    typer.Option(help="Tool point x,y,z in the flange frame (mm), if not the file's."),
]
PayloadOpt = Annotated[
    str | None,
    typer.Option(
        help="Payload KG[,x,y,z] (kg; centre of mass in mm, flange frame) for "
        "--extras compliance; a payload_kg column overrides its mass per pose."
    ),
]
SolverOpt = Annotated[
    str,
    typer.Option(
        help="streamed (default, method lm): the readings reduced a chunk of poses at a "
        "time, for any length of campaign; dense: the whole Jacobian at once."
    ),
]
SegmentsOpt = Annotated[
    str,
    typer.Option(
        help="auto: find where the residual steps in row order (or time_s) and give each later "
        "run its own reading offset (draw-wire) or tracker pose; or a comma list of file rows "
        "(header = row 1) where a new run starts, e.g. 71,141. With --campaign: auto for every "
        "draw-wire and tracker-position part (a part's own 'segments' key wins)."
    ),
]

ContactInstrumentOpt = Annotated[
    str | None,
    typer.Option(
        "--instrument",
        help="plane or fixed-point: a contact file (joints and a label column) instead of "
        "readings; robcal instruments lists them.",
    ),
]
LabelOpt = Annotated[
    str | None, typer.Option(help="Label column of a contact file (default plane / point).")
]
DistancesOpt = Annotated[
    str | None,
    typer.Option(help="Known distances between sockets, mm: A-B:50[,B-C:30] (fixed-point)."),
]
ProbeRadiusOpt = Annotated[float, typer.Option(help="The touch probe ball's radius, mm (plane).")]
ExplainOpt = Annotated[
    bool,
    typer.Option(
        "--explain",
        help="Also rank what the model may lack (latency, compliance, harmonics, backlash, "
        "thermal expansion where a temperature_c column changes, the sensor's quadratic "
        "term and pulley, runs), each added alone, by blocked 5-fold "
        "validation and BIC; the written model is the base calibration's.",
    ),
]


@dataclass(frozen=True)
class CalibrateArgs:
    """The options ``robcal calibrate`` and ``robcal batch`` share, as typed, with their
    defaults (the aliases above say what each means)."""

    robot: str
    method: str = "lm"
    config: Path | None = None
    joints: str | None = None
    distance: str | None = None
    station: str | None = None
    tcp: str | None = None
    joint_unit: str | None = None
    length_unit: str | None = None
    position: str | None = None
    decimal: str | None = None
    holdout: float = 0.2
    kfold: int = 0
    extras: str = ""
    subset: str | None = None
    drop_outliers: bool = False
    min_move: float | None = None
    seed: int = 0
    prior: str = "tolerance"
    tolerance: str | None = None
    split: str = "random"
    sigma: float | None = None
    strict: bool = False
    curve: bool = True
    sheet: str | None = None
    header_row: int | None = None
    force: bool = False
    tool: str | None = None
    payload: str | None = None
    solver: str = "streamed"
    segments: str = ""

    @classmethod
    def of(cls, values: dict[str, Any]) -> CalibrateArgs:
        """The shared options out of a command's keyword arguments (``locals()``)."""
        return cls(**{f.name: values[f.name] for f in fields(cls)})


#: Options of ``calibrate`` that describe one file: a campaign file states them per part.
SINGLE_FILE_OPTIONS = ("config", "joints", "distance", "station", "tcp", "joint_unit",
                       "length_unit", "position", "decimal", "sheet", "sigma",
                       "header_row")  # fmt: skip


def calibration_setup(args: CalibrateArgs) -> tuple[Robot, ColumnMap, CalibrationOptions]:
    """The nominal robot (with ``--tool``, ``--payload``), the column map and the
    :class:`~robcal.calibration.CalibrationOptions` the options give; a bad one raises a
    one-line :class:`~robcal.errors.RobcalError`."""
    model = with_tool_and_payload(load_robot(args.robot), args.tool, args.payload)
    cmap = column_map(args.config, args.joints, args.distance, args.station, args.tcp,
                      args.joint_unit, args.length_unit, args.position, args.decimal)  # fmt: skip
    cmap = replace(cmap, sheet=args.sheet or cmap.sheet,
                   header_row=args.header_row or cmap.header_row)  # fmt: skip
    options = CalibrationOptions(
        method=args.method, holdout=args.holdout, kfold=args.kfold,
        extras=parse_extras(args.extras), subset=names(args.subset) if args.subset else None,
        drop_outliers=args.drop_outliers, seed=args.seed, min_move_mm=args.min_move,
        prior=args.prior, tolerance=args.tolerance or "", split=args.split, sigma=args.sigma,
        curve=args.curve, solver=args.solver, segments=args.segments,
    )  # fmt: skip
    return model, cmap, options
