"""A measurement file's data as its problem: the stated sigma, the instruments' start, the
candidates, the per-pose loads, and predictions on other poses of the same instruments."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError
from robcal.identifiability import analyze
from robcal.io.dataset import Dataset
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
    fit_anchor,
    fit_anchor_and_offset,
)
from robcal.measurements.position import Position, fit_instrument
from robcal.pipeline.options import (
    INSTRUMENT_SIGMA,
    SENSOR_EXTRAS,
    CalibrationOptions,
    block_names,
    joint_blocks,
)
from robcal.problems import Problem
from robcal.robot import Robot, parallel_betas

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


def reading_sigma(data: Dataset, options: CalibrationOptions) -> float:
    """The stated accuracy of one reading (mm): ``--sigma``, the column map's, or the
    instrument's default (:data:`INSTRUMENT_SIGMA`)."""
    if options.sigma is not None:
        return options.sigma
    if data.columns.sigma is not None:
        return data.columns.sigma
    return INSTRUMENT_SIGMA[data.kind]


def start_model(
    robot: Robot, data: Dataset, with_offset: bool, sigma: float | None = None
) -> Model | Position:
    """Anchors (and offsets) that best fit the readings with the nominal robot, per station; for
    a position file, the tracker pose that best maps the nominal tool points onto the readings.
    Each model states ``sigma`` (default :data:`INSTRUMENT_SIGMA`)."""
    sig = INSTRUMENT_SIGMA[data.kind] if sigma is None else sigma
    points = tool_points(robot, data.q)
    if data.positions is not None:
        if len(data.station_labels) > 1:
            raise DataError(f"{data.path}: positions from several instruments in one file are not "
                            "supported; calibrate from one tracker set-up at a time")  # fmt: skip
        return replace(fit_instrument(points, data.positions), sigma=sig)
    sensors = []
    for k, label in enumerate(data.station_labels):
        rows = data.station == k
        need = 5 if with_offset else 4
        if int(rows.sum()) < need:
            where = f"station {label!r}" if label else "the data"
            raise DataError(f"{data.path}: {where} has {int(rows.sum())} poses; fitting its anchor "
                            f"needs at least {need}")  # fmt: skip
        if with_offset:
            anchor, offset = fit_anchor_and_offset(points[rows], data.distance[rows])
        else:
            anchor, offset = fit_anchor(points[rows], data.distance[rows]), 0.0
        sensors.append(PointDistance((anchor[0], anchor[1], anchor[2]), offset=offset, sigma=sig))
    if len(sensors) == 1 and data.station_labels == ("",):
        return sensors[0]
    return DistanceStations(tuple(sensors), data.station_labels)


def candidates(robot: Robot, model: Model | Position, extras: Sequence[str]) -> list[str]:
    """MDH parameters, every anchor (or the tracker pose and the tool point), and the extras.

    The anchors are chosen by block (``anchor``); the sensor terms by the model's own layout
    (:meth:`~robcal.measurements.PointDistance.term_names`), never by guessing from a name:
    ``offset`` adds each station's zero (mm), ``scale`` its linear scale error, ``sensor-poly``
    its quadratic term ``sensor.quad`` (1/mm) and ``pulley`` its guide-pulley radius
    ``sensor.radius`` (mm), station by station, in the model's order.
    """
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    tool = [r.name for r in robot.parameters() if r.block == "tool"]
    betas = parallel_betas(robot) if "beta" in extras else []
    if isinstance(model, Position):
        return names + tool + [r.name for r in model.parameters()] + betas
    wanted = {n for e in extras if e in SENSOR_EXTRAS for n in model.term_names(SENSOR_EXTRAS[e])}
    names += [r.name for r in model.parameters() if r.block == "anchor" or r.name in wanted]
    return names + (tool if "tool" in extras else []) + betas


def pose_loads(data: Dataset, options: CalibrationOptions) -> dict[str, FloatArray]:
    """The per-pose data of the joint blocks: what they derived from the whole file's row order
    (``data.derived``, :func:`robcal.pipeline.prepare.with_row_data`) and the payload's mass at
    each pose (kg) from ``options.payload_column``, when compliance is identified and the file
    has that column."""
    col = options.payload_column
    if "compliance" not in options.extras or col not in data.others:
        return dict(data.derived)
    from robcal.problems.compliance import PAYLOAD_KG

    text = data.others[col]
    try:
        kg = np.array([float(v) for v in text], dtype=np.float64)
    except ValueError:
        bad = next(i for i, v in enumerate(text) if not is_number(v))
        raise DataError(f"{data.path} row {int(data.rows[bad])}, column {col!r}: expected a "
                        f"payload in kg, got {text[bad]!r}") from None  # fmt: skip
    if not np.all(np.isfinite(kg)) or np.any(kg < 0):
        bad = int(np.flatnonzero(~np.isfinite(kg) | (kg < 0))[0])
        raise DataError(f"{data.path} row {int(data.rows[bad])}, column {col!r}: a payload must "
                        f"be a mass of 0 kg or more, got {text[bad]!r}")  # fmt: skip
    return {**data.derived, PAYLOAD_KG: kg}


def is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def build_problem(robot: Robot, data: Dataset, options: CalibrationOptions) -> Problem:
    model = start_model(robot, data, "offset" in options.extras, reading_sigma(data, options))
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    loads = pose_loads(data, options)
    blocks = tuple(b.for_pose_data(loads) if hasattr(b, "for_pose_data") else b
                   for b in joint_blocks(robot, options.extras))  # fmt: skip
    free = (*candidates(robot, model, options.extras), *block_names(robot, blocks))
    problem = Problem(robot, model, data.q, readings, free, data.station, blocks=blocks,
                      pose_data=loads)  # fmt: skip
    stated: Problem = problem.with_tolerances(options.tolerance)
    return stated


def structural_rank(problem: Problem, seed: int = 0) -> int:
    """How many parameters this robot and these stations can identify with plenty of poses.

    The rank of the Jacobian at ``3 n + 30`` random configurations within the robot's limits,
    spread over the stations: independent of how many poses the data has, so that too few poses
    can be told apart from parameters that no data would identify.
    """
    rng = np.random.default_rng(seed)
    n = 3 * problem.n_free + 30
    q = rng.uniform(problem.robot.q_min, problem.robot.q_max, (n, problem.robot.n_joints))
    n_st = len(problem.model.labels) if isinstance(problem.model, DistanceStations) else 1
    station = np.arange(n) % n_st
    readings = np.zeros(n * problem.model.n_outputs)
    synthetic = Problem(problem.robot, problem.model, q, readings, problem.free, station,
                        blocks=problem.chain.blocks)  # fmt: skip
    return analyze(synthetic).rank


def per_pose(problem: Problem, residuals: FloatArray) -> FloatArray:
    """One error per pose (mm): the residual itself for distances, its length for positions."""
    k = problem.model.n_outputs
    return residuals if k == 1 else np.linalg.norm(residuals.reshape(-1, k), axis=1)


def predict_other(
    problem: Problem, estimate_full: FloatArray, data: Dataset, options: CalibrationOptions
) -> FloatArray:
    """Errors (mm) of a fitted problem's model on other poses of the same stations, with those
    poses' own loads (:func:`pose_loads`)."""
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    loads = pose_loads(data, options)
    predicted = problem.predict(estimate_full, data.q, data.station, loads)
    return per_pose(problem, predicted - readings)


def same_reference(problem: Problem, data: Dataset, options: CalibrationOptions) -> Problem:
    """``data``'s poses as a problem with ``problem``'s reference model and parameter records,
    so that its errors mean what ``problem``'s mean."""
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    out = Problem(problem.robot, problem.model, data.q, readings, problem.free, data.station,
                  blocks=problem.chain.blocks, pose_data=pose_loads(data, options))  # fmt: skip
    out.space = problem.space
    return out
