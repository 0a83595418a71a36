"""A ball in fixed sockets: every pose of a group puts the ball centre at one unknown point."""

from __future__ import annotations

from robcal.instruments.record import Column, Instrument
from robcal.measurements.fixed_point import DEFAULT_SIGMA_MM, FixedPoints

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
)
