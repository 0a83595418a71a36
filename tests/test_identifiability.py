from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import IdentifiabilityError
from robcal.identifiability import analyze, preference_order, scaled
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import DEFAULT_ANCHOR, SEED_JOINT_RANGES_DEG, SEED_SUBSET
from robcal.study import candidate_parameters


def _problem(robot: Robot, rng: np.random.Generator, anchor=DEFAULT_ANCHOR, n=50) -> Problem:  # type: ignore[no-untyped-def]
    ranges = np.radians(np.array(SEED_JOINT_RANGES_DEG))
    q = rng.uniform(ranges[:, 0], ranges[:, 1], (n, 6))
    m = PointDistance(anchor)
    return Problem(
        robot, m, q, m.predict(tool_points(robot, q)), tuple(candidate_parameters(robot))
    )


def test_er20_rank_is_19_like_the_seed(er20: Robot, rng: np.random.Generator) -> None:
    report = analyze(_problem(er20, rng))
    assert len(report.candidates) == 27
    assert report.rank == 19
    s = report.singular_values / report.singular_values[0]
    assert s[18] > 1e-4 and s[19] < 1e-12  # a clean gap either side of the tolerance
    assert np.isfinite(report.condition_number) and report.condition_number < 1e3


def test_ordered_choice_reproduces_seed_eq28(er20: Robot, rng: np.random.Generator) -> None:
    report = analyze(_problem(er20, rng))
    assert set(report.chosen) == set(SEED_SUBSET)
    eliminated = {e.name: e for e in report.eliminated}
    assert set(eliminated) == {"alpha[0]", "a[0]", "theta[1]", "d[1]", "a[5]", "theta[6]",
                               "d[3]", "d[5]"}  # fmt: skip
    assert "axes 2 and 3 are parallel" in eliminated["d[3]"].reason
    assert eliminated["d[3]"].partners[0][0] == "d[2]"
    assert "tool point lies on axis 6" in eliminated["theta[6]"].reason
    assert eliminated["a[5]"].partners[0][0] == "theta[5]"
    assert eliminated["d[5]"].partners[0][0] == "alpha[5]"
    for name in ("alpha[0]", "a[0]", "theta[1]", "d[1]"):
        assert "whole robot" in eliminated[name].reason
        assert all(p.startswith("anchor.") for p, _ in eliminated[name].partners)


def test_choice_is_deterministic_and_qr_agrees_on_rank(er20: Robot) -> None:
    a = analyze(_problem(er20, np.random.default_rng(3)), method="qr")
    b = analyze(_problem(er20, np.random.default_rng(3)), method="qr")
    assert a.chosen == b.chosen and a.rank == b.rank == 19
    # The QR subset must itself be full rank: checking it as a user subset passes.
    assert analyze(_problem(er20, np.random.default_rng(3)), subset=a.chosen).rank == 19


def test_user_subset_is_checked(er20: Robot, rng: np.random.Generator) -> None:
    problem = _problem(er20, rng)
    ok = analyze(problem, subset=SEED_SUBSET)
    assert ok.chosen == tuple(sorted(SEED_SUBSET, key=problem.names.index))
    bad = [*SEED_SUBSET, "d[3]"]  # d[3] duplicates d[2]
    with pytest.raises(IdentifiabilityError, match=r"d\[2\].*d\[3\]|d\[3\].*d\[2\]"):
        analyze(problem, subset=bad)


def test_anchor_on_axis_one_loses_directions(er20: Robot, rng: np.random.Generator) -> None:
    """An anchor at the base origin lies on axis 1: two more directions become invisible."""
    problem = _problem(er20, rng, anchor=(0.0, 0.0, 0.0))
    assert analyze(problem).rank == 17
    with pytest.raises(IdentifiabilityError, match="has rank 17"):
        analyze(problem, subset=SEED_SUBSET)


def test_round_off_columns_count_as_no_effect(er20: Robot, rng: np.random.Generator) -> None:
    """An anchor on the x0 axis makes alpha[0] invisible; its round-off column must not count."""
    problem = _problem(er20, rng, anchor=(1500.0, 0.0, 0.0))
    report = analyze(problem)
    assert report.rank == 19
    alpha0 = next(e for e in report.eliminated if e.name == "alpha[0]")
    assert alpha0.partners == () and "no effect" in alpha0.reason
    Js, norms = scaled(problem.jacobian(np.zeros(problem.n_free)), problem.free_units, 1000.0)
    assert norms[0] == 0.0 and not Js[:, 0].any()


def test_preference_order(er20: Robot) -> None:
    problem = Problem(er20, PointDistance((1.0, 2.0, 3.0)), np.zeros((1, 6)), [1.0], ())
    names = ["d[1]", "a[0]", "theta[1]", "alpha[0]", "anchor.x", "tool.z"]
    records = [problem.space.record(n) for n in names]
    # The tool point before the links: it has no drawing to be held to.
    assert [names[i] for i in preference_order(records)] == [
        "anchor.x",
        "tool.z",
        "alpha[0]",
        "theta[1]",
        "a[0]",
        "d[1]",
    ]


def test_other_robots(builtin: Robot, rng: np.random.Generator) -> None:
    q = random_q(builtin, rng, 60)
    m = PointDistance((1500.0, 900.0, 300.0))
    p = Problem(
        builtin, m, q, m.predict(tool_points(builtin, q)), tuple(candidate_parameters(builtin))
    )
    report = analyze(p)
    # Whatever the robot, the chosen subset is itself of full rank and well conditioned, and the
    # pivoted QR finds the same rank (the rank of each robot is pinned in
    # test_identifiability_ranks.py against an independent finite-difference rank).
    assert analyze(p, subset=report.chosen).rank == report.rank
    assert analyze(p, method="qr").rank == report.rank
    assert report.condition_number < 1e4
    Js, _ = scaled(p.with_free(report.chosen).jacobian(np.zeros(report.rank)),
                   p.with_free(report.chosen).free_units, 1000.0)  # fmt: skip
    s = np.linalg.svd(Js, compute_uv=False)
    assert s[-1] / s[0] > 1e-6


def test_the_explanation_names_the_instrument_used(er20: Robot, rng: np.random.Generator) -> None:
    """Joint 1 moves the whole robot: each instrument says so in its own words."""
    from robcal.measurements.pair_distance import PairDistance, consecutive_pairs
    from robcal.problems import PairProblem

    q = random_q(er20, rng, 40)
    sensor = PointDistance((1645.0, 950.0, 300.0))
    wire = Problem(er20, sensor, q, sensor.predict(tool_points(er20, q)), ())
    pairs = PairProblem(er20, PairDistance(), q, consecutive_pairs(40), np.ones(39), ())
    for problem, words in ((wire, "draw-wire sensor"), (pairs, "ballbar")):
        free = [n for n in problem.names if n.startswith(("alpha", "a[", "theta", "d[", "anchor"))]
        reasons = {e.name: e.reason for e in analyze(problem.with_free(free)).eliminated}
        assert words in reasons["theta[1]"], reasons["theta[1]"]
        assert problem.frame_note in reasons["theta[1]"]
    assert "tracker" not in " ".join(reasons.values())
