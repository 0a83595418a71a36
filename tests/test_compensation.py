from __future__ import annotations

import numpy as np
import pytest

from helpers import perturbed, random_q
from robcal.compensation import (
    LIMIT_SLACK,
    SINGULAR_THRESHOLD,
    Compensation,
    compensate_joints,
    compensate_positions,
    joint_jacobian,
)
from robcal.errors import InputError
from robcal.kinematics import forward, tool_points
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS

DEG = np.pi / 180.0


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def _programs(robot: Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` ER20-C10 joint programs (rad) well inside the limits and away from singularities.

    Uniform within the limits less 10 deg; ``|q5| >= 10 deg`` (wrist singularity at q5 = 0);
    ``q3 <= 60 deg`` (the elbow singularity, arm stretched, is at q3 = 90 - atan(138.826 / 761.35)
    = 79.7 deg, inside the range); the wrist centre at least 300 mm from axis 1 (the shoulder
    singularity). Rejection sampling, so the draws stay uniform on what is left.
    """
    lo = robot.q_min + 10 * DEG
    hi = robot.q_max - 10 * DEG
    hi[2] = 60 * DEG
    out: list[np.ndarray] = []
    while sum(len(b) for b in out) < n:
        q = rng.uniform(lo, hi, (4 * n, robot.n_joints))
        T = forward(robot, q)
        wrist = T[:, :3, 3] - robot.d[5] * T[:, :3, 2]
        keep = (np.abs(q[:, 4]) >= 10 * DEG) & (np.hypot(wrist[:, 0], wrist[:, 1]) >= 300.0)
        out.append(q[keep])
    return np.concatenate(out)[:n]


# --- 1. the joint Jacobian ------------------------------------------------------------------------


def test_joint_jacobian_matches_central_differences(
    builtin: Robot, rng: np.random.Generator
) -> None:
    robot = perturbed(builtin, rng)  # non-trivial base, tool and errors on every parameter
    q = random_q(robot, rng, 20)
    points, J = joint_jacobian(robot, q)
    assert points.shape == (20, 3) and J.shape == (20, 6, robot.n_joints)
    np.testing.assert_allclose(points, tool_points(robot, q), rtol=0, atol=1e-9)
    h = 1e-6
    fd = np.empty_like(J)
    R = forward(robot, q)[:, :3, :3]
    for j in range(robot.n_joints):
        qp, qm = q.copy(), q.copy()
        qp[:, j] += h
        qm[:, j] -= h
        fd[:, :3, j] = (tool_points(robot, qp) - tool_points(robot, qm)) / (2 * h)
        dR = (forward(robot, qp)[:, :3, :3] - forward(robot, qm)[:, :3, :3]) / (2 * h)
        W = dR @ np.swapaxes(R, 1, 2)  # skew matrix of the angular velocity
        fd[:, 3:, j] = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    for rows in (slice(0, 3), slice(3, 6)):
        rel = np.max(np.abs(J[:, rows] - fd[:, rows])) / np.max(np.abs(fd[:, rows]))
        assert rel < 1e-6, rel
    np.testing.assert_allclose(np.linalg.norm(J[:, 3:], axis=1), 1.0, atol=1e-12)


# --- 2. the simulation target ----------------------------------------------------------------


@pytest.mark.parametrize("match", ["pose", "position"])
@pytest.mark.parametrize("tool", [(0.0, 0.0, 0.0), (40.0, -25.0, 180.0)])
def test_compensation_on_the_true_model_removes_the_error(
    er20: Robot, match: str, tool: tuple[float, float, float]
) -> None:
    rng = np.random.default_rng(20240611)
    nominal = er20.with_tool(tool)
    true = nominal.with_errors(SEED_ERRORS)
    q = _programs(nominal, rng, 100)
    target = tool_points(nominal, q)

    before = _rms(tool_points(true, q) - target)
    comp = compensate_joints(nominal, true, q, match=match)  # type: ignore[arg-type]
    after = _rms(tool_points(true, comp.q) - target)
    print(f"match={match} tool={tool}: uncompensated {before:.4f} mm RMS, "
          f"compensated {after:.3g} mm RMS, iterations <= {comp.iterations.max()}")  # fmt: skip

    assert comp.ok.all(), [r for r in comp.reasons if r]
    assert comp.reasons == ("",) * 100
    assert before > 0.1
    assert after <= 0.02
    assert after < 1e-6  # the solve converges to the tolerance, not just to the requirement
    assert np.all(comp.predicted_error <= 1e-6)
    assert np.all(comp.min_singular_value >= SINGULAR_THRESHOLD)
    assert comp.iterations.max() <= 10
    if match == "pose":
        R_nominal = forward(nominal, q)[:, :3, :3]
        R_true = forward(true, comp.q)[:, :3, :3]
        np.testing.assert_allclose(R_true, R_nominal, rtol=0, atol=1e-9)
    # the corrections are small adjustments of the programs
    assert np.max(np.abs(comp.q - q)) < 1.5 * DEG


def test_an_identified_model_with_errors_leaves_a_small_error(er20: Robot) -> None:
    # The calibrated model is the true robot plus identification noise: compensation on it is
    # accurate to the noise's effect, not to round-off, so the test above is no tautology.
    rng = np.random.default_rng(7)
    true = er20.with_errors(SEED_ERRORS)
    v = true.to_vector().copy()
    n = true.n_joints
    noise = np.where(np.array(true.parameter_units()) == "rad", 0.0002 * DEG, 0.002)
    v[: 4 * n] += rng.normal(0.0, noise[: 4 * n])
    calibrated = true.with_vector(v)
    q = _programs(er20, rng, 100)
    target = tool_points(er20, q)

    comp = compensate_joints(er20, calibrated, q)
    before = _rms(tool_points(true, q) - target)
    after = _rms(tool_points(true, comp.q) - target)
    print(f"identified model: uncompensated {before:.4f} mm RMS, compensated {after:.4f} mm RMS")
    assert comp.ok.all()
    assert np.all(comp.predicted_error <= 1e-6)  # on the calibrated model the target is met
    assert 1e-4 < after <= 0.02
    assert after < before / 20


# --- 3. refusals -------------------------------------------------------------------------------


def test_a_target_out_of_reach_is_refused(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    reachable = tool_points(er20, np.radians([[30, 10, 20, 30, 40, 10]]))[0]
    targets = np.array([reachable, [10_000.0, 0.0, 500.0]])
    comp = compensate_positions(er20, true, targets)
    assert comp.ok.tolist() == [True, False]
    assert comp.reasons[0] == ""
    assert comp.reasons[1].startswith("target 1: out of reach")
    assert comp.predicted_error[1] > 8000.0
    assert f"{comp.predicted_error[1]:.6g} mm" in comp.reasons[1]
    # the refused row keeps a configuration (the nominal model's closest, within the limits)
    assert np.all(np.isfinite(comp.q)) and comp.q.shape == (2, 6)
    assert np.all((comp.q[1] >= er20.q_min) & (comp.q[1] <= er20.q_max))


def test_no_convergence_reports_the_remaining_error(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    q = _programs(er20, np.random.default_rng(3), 3)
    comp = compensate_joints(er20, true, q, max_iter=0)
    gap = np.linalg.norm(tool_points(true, q) - tool_points(er20, q), axis=1)
    assert not comp.ok.any()
    np.testing.assert_allclose(comp.predicted_error, gap, rtol=1e-12)
    for i, reason in enumerate(comp.reasons):
        assert reason.startswith(f"target {i}: out of reach")
        assert f"{gap[i]:.6g} mm" in reason
    np.testing.assert_array_equal(comp.q, q)  # the last iterate is the start


def test_the_wrist_singularity_is_refused(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    q = np.radians([[30, 10, 20, 30, 40, 10], [30, 10, 20, 30, 0, 10], [30, 10, 20, 30, 2, 10]])
    comp = compensate_joints(er20, true, q)
    assert comp.ok.tolist() == [True, False, False]
    for i in (1, 2):
        assert comp.reasons[i].startswith(f"target {i}: ")
        assert "singular" in comp.reasons[i]
        assert comp.min_singular_value[i] < SINGULAR_THRESHOLD
    assert np.all(np.isfinite(comp.q))
    # matching the position only, the same program is fine: the wrist does not matter there
    assert compensate_joints(er20, true, q, match="position").ok.all()


def test_a_solution_beyond_a_joint_limit_is_refused_naming_the_joint(er20: Robot) -> None:
    # The real joint 1 sits 0.1 deg short of where the controller thinks: the exact correction
    # is q1 + 0.1 deg, which a program at joint 1's upper limit (90 deg) cannot take.
    calibrated = er20.with_errors({"theta[1]": -0.1 * DEG})
    q = np.radians([[80, 10, 20, 30, 40, 10], [90, 10, 20, 30, 40, 10]])
    comp = compensate_joints(er20, calibrated, q)
    expected = q.copy()
    expected[:, 0] += 0.1 * DEG
    np.testing.assert_allclose(comp.q, expected, rtol=0, atol=1e-10)
    assert comp.ok.tolist() == [True, False]
    assert comp.reasons[1].startswith("target 1: joint 1 (j1) would be at 90.1000 deg")
    assert "outside its limits [-30, 90] deg" in comp.reasons[1]
    assert "singular" not in comp.reasons[1] and "reach" not in comp.reasons[1]


def test_a_program_on_a_limit_that_needs_no_move_there_is_accepted(er20: Robot) -> None:
    # joint 4 on its upper limit (100 deg); the error moves joint 1 only, so joint 4 stays put to
    # round-off, which LIMIT_SLACK absorbs
    calibrated = er20.with_errors({"theta[1]": -0.1 * DEG})
    q = np.radians([[30, 10, 20, 100, 40, 10]])
    comp = compensate_joints(er20, calibrated, q)
    assert comp.ok.all(), comp.reasons
    assert abs(comp.q[0, 3] - er20.q_max[3]) < LIMIT_SLACK


# --- 4. desired positions --------------------------------------------------------------------


def test_compensate_positions_without_a_start_converges(er20: Robot) -> None:
    rng = np.random.default_rng(11)
    true = er20.with_errors(SEED_ERRORS)
    q = _programs(er20, rng, 50)
    targets = tool_points(er20, q)
    comp = compensate_positions(er20, true, targets)
    assert comp.ok.all(), [r for r in comp.reasons if r]
    assert np.all(comp.predicted_error <= 1e-6)
    assert np.max(np.linalg.norm(tool_points(true, comp.q) - targets, axis=1)) <= 1e-6
    assert np.all((comp.q >= er20.q_min) & (comp.q <= er20.q_max))


def test_compensate_positions_from_the_program_equals_compensate_joints(er20: Robot) -> None:
    rng = np.random.default_rng(12)
    true = er20.with_errors(SEED_ERRORS)
    q = _programs(er20, rng, 30)
    by_positions = compensate_positions(er20, true, tool_points(er20, q), q_start=q)
    by_joints = compensate_joints(er20, true, q)
    assert by_positions.ok.all()
    np.testing.assert_allclose(by_positions.q, by_joints.q, rtol=0, atol=1e-8)


# --- input checks and the result type ------------------------------------------------------------


def test_bad_input_is_refused_with_input_error(er20: Robot) -> None:
    q = np.zeros((2, 6))
    with pytest.raises(InputError, match="match"):
        compensate_joints(er20, er20, q, match="orientation")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="q_program"):
        compensate_joints(er20, er20, np.zeros((2, 5)))
    with pytest.raises(InputError, match="targets_mm"):
        compensate_positions(er20, er20, np.zeros((2, 2)))
    with pytest.raises(InputError, match="q_start"):
        compensate_positions(er20, er20, np.zeros((2, 3)), q_start=np.zeros((3, 6)))
    with pytest.raises(InputError, match="joints"):
        compensate_joints(er20, _five_joints(er20), q)


def _five_joints(robot: Robot) -> Robot:
    return Robot(
        name="five",
        alpha=robot.alpha[:5],
        a=robot.a[:5],
        theta=robot.theta[:5],
        d=robot.d[:5],
        q_min=robot.q_min[:5],
        q_max=robot.q_max[:5],
    )


def test_the_result_is_read_only(er20: Robot) -> None:
    comp = compensate_joints(er20, er20, np.radians([[30, 10, 20, 30, 40, 10]]))
    assert isinstance(comp, Compensation)
    assert comp.iterations.tolist() == [0]  # identical models: the program already matches
    with pytest.raises(ValueError, match="read-only"):
        comp.q[0, 0] = 1.0


@pytest.mark.slow
def test_calibrate_then_compensate_end_to_end(tmp_path, er20: Robot) -> None:  # type: ignore[no-untyped-def]
    """The issue's target: a model calibrated from simulated distances compensates 100 random
    programs so that the TRUE robot lands within 0.02 mm RMS of the nominal targets."""
    from typer.testing import CliRunner

    from robcal.cli import app
    from robcal.io import load_robot, write_dataset
    from robcal.simulation import SEED_ERRORS, NoiseModel, simulate_stations

    rng = np.random.default_rng(21)
    sim = simulate_stations(er20, SEED_ERRORS, 300, rng, noise=NoiseModel("uniform", 0.02))
    data = write_dataset(tmp_path / "data.csv", sim.q, sim.measured)
    runner = CliRunner()
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data),
                              "--out", str(tmp_path / "cal")])  # fmt: skip
    assert res.exit_code == 0, res.output
    q = _programs(er20, rng, 100)
    programs = tmp_path / "programs.csv"
    write_dataset(programs, q, np.ones(100))
    out = tmp_path / "compensated.csv"
    res = runner.invoke(app, ["compensate", "--model", str(tmp_path / "cal/calibrated_robot.yaml"),
                              "--targets", str(programs), "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    import pandas as pd

    table = pd.read_csv(out)
    assert table["ok"].all() and len(table) == 100
    q_comp = np.radians(table[[f"j{k}" for k in range(1, 7)]].to_numpy())
    target = tool_points(er20, q)
    before = _rms(tool_points(sim.true_robot, q) - target)
    after = _rms(tool_points(sim.true_robot, q_comp) - target)
    assert before > 0.5 and after <= 0.02, (before, after)
    assert load_robot(tmp_path / "cal/calibrated_robot.yaml").name == "er20_c10_calibrated"
