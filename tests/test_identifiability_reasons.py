"""Every kind of sentence the identifiability analysis gives for an eliminated parameter, the
partners behind it, and the analysis' own input checks."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import random_q
from robcal.errors import IdentifiabilityError
from robcal.identifiability import analyze, scaled
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.measurements.pair_distance import PairDistance, consecutive_pairs
from robcal.problems import PairProblem, Problem
from robcal.robot import Robot, mdh_names

ANCHOR = (1500.0, 900.0, 300.0)


def _wire(robot: Robot, free: tuple[str, ...], n: int = 40) -> Problem:
    q = random_q(robot, np.random.default_rng(0), n)
    m = PointDistance(ANCHOR)
    return Problem(robot, m, q, m.predict(tool_points(robot, q)), free)


def _reasons(report) -> dict[str, str]:  # type: ignore[no-untyped-def]
    return {e.name: e.reason for e in report.eliminated}


def test_tool_z_duplicates_the_last_d(er20: Robot) -> None:
    free = (*mdh_names(6), "tool.z", "anchor.x", "anchor.y", "anchor.z")
    report = analyze(_wire(er20, free))
    # The tool before the links: it has no drawing, so it takes what the two share.
    assert "d[6]" not in report.chosen and "tool.z" in report.chosen
    assert _reasons(report)["d[6]"] == (
        "d[6] cannot be separated from tool.z: both move the tool point along axis 6"
    )
    d6 = next(e for e in report.eliminated if e.name == "d[6]")
    assert d6.partners[0][0] == "tool.z" and d6.partners[0][1] == pytest.approx(1.0)


def test_whole_robot_parameters_name_the_instrument(er20: Robot) -> None:
    free = (*mdh_names(6), "base.x", "base.rz", "anchor.x", "anchor.y", "anchor.z")
    problem = _wire(er20, free)
    reasons = _reasons(analyze(problem))
    note = PointDistance.frame_note
    for name in ("alpha[0]", "a[0]", "theta[1]", "d[1]", "base.x", "base.rz"):
        assert reasons[name].startswith(f"{name} cannot be separated from anchor.")
        assert reasons[name].endswith(
            f": it moves the whole robot relative to the {PointDistance.instrument}, and {note}"
        )


def test_pair_distances_see_no_whole_robot_motion(er20: Robot) -> None:
    q = random_q(er20, np.random.default_rng(1), 30)
    pairs = consecutive_pairs(30)
    model = PairDistance()
    measured = model.predict(tool_points(er20, q), pairs)
    problem = PairProblem(er20, model, q, pairs, measured, (*mdh_names(6), "base.y"))
    report = analyze(problem)
    eliminated = {e.name: e for e in report.eliminated}
    for name in ("alpha[0]", "a[0]", "theta[1]", "d[1]", "base.y"):
        assert eliminated[name].partners == ()
        assert eliminated[name].reason == (
            f"{name} has no effect on any {model.instrument} reading: it moves the whole robot, "
            f"and {model.frame_note}"
        )


def test_a_general_combination_is_written_out(er20: Robot) -> None:
    free = (*mdh_names(6), *PointDistance.parameter_names())
    report = analyze(_wire(er20, free))
    d6 = next(e for e in report.eliminated if e.name == "d[6]")
    names = [p for p, _ in d6.partners]
    assert len(names) > 2 and "sensor.scale" in names
    coefs = np.abs([c for _, c in d6.partners])
    assert np.all(np.diff(coefs) <= 0) and np.all(coefs > 1e-3)  # largest first, no dust
    assert d6.reason.startswith(f"d[6] cannot be separated from {', '.join(names)}: at these poses")
    listed = ", ".join(f"{c:+.3g}·{p}" for p, c in d6.partners)
    assert d6.reason.endswith(f"its effect equals {listed} (scaled units)")
    # The partners' combination reproduces the column: an independent least-squares check.
    p = _wire(er20, free)
    Js, _ = scaled(p.jacobian(np.zeros(p.n_free)), p.free_units, p.characteristic_length)
    col = Js[:, p.free.index("d[6]")]
    combo = sum(c * Js[:, p.free.index(n)] for n, c in d6.partners)
    assert np.linalg.norm(col - combo) < 1e-3


def test_condition_number_is_that_of_the_chosen_columns(er20: Robot) -> None:
    free = (*mdh_names(6), "anchor.x", "anchor.y", "anchor.z")
    p = _wire(er20, free)
    report = analyze(p)
    sub = p.with_free(report.chosen)
    Js, _ = scaled(sub.jacobian(np.zeros(sub.n_free)), sub.free_units, sub.characteristic_length)
    s = np.linalg.svd(Js, compute_uv=False)
    assert report.condition_number == pytest.approx(s[0] / s[-1], rel=1e-9)
    full = np.linalg.svd(
        scaled(p.jacobian(np.zeros(p.n_free)), p.free_units, p.characteristic_length)[0],
        compute_uv=False,
    )
    np.testing.assert_allclose(report.singular_values, full, rtol=1e-9, atol=1e-15)
    assert report.candidates == free and report.rtol == 1e-9


def test_analysis_input_checks(er20: Robot) -> None:
    free = (*mdh_names(6), "anchor.x", "anchor.y", "anchor.z")
    p = _wire(er20, free)
    with pytest.raises(IdentifiabilityError, match="unknown subset method 'svd'; use 'ordered'"):
        analyze(p, method="svd")
    with pytest.raises(IdentifiabilityError, match=r"subset names \['tool.x'\] are not among"):
        analyze(p, subset=["d[2]", "tool.x"])
    with pytest.raises(IdentifiabilityError, match="the subset of 3 parameters has rank 2"):
        analyze(p, subset=["d[2]", "d[3]", "a[2]"])
    # Candidates other than the problem's free set.
    small = analyze(p, candidates=["d[2]", "d[3]", "a[2]"])
    assert small.candidates == ("d[2]", "d[3]", "a[2]") and small.rank == 2
    assert small.chosen == ("d[2]", "a[2]")
