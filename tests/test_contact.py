"""Contact calibrations: planes touched by a probe, a ball seated in sockets.

Simulated ER20-C10 with the paper's Table 2 errors (a few seeds here; 20 in
``benchmarks/bench_contact.py``), the bad inputs each with its sentence, the identifiability
words, and two placements of the MUKCa Panda data (``tests/data/mukca_panda_2``, MIT).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.contact_simulation import default_planes, simulate_planes, simulate_sockets
from robcal.contact_study import (
    calibrate_contact,
    contact_candidates,
    run_contact_study,
    socket_spread,
)
from robcal.errors import InputError
from robcal.identifiability import analyze
from robcal.io import load_robot, robot_from_urdf
from robcal.kinematics import tool_points
from robcal.measurements import FixedPoints, Planes, fit_planes
from robcal.problems import ContactProblem, fixed_point_problem, plane_problem
from robcal.problems.contact import describe_planes, scale_held
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS

PANDA = Path(__file__).parent / "data" / "mukca_panda_2"


@pytest.fixture(scope="module")
def er20() -> Robot:
    return load_robot("er20_c10")


@pytest.mark.parametrize("kind", ["planes", "sockets"])
@pytest.mark.parametrize("seed", [0, 1])
def test_simulated_contact_calibration_reaches_the_noise_floor(er20: Robot, kind: str,
                                                               seed: int) -> None:  # fmt: skip
    """150 contacts identify, 150 validate, +-0.02 mm uniform noise (std 0.0115 mm)."""
    res = run_contact_study(er20, kind, seed)
    assert res.before_rms > 0.2  # the nominal robot misses by the Table 2 errors
    assert res.validation_rms <= 0.016
    assert np.all(np.abs(res.z) <= 3.0), res.names[int(np.argmax(np.abs(res.z)))]
    if kind == "planes":  # nothing fixes the size: one link is held at its drawing
        assert res.held is not None and res.held[0] == "a[2]"
    else:  # the known distance does
        assert res.held is None and "a[2]" in res.names


def test_planes_never_see_the_base_and_the_radius_is_an_offset(er20: Robot) -> None:
    data = simulate_planes(er20, SEED_ERRORS, 60, np.random.default_rng(3))
    problem = plane_problem(er20, data.q, data.labels, (), radius=3.0)
    report = analyze(problem, [*contact_candidates(problem), "tip.radius"])
    reasons = {e.name: e.reason for e in report.eliminated}
    assert "relative to the touch probe on planes" in reasons["d[1]"]
    assert "the base is never seen" in reasons["d[1]"]
    assert "a larger ball moves every touch away from its plane alike" in reasons["tip.radius"]
    held = scale_held(problem, contact_candidates(problem))
    assert held is not None and "one plane cannot even fix the scale" in held[1]


def test_one_socket_cannot_fix_the_scale(er20: Robot) -> None:
    data = simulate_sockets(er20, SEED_ERRORS, 40, np.random.default_rng(4))
    problem = fixed_point_problem(er20, data.q, data.labels, ())
    held = scale_held(problem, contact_candidates(problem))
    assert held is not None and "cannot fix the scale" in held[1]
    tied = fixed_point_problem(er20, data.q, data.labels, (), distances={("A", "B"): 300.0})
    assert scale_held(tied, contact_candidates(tied)) is None
    assert tied.names[-2:] == ("point[B].tilt_u", "point[B].tilt_v")


def test_a_fit_keeps_the_known_distance(er20: Robot) -> None:
    data = simulate_sockets(er20, SEED_ERRORS, 60, np.random.default_rng(5))
    fit = calibrate_contact(
        fixed_point_problem(er20, data.q, data.labels, (), distances={("A", "B"): 300.0})
    )
    _, points = fit.problem.split(fit.problem.full(fit.delta))
    assert isinstance(points, FixedPoints)
    ((a, b, stated, fitted),) = points.known_distances()
    assert (a, b, stated) == ("A", "B", 300.0) and fitted == pytest.approx(300.0, abs=1e-9)
    truth = np.asarray(data.truth.start)
    assert np.abs(points.positions()[0] - truth).max() > 0.05  # the frame is not the truth's
    assert fit.rms < 0.02


# --- bad input: one sentence each, naming what to measure instead ------------------------------
def test_too_few_touches_or_poses_for_a_label(er20: Robot) -> None:
    data = simulate_planes(er20, SEED_ERRORS, 30, np.random.default_rng(6))
    labels = [*data.labels[:-1], "extra"]
    labels[-4] = "extra"
    with pytest.raises(InputError, match=r"plane 'extra' has 2 touches.*at least 3 times"):
        plane_problem(er20, data.q, labels, ())
    sockets = simulate_sockets(er20, SEED_ERRORS, 20, np.random.default_rng(6))
    few = [*sockets.labels[:-1], "C"]
    with pytest.raises(InputError, match=r"socket 'C' has 1 poses.*at least 3 times"):
        fixed_point_problem(er20, sockets.q, few, ())


def test_what_the_planes_orientations_fix(er20: Robot) -> None:
    three, _ = default_planes(er20)
    assert describe_planes(three).startswith("3 planes of three independent orientations")
    two = Planes(("table", "wall"), three.points[:2], three.normals[:2])
    sentence = describe_planes(two)
    assert "only across the line they meet along ([0.0, 1.0, 0.0])" in sentence
    one = Planes(("table",), three.points[:1], three.normals[:1])
    assert "cannot fix the scale of the links parallel to it" in describe_planes(one)


def test_parallel_planes_are_refused(er20: Robot) -> None:
    truth, half = default_planes(er20)
    two = Planes(("low", "high"), ((1000.0, 300.0, 1100.0), (1000.0, 300.0, 1400.0)),
                 ((0.0, 0.0, 1.0), (0.0, 0.02, 1.0)))  # fmt: skip
    data = simulate_planes(er20, SEED_ERRORS, 30, np.random.default_rng(7), two, half[:2])
    with pytest.raises(InputError, match=r"all 2 planes are parallel.*three planes of different"):
        plane_problem(er20, data.q, data.labels, ())
    assert len(truth.labels) == 3


def test_a_socket_whose_tool_barely_turns_is_refused(er20: Robot) -> None:
    data = simulate_sockets(er20, SEED_ERRORS, 10, np.random.default_rng(8))
    q = np.repeat(data.q[:2], 5, axis=0) + np.random.default_rng(8).normal(0, 1e-3, (10, 6))
    labels = ["A"] * 5 + ["B"] * 5
    with pytest.raises(InputError, match=r"socket 'A' turn the tool by at most .* pivot the ball"):
        fixed_point_problem(er20, q, labels, ())


def test_identifying_the_probe_radius_is_refused(er20: Robot) -> None:
    data = simulate_planes(er20, SEED_ERRORS, 30, np.random.default_rng(9))
    with pytest.raises(InputError, match=r"radius cannot be told from the plane offsets.*state"):
        plane_problem(er20, data.q, data.labels, ("tip.radius",), radius=3.0)


def test_known_distances_must_form_a_forest() -> None:
    start = ((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (0.0, 100.0, 0.0))
    with pytest.raises(InputError, match=r"close a loop"):
        FixedPoints(("A", "B", "C"), start, (("A", "B", 100.0), ("B", "C", 141.0),
                                            ("C", "A", 100.0)))  # fmt: skip
    with pytest.raises(InputError, match=r"two known distances"):
        FixedPoints(("A", "B", "C"), start, (("A", "B", 100.0), ("C", "B", 141.0)))
    with pytest.raises(InputError, match=r"among"):
        FixedPoints(("A", "B"), start[:2], (("A", "Z", 100.0),))


def test_fit_planes_recovers_planes_from_exact_touches() -> None:
    rng = np.random.default_rng(10)
    n = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    u = np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    centres = np.array([500.0, 200.0, 300.0]) + rng.uniform(-200, 200, (20, 1)) * u + 4.0 * n
    centres += rng.uniform(-200, 200, (20, 1)) * np.cross(n, u)
    planes = fit_planes(centres, np.zeros(20, dtype=np.intp), ["p"], radius=4.0,
                        towards=[500.0, 200.0, 1000.0])  # fmt: skip
    np.testing.assert_allclose(planes.unit_normals()[0], n, atol=1e-12)
    np.testing.assert_allclose(planes.predict(centres, np.zeros(20, dtype=np.intp)), 0, atol=1e-9)


# --- the MUKCa Panda (two placements of nine) ------------------------------------------------
def _placement(name: str) -> tuple[np.ndarray, list[str]]:
    df = pd.read_csv(PANDA / f"panda_2_{name}.csv")
    return df[[f"j{i}" for i in range(1, 8)]].to_numpy(), df["point"].astype(str).tolist()


def test_panda_sockets_match_the_upstream_calibration() -> None:
    """Calibrated on ``front_center`` (50 mm between the sockets), validated on ``front_left``
    with the sockets re-identified: the MUKCa tool's own URDF gives 0.166 and 0.371 mm."""
    nominal = robot_from_urdf(PANDA / "panda.urdf")
    upstream = robot_from_urdf(PANDA / "panda_mukca_calibrated.urdf")
    q, labels = _placement("front_center")
    problem = fixed_point_problem(nominal, q, labels, (), distances={("A", "B"): 50.0}, sigma=0.1)
    fit = calibrate_contact(problem)
    qv, lv = _placement("front_left")
    assert socket_spread(nominal, q, labels) == pytest.approx(8.28, abs=0.01)
    assert socket_spread(upstream, q, labels) == pytest.approx(0.166, abs=0.001)
    assert socket_spread(fit.robot, q, labels) <= 1.05 * socket_spread(upstream, q, labels)
    assert socket_spread(fit.robot, qv, lv) <= 1.05 * socket_spread(upstream, qv, lv)
    assert socket_spread(nominal, qv, lv) > 7.0
    eliminated = {e.name: e.reason for e in fit.report.eliminated}
    assert "the base is never seen" in eliminated["d[1]"]
    assert "swings the tool point about axis 7" in eliminated["theta[7]"]


def test_contact_problem_checks_its_labels(er20: Robot) -> None:
    model = FixedPoints(("A",), ((900.0, 100.0, 1400.0),))
    q = np.zeros((3, 6))
    with pytest.raises(InputError, match=r"one label index in 0..0 per pose"):
        ContactProblem(er20, model, q, [0, 1, 0], ())
    with pytest.raises(InputError, match=r"3 poses but 4 readings"):
        ContactProblem(er20, model, q, [0, 0, 0], (), np.zeros(4))
    assert tool_points(er20, q).shape == (3, 3)


def test_draw_wire_and_planes_in_one_problem(er20: Robot) -> None:
    """A mixed campaign through the Python API: the draw-wire part fixes the scale the planes
    cannot, so no length is held; both parts validate at their noise floor."""
    from robcal.estimators import levenberg_marquardt
    from robcal.measurements import PointDistance, fit_anchor
    from robcal.problems import CombinedProblem, Problem
    from robcal.robot import mdh_names
    from robcal.simulation import simulate_stations

    wire = simulate_stations(er20, SEED_ERRORS, 120, np.random.default_rng(11))
    touches = simulate_planes(er20, SEED_ERRORS, 120, np.random.default_rng(12))
    start = PointDistance(tuple(fit_anchor(tool_points(er20, wire.q[:60]), wire.measured[:60])))
    planes = plane_problem(er20, touches.q, touches.labels, ())
    parts = (Problem(er20, start, wire.q[:60], wire.measured[:60], ()), planes.subset(range(60)))
    both = CombinedProblem(parts, (0.0115, 0.0115), ())
    own = [n for n in both.names if n.startswith(("anchor.", "plane["))]  # no sensor terms
    report = analyze(both, [*mdh_names(6), "tool.x", "tool.y", "tool.z", *own])
    assert "a[2]" in report.chosen  # the wire's readings fix the size
    fit = both.with_free(report.chosen)
    est = levenberg_marquardt(fit)
    full_wire, full_planes = fit.split(est.full)[1]
    wire_rows = parts[0].predict(full_wire, wire.q[60:]) - wire.measured[60:]
    plane_rows = planes.with_free(()).predict(full_planes)[60:]
    assert np.sqrt(np.mean(wire_rows**2)) <= 0.016
    assert np.sqrt(np.mean(plane_rows**2)) <= 0.016
