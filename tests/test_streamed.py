"""The streamed fits (issue 13) against the dense ones they replace.

The streamed path sees the readings only through the triangular factor of ``[J | r]``, a chunk
of poses at a time. These tests check that it gives the same numbers as the dense path, down to
round-off, where the numbers are most fragile: ill-conditioned problems (a joint box that
hardly moves the wrist, the paper's redundant parameters, several stations, a tracker's
positions), small chunks, and the rank decisions of the identifiability analysis.
"""

from __future__ import annotations

import numpy as np
import pytest

from robcal.calibration import CalibrationOptions, build_problem, calibrate
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import maximum_a_posteriori
from robcal.estimators.streamed import start_at, streamed_lm, streamed_map
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap, Dataset
from robcal.kinematics import tool_points
from robcal.problems.prior import PriorProblem
from robcal.problems.streamed import Reduced, Stream, merge
from robcal.simulation import (
    SEED_ERRORS,
    SEED_JOINT_RANGES_DEG,
    sample_configurations,
    seed_scenario,
    simulate_stations,
    true_distances,
)

JOINTS = tuple(f"j{i}" for i in range(1, 7))


def _distances(n: int, seed: int = 0, box: np.ndarray | None = None) -> tuple:
    robot = load_robot("er20_c10")
    scenario = seed_scenario(robot)
    rng = np.random.default_rng(seed)
    q = sample_configurations(rng, scenario.joint_ranges if box is None else box, n)
    d = true_distances(scenario, q) + rng.uniform(-0.02, 0.02, n)
    data = Dataset("sim.csv", q, d, np.zeros(n, dtype=np.intp), ("A",), np.arange(2, n + 2),
                   ColumnMap(joints=JOINTS))  # fmt: skip
    return robot, data


def _narrow_wrist() -> np.ndarray:
    """The paper's joint ranges with joints 4 and 5 held within +-2 deg: weak wrist columns."""
    box = np.array(SEED_JOINT_RANGES_DEG, dtype=float)
    box[3], box[4] = (-2.0, 2.0), (48.0, 52.0)
    return np.radians(box)


def _positions(n: int, seed: int = 1) -> tuple:
    robot = load_robot("er20_c10")
    rng = np.random.default_rng(seed)
    true = robot.with_errors(dict(SEED_ERRORS))
    q = sample_configurations(rng, np.stack([robot.q_min, robot.q_max], axis=1) * 0.9, n)
    p = tool_points(true, q) + np.array([1500.0, -300.0, 200.0]) + rng.normal(0, 0.02, (n, 3))
    cols = ColumnMap(joints=JOINTS, position=("x", "y", "z"))
    data = Dataset("tracker.csv", q, np.zeros(0), np.zeros(n, dtype=np.intp), ("",),
                   np.arange(2, n + 2), cols, positions=p)  # fmt: skip
    return robot, data


def _stations(n: int, seed: int = 2) -> tuple:
    robot = load_robot("er20_c10")
    rng = np.random.default_rng(seed)
    sim = simulate_stations(robot, dict(SEED_ERRORS), n, rng, n_stations=3)
    data = Dataset("stations.csv", sim.q, sim.measured, sim.station, sim.labels,
                   np.arange(2, n + 2), ColumnMap(joints=JOINTS))  # fmt: skip
    return robot, data


# --- the factor -----------------------------------------------------------------------------------
def test_factor_keeps_singular_values_of_an_ill_conditioned_matrix() -> None:
    rng = np.random.default_rng(0)
    m, n = 5000, 12
    J = rng.normal(size=(m, n)) * np.logspace(0, -7, n)  # condition number about 1e7
    J[:, -1] = J[:, 0] + 1e-9 * rng.normal(size=m)  # and a nearly dependent column
    r = rng.normal(size=m)
    parts = []
    for a in range(0, m, 333):
        A = np.column_stack([J[a : a + 333], r[a : a + 333]])
        parts.append(Reduced(tuple("abcdefghijkl"), np.linalg.qr(A, mode="r"), A.shape[0]))
    red = merge(parts)
    s_dense = np.linalg.svd(J, compute_uv=False)
    s_red = np.linalg.svd(red.factor, compute_uv=False)
    # Absolute agreement at round-off of the largest singular value: a Gram matrix would lose
    # every singular value below about 1e-8 of the largest (its condition number is squared).
    assert np.max(np.abs(s_dense - s_red)) < 1e-13 * s_dense[0]
    assert s_red[-1] < 1e-8 * s_red[0]  # the near dependence survives
    assert red.m == m
    assert red.sum_of_squares == pytest.approx(float(r @ r), rel=1e-12)
    sub = red.columns(("c", "a", "k"))
    direct = np.linalg.qr(np.column_stack([J[:, [2, 0, 10]], r]), mode="r")
    np.testing.assert_allclose(sub.R.T @ sub.R, direct.T @ direct, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("size", [7, 100, 8192])
def test_the_chunk_size_does_not_change_the_factor(size: int) -> None:
    robot, data = _distances(600)
    problem = build_problem(robot, data, CalibrationOptions())
    delta = np.random.default_rng(3).normal(0, 1e-4, problem.n_free)
    red, r = Stream.of(problem, size).reduce(delta)
    r_dense, J = problem.residuals_and_jacobian(delta)
    np.testing.assert_array_equal(r, r_dense)
    A = np.column_stack([J, r_dense])
    np.testing.assert_allclose(red.R.T @ red.R, A.T @ A, rtol=1e-9, atol=1e-9 * np.abs(A).max())


# --- identifiability ---------------------------------------------------------------------
@pytest.mark.parametrize("case", ["paper", "narrow wrist", "positions", "three stations"])
def test_analysis_from_the_factor_is_the_dense_analysis(case: str) -> None:
    robot, data = {
        "paper": lambda: _distances(300),
        "narrow wrist": lambda: _distances(300, box=_narrow_wrist()),
        "positions": lambda: _positions(200),
        "three stations": lambda: _stations(300),
    }[case]()
    problem = build_problem(robot, data, CalibrationOptions(extras=("tool",)))
    dense = analyze(problem)
    red, _ = Stream.of(problem, 64).reduce(np.zeros(problem.n_free))
    streamed = analyze(problem, factor=(red.factor, red.m))
    assert streamed.rank == dense.rank
    assert streamed.chosen == dense.chosen
    assert [e.name for e in streamed.eliminated] == [e.name for e in dense.eliminated]
    assert [e.reason for e in streamed.eliminated] == [e.reason for e in dense.eliminated]
    assert streamed.weak == dense.weak
    s0 = dense.singular_values[0]
    assert np.max(np.abs(streamed.singular_values - dense.singular_values)) < 1e-12 * s0
    assert streamed.condition_number == pytest.approx(dense.condition_number, rel=1e-6)


def test_the_narrow_wrist_is_ill_conditioned() -> None:
    """The case above is a hard one: its condition number is far above the paper's."""
    robot, data = _distances(300, box=_narrow_wrist())
    wide_robot, wide = _distances(300)
    narrow = analyze(build_problem(robot, data, CalibrationOptions()))
    easy = analyze(build_problem(wide_robot, wide, CalibrationOptions()))
    assert narrow.condition_number > 30 * easy.condition_number


# --- the fits ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["paper", "narrow wrist", "positions", "three stations"])
def test_streamed_fits_reach_the_dense_estimates(case: str) -> None:
    robot, data = {
        "paper": lambda: _distances(400),
        "narrow wrist": lambda: _distances(400, box=_narrow_wrist()),
        "positions": lambda: _positions(300),
        "three stations": lambda: _stations(400),
    }[case]()
    problem = build_problem(robot, data, CalibrationOptions())
    free = problem.with_free(analyze(problem).chosen)
    rng = np.random.default_rng(0)
    dense_map, dense_noise = maximum_a_posteriori(free, None, rng)
    stream = Stream.of(free, 50)
    s_map, s_noise = streamed_map(stream)
    assert s_noise == pytest.approx(dense_noise, rel=1e-9)
    assert np.max(np.abs(s_map.delta - dense_map.delta) / dense_map.std) < 1e-4
    np.testing.assert_allclose(s_map.covariance, dense_map.covariance, rtol=1e-6,
                               atol=1e-9 * np.abs(dense_map.covariance).max())  # fmt: skip
    # MINPACK stops a little earlier than the streamed fit on the tracker's problem (its cost is
    # higher in the 13th digit), so the residuals agree to a millionth of a mm, not to round-off;
    # and the two fits' noise levels (the prior's weight) differ in the 10th digit.
    np.testing.assert_allclose(s_map.residuals, dense_map.residuals, atol=1e-6)
    goal = PriorProblem(free, dense_noise)
    dense_cost = float(np.sum(goal.residuals(dense_map.delta) ** 2))
    assert float(np.sum(goal.residuals(s_map.delta) ** 2)) <= dense_cost * (1 + 1e-10)
    dense_lm = levenberg_marquardt(free)
    s_lm = streamed_lm(Stream.of(free, 50))
    assert np.max(np.abs(s_lm.delta - dense_lm.delta) / dense_lm.std) < 1e-4
    np.testing.assert_allclose(s_lm.std, dense_lm.std, rtol=1e-6)


def test_a_fit_starts_from_the_analysis_pass() -> None:
    """No work done twice: the analysis's pass at the reference is the fit's first point, so a
    converged MAP fit of the paper's scenario costs the analysis's pass plus two or three, and
    one pass for the Gauss-Newton step that takes the estimate to the optimum (``polish``)."""
    robot, data = _distances(500)
    problem = build_problem(robot, data, CalibrationOptions())
    free = problem.with_free(analyze(problem).chosen)
    stream = Stream.of(free)
    start = start_at(stream)
    assert stream.passes == 1
    estimate, _ = streamed_map(stream, start)
    assert estimate.converged
    assert 3 <= stream.passes <= 5
    assert estimate.iterations == stream.passes - 1


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper", "narrow wrist", "positions"])
def test_calibrate_streamed_matches_dense(case: str) -> None:
    robot, data = {
        "paper": lambda: _distances(1500),
        "narrow wrist": lambda: _distances(1500, box=_narrow_wrist()),
        "positions": lambda: _positions(600),
    }[case]()
    dense = calibrate(robot, data, CalibrationOptions(solver="dense"))
    streamed = calibrate(robot, data, CalibrationOptions(solver="streamed"))
    assert streamed.report.chosen == dense.report.chosen
    # The bar is 1e-6 mm; they agree a hundred times closer (MINPACK's dense fit stops
    # a little earlier on the tracker's problem, see above).
    assert streamed.validation.stats_after.rms == pytest.approx(
        dense.validation.stats_after.rms, abs=1e-8
    )
    assert streamed.validation.stats_tool.rms == pytest.approx(
        dense.validation.stats_tool.rms, abs=1e-7
    )
    assert streamed.verdict.helps == dense.verdict.helps
    assert streamed.verdict.p == pytest.approx(dense.verdict.p, rel=1e-9)
    np.testing.assert_allclose(streamed.estimate.std, dense.estimate.std, rtol=1e-6)
    # The curve's fold fits: the same converged fits, started elsewhere.
    for (fa, va), (fb, vb) in zip(streamed.prior.curve, dense.prior.curve, strict=True):
        assert fa == fb
        assert va == pytest.approx(vb, rel=1e-6)
    assert streamed.prior.baseline == pytest.approx(dense.prior.baseline, rel=1e-6)
    assert streamed.prior.poses == dense.prior.poses == data.n_poses


@pytest.mark.slow
def test_a_long_campaign_s_curve_runs_on_every_kth_pose(monkeypatch: pytest.MonkeyPatch) -> None:
    import robcal.pipeline.curve as cal

    robot, data = _distances(900)
    monkeypatch.setattr(cal, "CURVE_POSES", 400)
    result = calibrate(robot, data)
    assert result.prior.poses == 300  # every 3rd of 900
    monkeypatch.setattr(cal, "CURVE_POSES", 20_000)
    full = calibrate(robot, data)
    assert full.prior.poses == 900
    # A third of the poses gives the same picture: every scaling near the noise floor.
    for (_, a), (_, b) in zip(result.prior.curve, full.prior.curve, strict=True):
        assert a == pytest.approx(b, rel=0.3)


def test_unknown_solver_is_refused() -> None:
    with pytest.raises(Exception, match="--solver"):
        CalibrationOptions(solver="sparse")
