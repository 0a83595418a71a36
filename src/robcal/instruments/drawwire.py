"""Draw-wire sensors: the cable length from a fixed anchor to the tool point, one per pose."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.instruments.record import Column, Instrument
from robcal.measurements.point_distance import DEFAULT_SIGMA_MM, DistanceStations, PointDistance
from robcal.problems.chain import JointBlock
from robcal.problems.readings import Problem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def plan_model(
    sigma: float, anchors: FloatArray | None, labels: tuple[str, ...]
) -> PointDistance | DistanceStations:
    """The stations a plan places (zero offsets), one per anchor."""
    if anchors is None:
        raise ValueError("a draw-wire plan needs its anchors")
    sensors = tuple(PointDistance((float(a[0]), float(a[1]), float(a[2])), sigma=sigma)
                    for a in anchors)  # fmt: skip
    return sensors[0] if len(sensors) == 1 else DistanceStations(sensors, labels)


def plan_problem(
    robot: Robot,
    model: PointDistance | DistanceStations,
    q: FloatArray,
    station: NDArray[np.intp],
    free: Sequence[str],
    blocks: Sequence[JointBlock],
) -> Problem:
    """One reading per planned pose, of its station, at zero readings."""
    return Problem(robot, model, q, np.zeros(q.shape[0]), tuple(free), station, blocks=blocks)


INSTRUMENT = Instrument(
    name="drawwire",
    aliases=(),
    measures="cable length from a fixed anchor to the tool point (one or several stations)",
    model="PointDistance / DistanceStations: |p - anchor| with each station's zero, scale, "
    "quadratic term and guide-pulley radius",
    model_class=PointDistance,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("distance", "distance", "mm"),
        Column("station", "station", "label"),
    ),
    sigma=DEFAULT_SIGMA_MM,
    sigma_note="the paper's reading variance R = 1e-4 mm^2",
    error="distance",
    problem="ReadingsProblem",
    words=PointDistance.instrument,
    frame="the tool point relative to the anchor",
    plan_model=plan_model,
    plan_problem=plan_problem,
)
