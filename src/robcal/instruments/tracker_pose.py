"""A laser tracker's 6D probe: position and orientation of the tool in the tracker's frame."""

from __future__ import annotations

from robcal.instruments.record import Column, Instrument
from robcal.measurements.position import SIGMA_MM, Position

INSTRUMENT = Instrument(
    name="tracker-pose",
    aliases=("6d", "pose", "tracker-6d"),
    measures="tool position (mm) and orientation of a 6D probe in the tracker's frame",
    model="PoseProblem: the tracker's pose (inst.*) and the probe's orientation on the flange "
    "(probe.*), position residuals by the position sigma, orientation by the orientation sigma",
    model_class=Position,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("position", "x_mm, y_mm, z_mm", "mm"),
        Column("orientation", "named convention", "deg"),
    ),
    sigma=SIGMA_MM,
    sigma_note="the tracker's point (as tracker-position); a pose file states its own position "
    "and orientation sigmas",
    error="position",
    problem="PoseProblem",
    words=Position.instrument,
    frame="R p + t, the tracker's frame",
)
