"""``robcal import-bag``: a ROS 2 bag's measurements paired with the joint states nearest in
time, written as a CSV for ``robcal calibrate``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robcal.cli.application import app
from robcal.cli.ui import fail, out
from robcal.errors import RobcalError
from robcal.io import load_robot
from robcal.outputs import check_output_file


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
        fail(str(exc))
        return
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("rosbags"):
            raise
        fail("import-bag needs the rosbags package: pip install 'robcal[ros]'")
        return
    for note in result.notes:
        out.print(note, soft_wrap=True, markup=False)
    out.print(result.summary(), soft_wrap=True, markup=False)
    position = "" if result.kind == "length" else " --position x_mm,y_mm,z_mm"
    out.print(f"wrote {written} ({result.n_paired} rows); calibrate with: robcal calibrate "
              f"--robot {robot or 'ROBOT'} --data {written}{position}", soft_wrap=True,
              markup=False)  # fmt: skip
