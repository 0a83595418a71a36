"""A touch probe on planes: every touch puts the probe's ball centre on one of a few planes."""

from __future__ import annotations

from robcal.instruments.record import Column, Instrument
from robcal.measurements.plane import DEFAULT_SIGMA_MM, Planes

INSTRUMENT = Instrument(
    name="plane",
    aliases=("planes", "touch-probe", "touch"),
    measures="a touch of a flat surface: the probe's ball centre lies its radius from the "
    "plane (joint angles and a plane label only)",
    model="Planes: n . (p - c0) - offset - radius, each plane's two tilts and offset "
    "(plane[L].*) identified with the robot, the stated probe radius",
    model_class=Planes,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("label", "plane", "label"),
    ),
    sigma=DEFAULT_SIGMA_MM,
    sigma_note="a touch-trigger probe's repeatability, about 0.01 mm",
    error="distance",
    problem="ContactProblem",
    words=Planes.instrument,
    frame="none: planes of unknown position do not fix a frame (the base is never seen)",
)
