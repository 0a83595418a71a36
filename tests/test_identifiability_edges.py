"""Identifiability at its edges: the unit-aware zero-column test of ``scaled``, tolerances hit
exactly, empty and one-parameter subsets, and the exact sentences for the seed robot's
eliminations."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import IdentifiabilityError
from robcal.identifiability import (
    DEFAULT_RTOL,
    WEAK_RTOL,
    ZERO_RTOL,
    analyze,
    numerical_rank,
    scaled,
)
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.problems import Problem
from robcal.robot import Robot, mdh_names
from robcal.study import candidate_parameters

ANCHOR = (1500.0, 900.0, 300.0)


def _wire(robot: Robot, free, n: int = 60) -> Problem:  # type: ignore[no-untyped-def]
    q = random_q(robot, np.random.default_rng(0), n)
    m = PointDistance(ANCHOR)
    return Problem(robot, m, q, m.predict(tool_points(robot, q)), tuple(free))


def test_scaled_hand_worked() -> None:
    # m = 4 rows: the zero threshold is ZERO_RTOL * sqrt(4) = 2e-10 per mm.
    t = ZERO_RTOL * 2.0
    J = np.zeros((4, 4))
    J[0, 0] = 3.0  # an ordinary length column
    J[1, 1] = 1.5 * t  # a length column just above round-off: kept, blown up to unit norm
    J[2, 2] = 1000.0 * t  # an angle column exactly at the threshold for length 1000: zero
    J[3, 3] = 1000.5 * t  # an angle column just above it: kept
    Js, norms = scaled(J, ["mm", "mm", "rad", "1"])  # default length 1000 mm
    np.testing.assert_allclose(np.diag(Js), [1.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(norms, [3.0, 1.5 * t, 0.0, 1000.5 * t])
    # Units unknown: every column is compared as a length.
    Js, _ = scaled(J)
    np.testing.assert_allclose(np.diag(Js), [1.0, 1.0, 1.0, 1.0])
    # A characteristic length of 2000 mm makes the last angle column negligible too.
    Js, _ = scaled(J, ["mm", "mm", "rad", "1"], length=2000.0)
    np.testing.assert_allclose(np.diag(Js), [1.0, 1.0, 0.0, 0.0])
    # Exactly at the threshold for a length column: zero; the threshold grows with sqrt(rows).
    Js, _ = scaled(np.array([[t], [0.0], [0.0], [0.0]]), ["mm"])
    assert not Js.any()
    Js, _ = scaled(np.array([[t], [0.0]]), ["mm"])  # 2 rows: threshold 1.41e-10 < t
    assert Js[0, 0] == 1.0


def test_numerical_rank_looks_at_the_largest_only() -> None:
    assert numerical_rank(np.array([1.0, 0.0])) == 1
    assert numerical_rank(np.array([0.0, 0.0])) == 0


def test_no_chosen_parameter_has_an_infinite_condition_number(er20: Robot) -> None:
    report = analyze(_wire(er20, ("theta[6]",)))  # the tool point is on axis 6
    assert report.rank == 0 and report.chosen == ()
    assert report.condition_number == float("inf")
    one = analyze(_wire(er20, ("d[2]", "d[3]")))
    assert one.chosen == ("d[2]",) and one.condition_number == 1.0


def _tilted(eps: float) -> Problem:
    robot = load_robot("er20_c10")
    v = robot.to_vector().copy()
    v[robot.parameter_names().index("alpha[2]")] += eps
    robot = robot.with_vector(v)
    return _wire(robot, candidate_parameters(robot))


def test_rank_and_weak_tolerances_hit_exactly() -> None:
    problem = _tilted(1e-3)
    s = analyze(problem).singular_values
    r = s[19] / s[0]
    for cand in (r, np.nextafter(r, 0.0), np.nextafter(r, 1.0)):
        if cand * s[0] == s[19]:
            r = cand
            break
    else:  # pragma: no cover - a product always rounds back for one of the three
        pytest.fail("no tolerance reproduces the singular value exactly")
    at = analyze(problem, rtol=r)  # s[19] = rtol * s[0]: not above, so neither rank nor weak
    assert at.rank == 19 and at.weak == ()
    below = analyze(problem, rtol=np.nextafter(r, 0.0))
    assert below.rank == 20 and below.weak == (19,)


def test_weak_just_below_the_weak_tolerance() -> None:
    """The new singular value grows as eps^2: choose eps for 0.99e-6 of the largest."""
    s = analyze(_tilted(1e-3)).singular_values
    eps = 1e-3 * np.sqrt(0.99e-6 / (s[19] / s[0]))
    report = analyze(_tilted(eps))
    ratio = report.singular_values[19] / report.singular_values[0]
    assert 0.98e-6 < ratio < WEAK_RTOL
    assert report.singular_values[1] / report.singular_values[0] < 0.9
    assert report.rank == 20 and report.weak == (19,)
    assert analyze(_tilted(1.1 * eps)).weak == ()  # 1.2e-6: no longer weak


def test_a_user_subset_is_checked_at_the_given_tolerance() -> None:
    problem = _tilted(1e-3)
    report = analyze(problem)
    assert "d[3]" in report.chosen
    assert analyze(problem, subset=report.chosen).rank == 20  # fine at the default 1e-9
    with pytest.raises(IdentifiabilityError, match="the subset of 20 parameters has rank 19"):
        analyze(problem, subset=report.chosen, rtol=1e-7)
    assert DEFAULT_RTOL == 1e-9


def test_dependent_subsets_are_named(er20: Robot) -> None:
    problem = _wire(er20, candidate_parameters(er20))
    with pytest.raises(IdentifiabilityError) as err:
        analyze(problem, subset=["a[1]", "d[2]", "d[3]"])
    prefix = "the subset of 3 parameters has rank 2: "
    suffix = " cannot be separated from each other"
    message = str(err.value)
    assert message.startswith(prefix) and message.endswith(suffix)
    # d[2] and d[3] weigh the same (the axes are parallel): either order, nothing else.
    assert message[len(prefix) : -len(suffix)] in ("d[2], d[3]", "d[3], d[2]")
    with pytest.raises(IdentifiabilityError) as err:
        analyze(problem, subset=["d[2]", "d[3]", "theta[1]", "anchor.x", "anchor.y", "a[2]"])
    message = str(err.value)
    assert message.startswith("the subset of 6 parameters has rank 4: ")
    sentences = message.split(": ", 1)[1].split("; ")
    assert len(sentences) == 2
    assert all(s.endswith(" cannot be separated from each other") for s in sentences)
    named = {n for s in sentences for n in s.split(" cannot")[0].split(", ")}
    assert named <= {"d[2]", "d[3]", "theta[1]", "anchor.x", "anchor.y"}
    assert "a[2]" not in named  # independent of the rest, so not in any null direction


def test_theta1_with_its_anchor_partners_in_order(er20: Robot) -> None:
    problem = _wire(er20, ["theta[1]", "anchor.x", "anchor.y", "d[2]"])
    with pytest.raises(IdentifiabilityError) as err:
        analyze(problem, subset=["theta[1]", "anchor.x", "anchor.y", "d[2]"])
    # The null direction, computed here: members by decreasing weight, above 5% of the largest.
    sub = problem.with_free(["theta[1]", "anchor.x", "anchor.y", "d[2]"])
    Js, _ = scaled(sub.jacobian(np.zeros(4)), sub.free_units, sub.characteristic_length)
    v = np.linalg.svd(Js)[2][-1]
    order = [sub.free[i] for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.05 * np.abs(v).max()]
    assert str(err.value).endswith(f"{', '.join(order)} cannot be separated from each other")
    assert "d[2]" not in order


def test_exact_sentences_for_the_seed_robot(er20: Robot) -> None:
    for robot in (er20, er20.with_tool([0.0, 0.0, 150.0])):  # the tool point on axis 6
        free = [*mdh_names(6), "anchor.x", "anchor.y", "anchor.z"]
        reasons = {e.name: e.reason for e in analyze(_wire(robot, free)).eliminated}
        assert reasons["d[3]"] == (
            "d[3] cannot be separated from d[2]: axes 2 and 3 are parallel, so a shift along one "
            "is the same as a shift along the other"
        )
        assert reasons["a[5]"] == (
            "a[5] cannot be separated from theta[5]: the tool point lies on axis 6, so moving "
            "axis 6 along x5 looks the same as turning joint 5 a little"
        )
        assert reasons["d[5]"] == (
            "d[5] cannot be separated from alpha[5]: the tool point lies on axis 6, so moving "
            "axis 6 along axis 5 looks the same as tilting axis 6 a little"
        )
        assert reasons["theta[6]"] == (
            "theta[6] moves nothing that is measured: the tool point lies on axis 6, so turning "
            "about it leaves the point where it is"
        )


def test_wrist_parameters_at_the_wrist_centre_have_no_effect() -> None:
    """PUMA 560: its tool point is the wrist centre, so joints 4-6 turn nothing measured."""
    puma = load_robot("puma560")
    reasons = {e.name: e for e in analyze(_wire(puma, candidate_parameters(puma))).eliminated}
    for name in ("theta[4]", "theta[5]"):
        assert reasons[name].partners == ()
        assert reasons[name].reason == f"{name} has no effect on any measurement at these poses"
