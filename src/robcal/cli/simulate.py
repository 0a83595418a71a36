"""``robcal simulate``: a synthetic measurement file with the true robot beside it. The options
become a :class:`robcal.simulation_request.SimulationRequest`; what fits together, which anchors
a poses file gets and what is simulated are decided there."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robcal.cli.application import app
from robcal.cli.options import RobotOpt
from robcal.cli.parse import parse_compliance, parse_payload, parse_rezero, parse_xyz
from robcal.cli.ui import esc, fail, out, say
from robcal.errors import InputError, RobcalError
from robcal.io import load_robot
from robcal.joint_error_simulation import JointErrors, parse_backlash, parse_harmonics
from robcal.outputs import check_output_dir
from robcal.report.simulation_files import SIMULATION_FILES
from robcal.simulation_request import DEFAULT_POSES, SimulationRequest, simulate_request
from robcal.thermal_simulation import parse_temperature

#: The formats of the data file.
FORMATS = ("csv", "xlsx", "parquet")


# The command's own options (help texts), in the order of its signature.
_Stations = Annotated[int, typer.Option(help="Number of draw-wire stations.")]
_Errors = Annotated[
    str,
    typer.Option(help="'paper' or 'seed' (the paper's Table 2, er20_c10 only) or 'random'."),
]
_Noise = Annotated[float, typer.Option(help="Uniform noise half-width (mm).")]
_Offset = Annotated[float, typer.Option(help="Sensor zero offset of every station (mm).")]
_OutDir = Annotated[Path, typer.Option("--out", help="Folder for the files.")]
_Fmt = Annotated[str, typer.Option("--format", help="csv, xlsx or parquet.")]
_Path = Annotated[
    str,
    typer.Option(
        help="'random' (poses uniform within the limits) or 'trajectory' (a continuous "
        "path in a small region, one station: an ill-conditioned campaign)."
    ),
]
_Unmodelled = Annotated[
    float | None,
    typer.Option(
        help="RMS (mm) of a smooth reading error that depends on the cable direction, "
        "which the geometric model cannot represent (--path trajectory only; default 1.0)."
    ),
]
_PosesFile = Annotated[
    Path | None,
    typer.Option(
        "--poses-file",
        help="Read at these poses, in file order, instead of drawing them: a plan's "
        "poses.csv (j1..jN in deg, optional station column). Anchors: --anchor, else "
        "anchors_mm of the plan.json beside it, else the default placement.",
    ),
]
_Anchor = Annotated[
    str | None,
    typer.Option(help="Anchor x,y,z (mm) of the one station of --poses-file."),
]
_Compliance = Annotated[
    str | None,
    typer.Option(
        help="True joint compliance JOINT:VALUE,... in rad/(N m), e.g. "
        "2:2e-6,3:4e-6: the joints bend under gravity (with --payload)."
    ),
]
_Payload = Annotated[
    str | None, typer.Option(help="Payload KG[,x,y,z] (kg; centre of mass in mm, flange).")
]
_SecondPayload = Annotated[
    float | None,
    typer.Option(
        help="Every other pose carries this payload instead (kg), written to the "
        "payload_kg column: two loads tell compliance from geometry."
    ),
]
_Pulley = Annotated[
    float,
    typer.Option(
        help="Radius (mm) of every true station's guide pulley, swivelling about the base "
        "z axis: the cable's exit point moves with its direction (--extras pulley fits it)."
    ),
]
_SensorQuad = Annotated[
    float,
    typer.Option(
        "--sensor-quad",
        help="Quadratic term (1/mm) of every true station's reading, quad * L**2 "
        "(--extras sensor-poly fits it).",
    ),
]
_Instrument = Annotated[
    str,
    typer.Option(
        help="drawwire (readings), plane (touches of planes) or fixed-point (a ball "
        "seated in sockets): contacts write joints and a plane / point label."
    ),
]
_Planes = Annotated[
    int | None, typer.Option(help="Planes touched (1 to 3: table, wall, side; default 3).")
]
_Points = Annotated[
    int | None,
    typer.Option(help="Sockets (1 to 3; default 2, A and B 300 mm apart, their distance known)."),
]
_Latency = Annotated[
    float,
    typer.Option(
        help="Readings late by this many samples of row order (--path trajectory or "
        "--poses-file; the file has no time_s column): --extras latency fits it."
    ),
]
_Harmonics = Annotated[
    str | None,
    typer.Option(
        help="Joint transmission errors JOINT:K:AMPLITUDE_DEG[:PHASE_DEG],...: joint J turns "
        "by AMPLITUDE sin(K q + PHASE), e.g. 2:1:0.01,3:2:0.005:90 (--extras harmonics)."
    ),
]
_Backlash = Annotated[
    str | None,
    typer.Option(
        help="Backlash (play) DEG of every joint, or DEG,DEG,... one per joint: the joint "
        "turns by -play/2 times the sign of its last motion in row order (--extras backlash)."
    ),
]
_Rezero = Annotated[
    str | None,
    typer.Option(
        help="Re-zero the sensors: ROW:MM,... (file rows, header = row 1): from that row on "
        "every reading is MM more, e.g. 71:2.0,141:-1.5 (calibrate --segments fits it)."
    ),
]
_Temperature = Annotated[
    str | None,
    typer.Option(
        help="The arm warms along the rows: START:END[:linear|warmup] in deg C, e.g. 20:30 "
        "(linear in row order) or 18:28:warmup (a first-order approach, time constant a third "
        "of the campaign); every a, d and tool length grows by --thermal-coefficient per K "
        "from 20 deg C, written to a temperature_c column (--extras thermal fits it)."
    ),
]
_ThermalCoefficient = Annotated[
    float | None,
    typer.Option(
        "--thermal-coefficient",
        help="Linear expansion of the arm (1/K) with --temperature; default 1.2e-5 (steel), "
        "aluminium 2.3e-5.",
    ),
]
_Force = Annotated[bool, typer.Option("--force", help="Replace earlier simulation files in --out.")]


@app.command()
def simulate(
    robot: RobotOpt = "er20_c10",
    poses: Annotated[int, typer.Option(help="Number of poses.")] = DEFAULT_POSES,
    stations: _Stations = 1,
    errors: _Errors = "random",
    noise: _Noise = 0.02,
    offset: _Offset = 0.0,
    out_dir: _OutDir = Path("robcal-simulation"),
    fmt: _Fmt = "csv",
    seed: Annotated[int, typer.Option(help="Seed of the generator.")] = 0,
    path: _Path = "random",
    unmodelled: _Unmodelled = None,
    poses_file: _PosesFile = None,
    anchor: _Anchor = None,
    compliance: _Compliance = None,
    payload: _Payload = None,
    second_payload: _SecondPayload = None,
    pulley: _Pulley = 0.0,
    sensor_quad: _SensorQuad = 0.0,
    instrument: _Instrument = "drawwire",
    planes: _Planes = None,
    points: _Points = None,
    latency: _Latency = 0.0,
    harmonics: _Harmonics = None,
    backlash: _Backlash = None,
    rezero: _Rezero = None,
    temperature: _Temperature = None,
    thermal_coefficient: _ThermalCoefficient = None,
    force: _Force = False,
) -> None:
    """Write a synthetic measurement file with the true robot beside it, to test any data path."""
    from robcal.report.simulation_files import write_simulation

    try:
        check_output_dir(out_dir, force, SIMULATION_FILES)
        nominal = load_robot(robot)
        if fmt not in FORMATS:
            raise InputError(f"--format must be csv, xlsx or parquet, got {fmt!r}")
        request = SimulationRequest(
            poses=poses, stations=stations, errors=errors, noise_mm=noise, offset_mm=offset,
            seed=seed, path=path, unmodelled_rms_mm=unmodelled, poses_file=poses_file,
            anchor=parse_xyz(anchor), compliance=parse_compliance(compliance, nominal.n_joints),
            payload=parse_payload(payload), second_payload_kg=second_payload, pulley_mm=pulley,
            sensor_quad=sensor_quad, rezero=parse_rezero(rezero), instrument=instrument,
            planes=planes, points=points,
            joint_errors=JointErrors(latency, parse_harmonics(harmonics, nominal.n_joints),
                                     parse_backlash(backlash, nominal.n_joints)),
            warming=parse_temperature(temperature, thermal_coefficient),
        )  # fmt: skip
        sim = simulate_request(nominal, request)
        data_path, robot_path, truth_path = write_simulation(
            sim.data, sim.errors, out_dir, fmt, seed, noise, force=force,
            station_column=sim.station_column,
        )  # fmt: skip
    except RobcalError as exc:
        fail(str(exc))
        return
    for note in sim.notes:
        say(esc(note))
    out.print(f"wrote {data_path} ({sim.description}), {robot_path} and {truth_path}",
              markup=False)  # fmt: skip
