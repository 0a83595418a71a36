"""The planner on the ER20-C10: what it plans, what it predicts, and whether the prediction is
honest against simulated calibrations with a known truth."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import InputError
from robcal.estimators.map import maximum_a_posteriori
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance, fit_anchor
from robcal.planning.candidates import Constraints, sample_pool
from robcal.planning.design import criterion_value, information
from robcal.planning.plan import (
    AnchorSearch,
    Plan,
    Rows,
    Setup,
    audit_campaign,
    make_setup,
    plan_campaign,
)
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import (
    SEED_ERRORS,
    SEED_JOINT_RANGES_DEG,
    SEED_SUBSET,
    simulate_stations,
)

#: A measured campaign: joints (rad), station indices, the anchor (mm).
Campaign = tuple[np.ndarray, np.ndarray, tuple[float, float, float]]

#: Small pools keep the module fast; the planner's behaviour does not depend on the pool size.
POOL = 2000


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot("er20_c10")


def seed_box() -> np.ndarray:
    return np.radians(np.array(SEED_JOINT_RANGES_DEG, dtype=np.float64))


def _plan(
    robot: Robot,
    n: int,
    seed: int,
    constraints: Constraints | None = None,
    setup: Setup | None = None,
    anchor_region: np.ndarray | None = None,
    n_candidates: int = POOL,
) -> Plan:
    """A plan in the seed's joint box (by default) without the curve."""
    return plan_campaign(
        robot,
        setup or make_setup(robot, "drawwire"),
        n,
        constraints or Constraints(joint_box=seed_box()),
        np.random.default_rng(seed),
        n_candidates=n_candidates,
        anchor_region=anchor_region,
        curve=None,
    )


@pytest.fixture(scope="module")
def plan25(robot: Robot) -> Plan:
    return _plan(robot, 25, 0)


@pytest.fixture(scope="module")
def plan30(robot: Robot) -> Plan:
    return _plan(robot, 30, 1)


# --- the plan ------------------------------------------------------------------------------


def test_plan_beats_random_inside_the_box_with_the_usual_subset(plan25: Plan) -> None:
    p = plan25
    assert p.q.shape == (25, 6) and p.design.chosen.size == 25
    assert p.planned.n_poses == 25 and p.random.n_poses == 25
    assert 0 < p.planned.validation_rms < p.random.validation_rms
    assert 0 < p.planned.position_rms < p.random.position_rms
    assert p.planned.criteria["D"] > p.random.criteria["D"]
    assert p.planned.criteria["D"] == pytest.approx(p.design.value, rel=1e-9)
    box = seed_box()
    assert np.all(p.q >= box[:, 0]) and np.all(p.q <= box[:, 1])
    assert p.free == SEED_SUBSET
    assert len(p.eliminated) == 27 + 3 - 19 - 3  # 27 robot candidates and the anchor, 19 kept
    np.testing.assert_allclose(p.points, tool_points(p.robot, p.q), atol=1e-9)
    assert np.all(p.station == 0) and p.setup.labels == ("A",)
    assert len({tuple(row) for row in p.q}) == 25  # no pose twice
    assert p.sentence is None and p.warnings == []


def test_prediction_is_honest_against_simulated_calibrations(robot: Robot, plan30: Plan) -> None:
    """The planned design's predicted validation RMS against MAP fits (robcal calibrate's
    default) of simulated readings of the true robot, validated against the true distances."""
    p = plan30
    sigma = p.setup.sigma
    assert p.setup.anchors is not None
    anchor = p.setup.anchors[0]
    true_robot = robot.with_errors(SEED_ERRORS)
    sensor = PointDistance((float(anchor[0]), float(anchor[1]), float(anchor[2])), sigma=sigma)
    rng = np.random.default_rng(123)
    box = seed_box()
    q_val = rng.uniform(box[:, 0], box[:, 1], (500, robot.n_joints))
    truth = sensor.predict(tool_points(true_robot, q_val))
    squares = []
    for _ in range(8):
        measured = sensor.predict(tool_points(true_robot, p.q)) + rng.normal(0, sigma, 30)
        a0 = fit_anchor(tool_points(robot, p.q), measured)
        start = PointDistance((float(a0[0]), float(a0[1]), float(a0[2])), sigma=sigma)
        problem = Problem(robot, start, p.q, measured, p.free)
        est, _ = maximum_a_posteriori(problem, None, rng)
        robot_hat, model_hat = problem.split(est.full)
        fitted = model_hat.predict(tool_points(robot_hat, q_val))
        squares.append(np.mean((fitted - truth) ** 2))
    simulated = float(np.sqrt(np.mean(squares)))
    before = float(np.sqrt(np.mean((sensor.predict(tool_points(robot, q_val)) - truth) ** 2)))
    assert simulated < 0.05 * before  # the fits worked: the comparison below is meaningful
    assert simulated == pytest.approx(p.planned.validation_rms, rel=0.3)


def test_cable_range_is_respected_by_every_planned_pose(robot: Robot) -> None:
    cable = (1300.0, 2100.0)
    cons = Constraints(joint_box=seed_box(), cable=cable)
    p = _plan(robot, 25, 2, cons)
    assert p.setup.anchors is not None
    length = np.linalg.norm(p.points - p.setup.anchors[p.station], axis=1)
    assert np.all((length >= cable[0]) & (length <= cable[1]))
    # the range bites: many candidates of the pool are out of reach
    pool_length = np.linalg.norm(p.pool.points - p.setup.anchors[0], axis=1)
    out = np.mean((pool_length < cable[0]) | (pool_length > cable[1]))
    assert 0.2 < out < 0.9
    assert p.n_units == int(np.sum((pool_length >= cable[0]) & (pool_length <= cable[1])))


def test_several_stations_are_all_used(robot: Robot) -> None:
    setup = make_setup(robot, "drawwire", stations=2)
    assert setup.labels == ("A", "B") and setup.anchors is not None
    assert setup.anchors.shape == (2, 3)
    p = _plan(robot, 30, 3, setup=setup)
    counts = np.bincount(p.station, minlength=2)
    assert counts.size == 2 and counts.min() >= 3
    assert {"anchor[A].x", "anchor[B].z"} <= set(p.free)
    assert p.planned.validation_rms < p.random.validation_rms


def test_constrained_wrist_is_named_before_measuring(robot: Robot, plan30: Plan) -> None:
    box = seed_box()
    box[3] = np.radians([-4.0, 4.0])
    box[4] = np.radians([46.0, 54.0])  # a bent wrist, off the singularity
    p = _plan(robot, 30, 4, Constraints(joint_box=box))
    assert p.sentence is not None
    assert "joints 4 and 5 move only" in p.sentence
    lost = [f.name for f in p.planned.found if f.status == "not_determined"]
    assert lost and all(name in p.sentence for name in lost)
    assert "cannot" in p.sentence
    # the full box: no such sentence, and none of those parameters is lost
    full = plan30
    assert full.sentence is None or not any(name in full.sentence for name in lost)
    assert not [f.name for f in full.planned.found if f.status == "not_determined"]


@pytest.mark.slow
def test_anchor_search_inside_a_region(robot: Robot) -> None:
    region = np.array([[1000.0, 2000.0], [0.0, 1500.0], [-200.0, 800.0]])
    p = _plan(robot, 20, 5, anchor_region=region, n_candidates=1500)
    s = p.anchor_search
    assert s is not None and p.setup.anchors is not None
    a = p.setup.anchors[0]
    assert np.all(a >= region[:, 0]) and np.all(a <= region[:, 1])
    np.testing.assert_allclose(s.centre, region.mean(axis=1))
    assert s.evaluated >= 27  # the 3 x 3 x 3 grid at least
    assert s.chosen_value == pytest.approx(p.design.value)
    assert s.chosen_value >= s.centre_value
    assert not np.allclose(a, s.centre)  # the search moved (so the comparison is not trivial)


@pytest.mark.slow
def test_anchor_search_with_several_stations(robot: Robot) -> None:
    region = np.array([[1000.0, 2000.0], [0.0, 1500.0], [-200.0, 800.0]])
    setup = make_setup(robot, "drawwire", stations=2)
    p = _plan(robot, 20, 5, setup=setup, anchor_region=region, n_candidates=1500)
    assert p.setup.anchors is not None and p.anchor_search is not None
    assert np.all(p.setup.anchors >= region[:, 0]) and np.all(p.setup.anchors <= region[:, 1])
    assert set(np.unique(p.station)) == {0, 1}


def test_anchor_search_better_means_better() -> None:
    p = make_setup(load_robot("er20_c10"), "drawwire")
    assert p.anchors is not None
    dummy = AnchorSearch(np.zeros((3, 2)), np.zeros(3), p.anchors, 210.0, 200.0, None, 1)  # type: ignore[arg-type]
    assert not dummy.better  # D is maximised: 200 is worse than 210 at the centre


# --- the audit -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def narrow_campaign(robot: Robot) -> Campaign:
    sim = simulate_stations(robot, SEED_ERRORS, 15, np.random.default_rng(6),
                            joint_ranges=0.2 * seed_box())  # fmt: skip
    return sim.q, sim.station, sim.sensors[0].anchor


@pytest.fixture(scope="module")
def audited(robot: Robot, narrow_campaign: Campaign) -> Plan:
    q, station, anchor = narrow_campaign
    setup = make_setup(robot, "drawwire", anchors=[anchor])
    return audit_campaign(robot, setup, q, station, Constraints(joint_box=seed_box()),
                          np.random.default_rng(7), n_extra=10, n_candidates=1500)  # fmt: skip


def test_audit_extra_poses_raise_the_criterion_and_beat_random_extras(
    audited: Plan,
    narrow_campaign: Campaign,
) -> None:
    a = audited
    assert a.audit is not None
    assert a.audit["n_measured"] == 15 and a.q.shape == (10, 6)
    assert a.design.value > a.audit["measured_value"]
    assert a.planned.n_poses == 25 and a.random.n_poses == 25  # measured and extra
    assert a.audit["measured"].n_poses == 15
    assert a.planned.validation_rms < a.random.validation_rms
    assert a.planned.validation_rms < a.audit["measured"].validation_rms
    # the measured value is the criterion of the measured poses alone
    q, station, _ = narrow_campaign
    rows = Rows(a.robot, a.setup, a.free)
    M = information(rows.blocks(q, station), rows.prior)
    assert a.audit["measured_value"] == pytest.approx(criterion_value("D", M), rel=1e-9)
    # the extras are new poses from the pool, inside the box
    box = seed_box()
    assert np.all(a.q >= box[:, 0]) and np.all(a.q <= box[:, 1])


def test_stated_tolerances_scale_the_planners_rows(audited: Plan) -> None:
    """The planner's rows are built with ``--tolerance`` applied: a tighter tolerance scales
    its column by it; ``free`` removes the tolerance."""
    a = audited
    name = next(n for n in a.free if n.startswith("a["))
    plain = Rows(a.robot, a.setup, a.free)
    tight = Rows(a.robot, a.setup, a.free, tolerance=f"{name}=0.01")
    k = a.free.index(name)
    tol = {r.name: r.tolerance for r in plain.records}[name]
    assert tight.scale[k] == pytest.approx(0.01) and plain.scale[k] == pytest.approx(tol)
    freed = Rows(a.robot, a.setup, a.free, tolerance=f"{name}=free")
    assert {r.name: r.tolerance for r in freed.records}[name] is None


def test_audit_identifies_what_the_completed_campaign_identifies(audited: Plan) -> None:
    assert audited.free == SEED_SUBSET


# --- other instruments, errors -------------------------------------------------------------


def test_tracker_plans_and_predicts(robot: Robot) -> None:
    setup = make_setup(robot, "tracker")
    assert setup.anchors is None and setup.sigma == pytest.approx(0.02)
    p = _plan(robot, 20, 8, setup=setup, n_candidates=1500)
    assert p.q.shape == (20, 6) and np.all(p.station == 0)
    assert p.design.info.shape == (len(p.free), len(p.free))
    assert not any(name.startswith("anchor") for name in p.free)
    assert len(p.free) > len(SEED_SUBSET) - 3  # positions see more than distances
    assert 0 < p.planned.validation_rms < p.random.validation_rms
    assert np.isfinite(p.planned.position_rms)


def test_plan_errors(robot: Robot) -> None:
    cons = Constraints(joint_box=seed_box())
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="--instrument must be one of drawwire, tracker"):
        make_setup(robot, "laser")
    with pytest.raises(InputError, match="--stations must be at least 1"):
        make_setup(robot, "drawwire", stations=0)
    with pytest.raises(InputError, match="--sigma must be positive"):
        make_setup(robot, "drawwire", sigma=0.0)
    setup = make_setup(robot, "drawwire")
    pool = sample_pool(robot, cons, 300, rng)
    for n in (0, -3):
        with pytest.raises(InputError, match="--poses must be at least 1"):
            plan_campaign(robot, setup, n, cons, rng, pool=pool, curve=None)
    with pytest.raises(InputError, match="--criterion must be one of"):
        plan_campaign(robot, setup, 5, cons, rng, criterion="A", pool=pool, curve=None)
    with pytest.raises(InputError, match="only 300 candidate poses are measurable"):
        plan_campaign(robot, setup, 301, cons, rng, pool=pool, curve=None)
    region = np.array([[1000.0, 2000.0], [0.0, 1500.0], [-200.0, 800.0]])
    with pytest.raises(InputError, match="--anchor-region applies to --instrument drawwire"):
        plan_campaign(robot, make_setup(robot, "tracker"), 5, cons, rng, pool=pool,
                      anchor_region=region, curve=None)  # fmt: skip
    with pytest.raises(InputError, match="each min below its max"):
        plan_campaign(robot, setup, 5, cons, rng, pool=pool, anchor_region=region[:, ::-1],
                      curve=None)  # fmt: skip
