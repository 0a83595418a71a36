"""A ballbar: the length between the tool points of two poses, one per pair."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.instruments.record import Column, Instrument
from robcal.measurements.pair_distance import SIGMA_MM, PairDistance
from robcal.problems.chain import JointBlock
from robcal.problems.pairs import PairProblem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def plan_model(sigma: float, anchors: FloatArray | None, labels: tuple[str, ...]) -> PairDistance:
    """A perfect bar (offset and scale zero)."""
    return PairDistance(sigma=sigma)


def plan_problem(
    robot: Robot,
    model: PairDistance,
    q: FloatArray,
    station: NDArray[np.intp],
    free: Sequence[str],
    blocks: Sequence[JointBlock],
) -> PairProblem:
    """One length per planned pair ``q[:, :n]`` to ``q[:, n:]``, at zero readings."""
    n, m = robot.n_joints, q.shape[0]
    both = np.concatenate([q[:, :n], q[:, n:]])
    pairs = np.stack([np.arange(m), m + np.arange(m)], axis=1)
    return PairProblem(robot, model, both, pairs, np.zeros(m), tuple(free), blocks=blocks)


INSTRUMENT = Instrument(
    name="ballbar",
    aliases=(),
    measures="length between the tool points of two poses (ISO 9283 style)",
    model="PairDistance: (1 + scale) |p_a - p_b| + offset",
    model_class=PairDistance,
    columns=(
        Column("a_joints, b_joints", "a_j1..a_jN, b_j1..b_jN", "deg"),
        Column("length", "length_mm", "mm"),
    ),
    sigma=SIGMA_MM,
    sigma_note="setting the bar's cups on the tool repeats to about 0.01 mm",
    error="length",
    problem="PairProblem",
    words=PairDistance.instrument,
    frame="none: a length does not see the robot's frame",
    plan_model=plan_model,
    plan_problem=plan_problem,
)
