"""One conformance suite for every measurement model, every problem class and every parameter
block: a new instrument or block added to the lists below gets all of these checks for free.
The checks themselves are :mod:`robcal.testing`, so a user's own model or problem is checked
the same way.

For each measurement model: readings against the Jacobians' own readings, both Jacobians against
central differences, ``predict_many`` against a loop of ``predict``, the vector round trip and
records that match the vector. For each problem: the Jacobian of every parameter against central
differences, shapes, the ``with_free`` and ``split`` round trips, batched residuals against a
loop of single ones, and the units of every record. Reference values are deliberately not zero
(offsets, scales, tracker poses), so that a term dropped in one path shows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from helpers import perturbed, random_q
from joint_scale_block import JointScale
from robcal import testing
from robcal.errors import InputError
from robcal.io import load_robot
from robcal.kinematics import forward, tool_points
from robcal.measurements import DistanceStations, FixedPoints, Planes, PointDistance, Position
from robcal.measurements.pair_distance import PairDistance, consecutive_pairs
from robcal.measurements.segmented import SegmentedDistance, SegmentedPosition
from robcal.problems import (
    Backlash,
    CombinedProblem,
    Compliance,
    ContactProblem,
    Harmonics,
    JointBlock,
    Latency,
    MeasurementModel,
    PairProblem,
    PoseProblem,
    Problem,
    Thermal,
)
from robcal.problems.combined import CombinedPiece
from robcal.problems.streamed import chunks
from robcal.rotations import rpy_matrix

N_POSES = 12


def _robot() -> Any:
    return perturbed(load_robot("er20_c10"), np.random.default_rng(3), beta=True)


def _q(n: int = N_POSES) -> np.ndarray:
    return random_q(load_robot("er20_c10"), np.random.default_rng(4), n)


# --- measurement models --------------------------------------------------------------------------
def _point() -> tuple[MeasurementModel, Any]:
    return PointDistance((1500.0, 900.0, 350.0), offset=37.5, scale=2e-3), None


def _stations() -> tuple[MeasurementModel, Any]:
    model = DistanceStations(
        (PointDistance((1500.0, 900.0, 350.0), 37.5, 2e-3), PointDistance((-300.0, 1400.0, 80.0),
                                                                          -12.0, -1e-3)),
        ("A", "B"),
    )  # fmt: skip
    return model, np.arange(N_POSES) % 2


def _pulley() -> tuple[MeasurementModel, Any]:
    """A station whose cable leaves over a 12 mm pulley swivelling about a tilted axis, with a
    quadratic reading term."""
    wire = PointDistance((1500.0, 900.0, 350.0), 37.5, 2e-3, quad=3e-6, radius=12.0,
                         axis=(0.2, -0.1, 1.0))  # fmt: skip
    return wire, None


def _pulley_stations() -> tuple[MeasurementModel, Any]:
    """Two stations, each with its own pulley (one on the base z axis) and quadratic term."""
    model = DistanceStations(
        (PointDistance((1500.0, 900.0, 350.0), 37.5, 2e-3, quad=-4e-6, radius=15.0),
         PointDistance((-300.0, 1400.0, 80.0), -12.0, -1e-3, quad=2e-6, radius=8.0,
                       axis=(1.0, 0.0, 0.3))),
        ("A", "B"),
    )  # fmt: skip
    return model, np.arange(N_POSES) % 2


def _position() -> tuple[MeasurementModel, Any]:
    return Position((250.0, -120.0, 40.0, 0.2, -0.1, 0.7)), None


def _segmented_stations() -> tuple[MeasurementModel, Any]:
    """Two stations re-zeroed twice (runs from rows 5 and 9): a step per later run each."""
    model = SegmentedDistance(_stations()[0], ("", "5", "9"),  # type: ignore[arg-type]
                              (2.0, -1.5, 0.7, 0.3))  # fmt: skip
    station, run = np.arange(N_POSES) % 2, np.arange(N_POSES) * 3 // N_POSES
    return model, station * 3 + run


def _segmented_tracker() -> tuple[MeasurementModel, Any]:
    """A tracker moved once (a run from row 8): a pose per run."""
    poses = (Position((250.0, -120.0, 40.0, 0.2, -0.1, 0.7)),
             Position((251.5, -118.0, 39.0, 0.21, -0.12, 0.69)))  # fmt: skip
    return SegmentedPosition(poses, ("", "8")), (np.arange(N_POSES) >= N_POSES // 2).astype(int)


def _pair() -> tuple[MeasurementModel, Any]:
    return PairDistance(offset=3.5, scale=1e-3), consecutive_pairs(N_POSES)


def _planes() -> tuple[MeasurementModel, Any]:
    """Three tilted planes, away from their reference normals, and a 6 mm probe ball."""
    model = Planes(("table", "wall", "side"),
                   ((1200.0, 0.0, 200.0), (1600.0, 100.0, 700.0), (900.0, 900.0, 600.0)),
                   ((0.0, 0.1, 1.0), (-1.0, 0.0, 0.2), (0.1, -1.0, 0.0)),
                   (0.01, -0.02, 3.0, -0.03, 0.02, -1.5, 0.015, 0.01, 0.7), radius=6.0)  # fmt: skip
    return model, np.arange(N_POSES) % 3


def _fixed_points() -> tuple[MeasurementModel, Any]:
    """Three sockets, two of them tied by known distances (a star C <- A -> B) along oblique
    directions, so that every coordinate of a tilt's effect is of the distance's size."""
    model = FixedPoints(("A", "B", "C"),
                        ((1200.0, -150.0, 400.0), (1390.0, 40.0, 580.0), (1010.0, 60.0, 250.0)),
                        (("A", "B", 300.0), ("A", "C", 250.0)),
                        (1201.0, -149.0, 401.0, 0.02, -0.01, 0.03, 0.01))  # fmt: skip
    return model, np.arange(N_POSES) % 3


def _free_points() -> tuple[MeasurementModel, Any]:
    """Two sockets without a known distance."""
    model = FixedPoints(("A", "B"), ((1200.0, -150.0, 400.0), (1100.0, 150.0, 420.0)))
    return model, np.arange(N_POSES) % 2


MODELS: dict[str, Callable[[], tuple[MeasurementModel, Any]]] = {
    "point": _point,
    "stations": _stations,
    "pulley": _pulley,
    "stations with pulleys": _pulley_stations,
    "position": _position,
    "segmented stations": _segmented_stations,
    "segmented tracker": _segmented_tracker,
    "pair": _pair,
    "planes": _planes,
    "fixed points with distances": _fixed_points,
    "fixed points": _free_points,
}


@pytest.fixture(params=list(MODELS))
def model_case(request: pytest.FixtureRequest) -> tuple[MeasurementModel, Any, np.ndarray]:
    model, index = MODELS[request.param]()
    return model, index, tool_points(_robot(), _q())


def test_model_is_a_measurement_model(model_case: Any) -> None:
    testing.model_is_a_measurement_model(*model_case)


def test_model_records_match_its_vector(model_case: Any) -> None:
    testing.model_records_match_its_vector(*model_case)


def test_model_predict_equals_its_jacobians_readings(model_case: Any) -> None:
    testing.model_predict_equals_its_jacobians_readings(*model_case)


def test_model_point_jacobian_matches_central_differences(model_case: Any) -> None:
    testing.model_point_jacobian_matches_central_differences(*model_case)


def test_model_own_jacobian_matches_central_differences(model_case: Any) -> None:
    testing.model_own_jacobian_matches_central_differences(*model_case)


def test_predict_many_equals_a_loop_of_predict(model_case: Any) -> None:
    model, _, _ = model_case
    if isinstance(model, PairDistance):
        pytest.skip("pair readings are batched by PairProblem (checked below)")
    testing.predict_many_equals_a_loop_of_predict(*model_case)


# --- problems ----------------------------------------------------------------------------------
def _readings_problem(model: Any, station: Any, blocks: tuple[JointBlock, ...] = ()) -> Problem:
    robot, q = _robot(), _q()
    measured = model.predict(tool_points(robot, q), station) + 0.3
    return Problem(robot, model, q, measured, (), station, blocks=blocks)


def _contact_problem(model: Any, label: Any) -> ContactProblem:
    robot, q = _robot(), _q()
    measured = model.predict(tool_points(robot, q), label) + 0.3
    return ContactProblem(robot, model, q, label, (), measured)


def _with_joint_block() -> Problem:
    """Draw-wire readings with a joint block (a transmission error on every joint)."""
    return _readings_problem(*_point(), blocks=(JointScale(np.linspace(-2e-3, 3e-3, 6)),))


def _loaded_joint_block() -> Problem:
    """A joint block whose effect depends on per-pose data (a gain per pose)."""
    robot, q = _robot(), _q()
    model, _ = _point()
    gain = np.linspace(0.5, 2.0, N_POSES)
    measured = model.predict(tool_points(robot, q)) + 0.3
    block = (JointScale(np.linspace(-2e-3, 3e-3, 6)),)
    return Problem(robot, model, q, measured, (), blocks=block, pose_data={"gain": gain})


def _poses_with_joint_block() -> PoseProblem:
    p = _pose_problem()
    block = (JointScale(np.linspace(1e-3, -2e-3, 6)),)
    return PoseProblem(p.robot, p.inst, p.q, p.positions, p.rotations, 0.01, 1e-4, (),
                       blocks=block)  # fmt: skip


def _compliance_with_payloads() -> Problem:
    """Joint compliance under a payload that changes from pose to pose (pose data), no link
    masses: the ER20-C10's lumped model."""
    robot, q = _robot(), _q()
    model, _ = _point()
    data = {
        "payload_kg": np.linspace(0.0, 20.0, N_POSES),
        "payload_com_mm": np.column_stack(
            [np.linspace(-30, 40, N_POSES), np.full(N_POSES, 15.0), np.full(N_POSES, 100.0)]
        ),
    }
    block = Compliance(np.linspace(1e-6, 4e-6, 6), robot)
    measured = model.predict(tool_points(robot, q)) + 0.3
    return Problem(robot, model, q, measured, (), blocks=(block,), pose_data=data)


def _compliance_ur5_masses() -> PoseProblem:
    """Joint compliance of the UR5 under its own published link masses, seen by 6D poses."""
    ur5 = load_robot("ur5")
    robot = replace(perturbed(ur5, np.random.default_rng(3), beta=True), masses=ur5.masses)
    q = random_q(robot, np.random.default_rng(4), N_POSES)
    p = _pose_problem()
    block = (Compliance(np.linspace(2e-5, -1e-5, 6), robot),)
    positions = tool_points(robot, q) + 0.2
    rotations = forward(robot, q)[:, :3, :3]
    return PoseProblem(robot, p.inst, q, positions, rotations, 0.01, 1e-4, (), blocks=block)


def _row_order_block(block: Any, time_s: Any = None) -> Problem:
    """Draw-wire readings with a block whose pose data come from the rows' order."""
    robot, q = _robot(), _q()
    model, _ = _point()
    data = type(block).row_data(q, time_s)
    if hasattr(block, "for_pose_data"):
        block = block.for_pose_data(data).with_vector(block.to_vector())
    measured = model.predict(tool_points(robot, q)) + 0.3
    return Problem(robot, model, q, measured, (), blocks=(block,), pose_data=data)


def _poses_with(block: Any) -> PoseProblem:
    p = _pose_problem()
    return PoseProblem(p.robot, p.inst, p.q, p.positions, p.rotations, 0.01, 1e-4, (),
                       blocks=(block,))  # fmt: skip


def _warming(kind: str) -> Any:
    """Thermal expansion (a length block) with a temperature per pose, 18 to 31 deg C, on a
    robot placed away from the origin (the base translation is no link): draw-wire stations,
    tracker positions, 6D poses, ballbar pairs, and with a joint block beside it."""
    robot, q = _robot(), _q()
    robot = replace(robot, base=np.array([120.0, -80.0, 35.0, 0.02, -0.01, 0.3]),
                    tool=np.array([15.0, -10.0, 180.0]))  # fmt: skip
    data = {"temperature_c": np.linspace(18.0, 31.0, N_POSES)}
    block = Thermal(4e-4, 21.5)  # large, so that a term dropped or unscaled shows
    p = tool_points(robot, q)
    if kind == "pairs":
        model, ij = _pair()
        return PairProblem(robot, model, q, ij, model.predict(p, ij) - 0.1, (), blocks=(block,),
                           pose_data=data)  # fmt: skip
    if kind == "poses":
        pp = _pose_problem()
        return PoseProblem(robot, pp.inst, q, pp.positions, pp.rotations, 0.01, 1e-4, (),
                           blocks=(block,), pose_data=data)  # fmt: skip
    model, station = {"stations": _stations, "position": _position}.get(kind, _point)()
    blocks: tuple[Any, ...] = (block,)
    if kind == "with a joint block":
        blocks = (JointScale(np.linspace(-2e-3, 3e-3, 6)), block)
    measured = model.predict(p, station) + 0.3
    return Problem(robot, model, q, measured, (), station, blocks=blocks, pose_data=data)


_SHIPPED_BLOCKS: dict[str, Callable[[], Any]] = {
    "latency, samples": lambda: _row_order_block(Latency(0.05)),
    "latency, seconds": lambda: _row_order_block(
        Latency(0.04), 0.8 * np.arange(N_POSES) + 0.1 * np.sin(np.arange(N_POSES))
    ),
    "harmonics, K=2": lambda: _readings_problem(
        *_point(), blocks=(Harmonics(np.linspace(-1e-3, 2e-3, 24), 2),)
    ),
    "harmonics, K=3, 6D poses": lambda: _poses_with(Harmonics(np.linspace(1e-3, -1e-3, 36), 3)),
    "backlash, directions per pose": lambda: _row_order_block(Backlash(np.linspace(1e-3, 3e-3, 6))),
    **{
        f"thermal, {kind}": (lambda kind=kind: _warming(kind))
        for kind in ("point", "stations", "position", "poses", "pairs", "with a joint block")
    },
}


def _pairs_with_joint_block() -> CombinedProblem:
    """A joint block shared by two instruments."""
    block = (JointScale(np.linspace(1e-3, -1e-3, 6)),)
    robot, q = _robot(), _q()
    model, ij = _pair()
    pairs = PairProblem(robot, model, q, ij, model.predict(tool_points(robot, q), ij), (),
                        blocks=block)  # fmt: skip
    return CombinedProblem((_readings_problem(*_point(), blocks=block), pairs), (0.01, 0.01), ())


def _pose_problem() -> PoseProblem:
    robot, q = _robot(), _q()
    inst = np.array([100.0, -50.0, 20.0, 0.1, -0.2, 0.3, 0.01, -0.02, 0.3])
    R_inst = rpy_matrix(*inst[3:6])
    positions = tool_points(robot, q) @ R_inst.T + inst[:3] + 0.2
    rng = np.random.default_rng(6)
    from scipy.spatial.transform import Rotation

    turn = Rotation.from_rotvec(rng.normal(0, 0.02, (N_POSES, 3))).as_matrix()
    rotations = turn @ R_inst @ forward(robot, q)[:, :3, :3] @ rpy_matrix(*inst[6:9])
    return PoseProblem(robot, inst, q, positions, rotations, 0.01, 1e-4, ())


def _pair_problem() -> PairProblem:
    robot, q = _robot(), _q()
    model, ij = _pair()
    measured = model.predict(tool_points(robot, q), ij) - 0.1
    return PairProblem(robot, model, q, ij, measured, ())


def _combined() -> CombinedProblem:
    point = _readings_problem(*_point())
    pairs = _pair_problem()
    poses = _pose_problem()
    return CombinedProblem((point, pairs, poses), (0.02, 0.01, None), ())


def _combined_piece(k: int) -> CombinedPiece:
    """Part ``k``'s rows of :func:`_combined` as the streamed pass reduces them (a run of 5
    poses of the draw-wire part, the bar and the 6D part whole)."""
    whole = _combined()
    return next(p for p in chunks(whole, 5) if isinstance(p, CombinedPiece) and
                p.rows.instrument == whole.parts[k].instrument)  # fmt: skip


PROBLEMS: dict[str, Callable[[], Any]] = {
    "point": lambda: _readings_problem(*_point()),
    "stations": lambda: _readings_problem(*_stations()),
    "pulley": lambda: _readings_problem(*_pulley()),
    "stations with pulleys": lambda: _readings_problem(*_pulley_stations()),
    "position": lambda: _readings_problem(*_position()),
    "segmented stations": lambda: _readings_problem(*_segmented_stations()),
    "segmented tracker": lambda: _readings_problem(*_segmented_tracker()),
    "pairs": _pair_problem,
    "poses": _pose_problem,
    "combined": _combined,
    "combined, a run of one part": lambda: _combined_piece(0),
    "combined, the pairs part": lambda: _combined_piece(1),
    "joint block": _with_joint_block,
    "joint block, two instruments": _pairs_with_joint_block,
    "joint block with pose data": _loaded_joint_block,
    "joint block, 6D poses": _poses_with_joint_block,
    "compliance, payload per pose": _compliance_with_payloads,
    "compliance, UR5 link masses": _compliance_ur5_masses,
    **_SHIPPED_BLOCKS,
    "planes": lambda: _contact_problem(*_planes()),
    "fixed points with distances": lambda: _contact_problem(*_fixed_points()),
    "fixed points": lambda: _contact_problem(*_free_points()),
    "combined, draw-wire and planes": lambda: CombinedProblem(
        (_readings_problem(*_point()), _contact_problem(*_planes())), (0.02, 0.01), ()
    ),
}


@pytest.fixture(params=list(PROBLEMS))
def problem(request: pytest.FixtureRequest) -> Any:
    """A problem with every parameter free except those that have no effect at all."""
    p = PROBLEMS[request.param]()
    every = p.with_free(p.names)
    J = every.jacobian(np.zeros(every.n_free))
    seen = [n for n, col in zip(every.free, J.T, strict=True) if np.any(col)]
    return p.with_free(seen)


def _step(kind: str) -> float:
    return {"angle": 1e-7, "scale": 1e-7, "compliance": 1e-9, "per_length": 1e-9}.get(kind, 1e-4)


#: The spread of the random errors the Jacobian is checked at, by kind (internal units): a
#: compliance of 1e-6 rad/(N m) bends a joint by 1e-4 rad under 100 N m.
_SPREAD = {"length": 0.05, "compliance": 1e-6, "per_length": 1e-6}


def test_problem_is_a_calibration_problem(problem: Any) -> None:
    testing.problem_is_a_calibration_problem(problem)


def test_every_record_has_the_unit_of_its_kind_and_a_known_block(problem: Any) -> None:
    testing.every_record_has_the_unit_of_its_kind_and_a_known_block(problem)


def test_problem_jacobian_matches_central_differences(problem: Any) -> None:
    testing.problem_jacobian_matches_central_differences(problem)


def test_residuals_and_jacobian_agree_with_the_separate_calls(problem: Any) -> None:
    testing.residuals_and_jacobian_agree_with_the_separate_calls(problem)


def test_with_free_reordered_maps_the_same_errors(problem: Any) -> None:
    testing.with_free_reordered_maps_the_same_errors(problem)


def test_split_round_trip(problem: Any) -> None:
    testing.split_round_trip(problem)


def test_subset_keeps_stations_blocks_and_pose_data_aligned() -> None:
    model, station = _stations()
    robot, q = _robot(), _q()
    measured = model.predict(tool_points(robot, q), station) + 0.3
    gain = np.linspace(0.5, 2.0, N_POSES)
    block = (JointScale(np.linspace(-2e-3, 3e-3, 6)),)
    full = Problem(robot, model, q, measured, ("anchor[A].x", "qscale[2]"), station,
                   blocks=block, pose_data={"gain": gain})  # fmt: skip
    rows = np.array([7, 2, 9, 4])
    sub = full.subset(rows)
    delta = np.array([0.4, 1e-3])
    np.testing.assert_allclose(sub.residuals(delta), full.residuals(delta)[rows], atol=1e-12)
    np.testing.assert_array_equal(sub.station, station[rows])
    np.testing.assert_array_equal(sub.chain.pose_data["gain"], gain[rows])
    assert sub.free == full.free and sub.chain.blocks == full.chain.blocks
    # pose data that does not match the configurations is refused once a block needs it
    with pytest.raises(InputError, match=r"pose data \['gain'\] do not have one row"):
        full.predict(full.full(), q[:3], station[:3], {"gain": gain})
    elsewhere = full.predict(full.full(), q[rows], station[rows], {"gain": gain[rows]})
    np.testing.assert_allclose(elsewhere, full.predict(full.full())[rows], atol=1e-12)


def test_a_registered_joint_block_is_found_by_name() -> None:
    from robcal.problems.chain import joint_block

    block = joint_block("joint-scale", load_robot("ur5"))
    assert isinstance(block, JointBlock) and np.array_equal(block.to_vector(), np.zeros(6))


def test_batched_residuals_equal_a_loop_of_single_ones(problem: Any) -> None:
    testing.batched_residuals_equal_a_loop_of_single_ones(problem)


def test_noise_variance_follows_the_weighting(problem: Any) -> None:
    testing.noise_variance_follows_the_weighting(problem)


def test_the_published_checks_catch_a_wrong_jacobian() -> None:
    """robcal.testing fails a model whose point Jacobian is off (a user's model is checked by
    the same functions)."""

    class Wrong(PointDistance):
        def jacobians(self, points: Any, station: Any = None) -> Any:
            r, dp, do = super().jacobians(points, station)
            return r, 1.01 * dp, do

    model, index = Wrong((1500.0, 900.0, 300.0)), None
    with pytest.raises(AssertionError):
        testing.check_model(model, index, tool_points(_robot(), _q()))
    testing.check_model(PointDistance((1500.0, 900.0, 300.0)), None, tool_points(_robot(), _q()))
