"""A ball in fixed sockets: every pose of a group puts the ball centre at one unknown point."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.instruments.record import Column, Instrument
from robcal.measurements.fixed_point import DEFAULT_SIGMA_MM, FixedPoints
from robcal.problems.chain import JointBlock
from robcal.problems.contact import ContactProblem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def plan_targets(
    sockets: FixedPoints, extent: FloatArray | None, n: int, rng: np.random.Generator
) -> tuple[FloatArray, NDArray[np.intp]]:
    """``n`` seated poses, the sockets in turn, each ball centre at its socket (the turn of
    the tool comes from the random start the robot is driven from)."""
    label = rng.permutation(np.arange(n, dtype=np.intp) % len(sockets.labels))
    return sockets.positions()[0][label], label


def plan_problem(
    robot: Robot,
    model: FixedPoints,
    q: FloatArray,
    station: NDArray[np.intp],
    free: Sequence[str],
    blocks: Sequence[JointBlock],
) -> ContactProblem:
    """Three readings per planned pose in its socket (``station`` the socket index), at exact
    contact: the problem ``robcal calibrate --instrument fixed-point`` builds."""
    return ContactProblem(robot, model, q, station, tuple(free), blocks=blocks)


INSTRUMENT = Instrument(
    name="fixed-point",
    aliases=("fixed-points", "socket", "sockets", "ball-in-socket"),
    measures="a ball on the flange seated in a fixed socket: every pose of a socket puts the "
    "ball centre at one unknown point (joint angles and a point label only)",
    model="FixedPoints: p - P_L (three readings per pose), each socket's position "
    "(point[L].*) identified with the robot; a known distance between two sockets fixes the "
    "scale",
    model_class=FixedPoints,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("label", "point", "label"),
    ),
    sigma=DEFAULT_SIGMA_MM,
    sigma_note="seating a ball in a socket repeats to about 0.02 mm per coordinate",
    error="position",
    problem="ContactProblem",
    words=FixedPoints.instrument,
    frame="none: sockets of unknown position do not fix a frame (the base is never seen)",
    plan_problem=plan_problem,
    plan_targets=plan_targets,
)
