"""A laser tracker's tool positions, x y z in its own frame, three readings per pose."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.instruments.record import Column, Instrument
from robcal.measurements.position import SIGMA_MM, Position
from robcal.problems.chain import JointBlock
from robcal.problems.readings import Problem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def plan_model(sigma: float, anchors: FloatArray | None, labels: tuple[str, ...]) -> Position:
    """The tracker a plan assumes (its pose is identified; the rows do not depend on it)."""
    return Position(sigma=sigma)


def plan_problem(
    robot: Robot,
    model: Position,
    q: FloatArray,
    station: NDArray[np.intp],
    free: Sequence[str],
    blocks: Sequence[JointBlock],
) -> Problem:
    """Three readings per planned pose, at zero readings."""
    return Problem(robot, model, q, np.zeros(3 * q.shape[0]), tuple(free), station,
                   blocks=blocks)  # fmt: skip


INSTRUMENT = Instrument(
    name="tracker-position",
    aliases=("tracker", "position", "laser-tracker"),
    measures="tool position x, y, z in the tracker's own frame",
    model="Position: R p + t, the tracker's pose (inst.*) identified with the robot",
    model_class=Position,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("position", "x_mm, y_mm, z_mm (--position)", "mm"),
    ),
    sigma=SIGMA_MM,
    sigma_note="a laser tracker's point at a few metres, about +-(15 um + 6 um/m) MPE",
    error="position",
    problem="ReadingsProblem",
    words=Position.instrument,
    frame="R p + t, the tracker's frame",
    plan_model=plan_model,
    plan_problem=plan_problem,
)
