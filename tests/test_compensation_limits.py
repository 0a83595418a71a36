"""Compensation at its limits: tolerances, the singular threshold and the joint-limit slack
exactly at the limit and one step either side, the option checks and the length scale."""

from __future__ import annotations

import re

import numpy as np
import pytest

from robcal.compensation import (
    LIMIT_SLACK,
    SINGULAR_THRESHOLD,
    compensate_joints,
    compensate_positions,
    length_scale,
)
from robcal.errors import InputError
from robcal.kinematics import forward, tool_points
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS

DEG = np.pi / 180.0
PROGRAM = np.radians([[30, 10, 20, 30, 40, 10], [-10, 25, -5, -60, 70, 45]])


def test_documented_constants() -> None:
    assert SINGULAR_THRESHOLD == 0.02
    assert LIMIT_SLACK == 1e-9


def test_length_scale_hand_worked(er20: Robot) -> None:
    # |a|: 166.605 + 782.27 + 138.826; |d|: 504 + 761.35 + 125; tool (3, 4, 12): 13.
    robot = er20.with_tool([3.0, -4.0, 12.0])
    expected = 166.605 + 782.27 + 138.826 + 504.0 + 761.35 + 125.0 + 13.0
    assert length_scale(robot) == pytest.approx(expected, rel=1e-12)
    assert length_scale(er20) == pytest.approx(expected - 13.0, rel=1e-12)


def test_option_checks(er20: Robot) -> None:
    q = PROGRAM[:1]
    for kw, message in (
        ({"tol_mm": 0.0}, "tol_mm must be > 0, got 0.0"),
        ({"tol_mm": float("nan")}, "tol_mm must be > 0, got nan"),
        ({"max_iter": -1}, "max_iter must be >= 0, got -1"),
        ({"singular_threshold": -0.1}, "singular_threshold must be >= 0, got -0.1"),
        ({"match": "both"}, "match must be 'pose' or 'position', got 'both'"),
    ):
        with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
            compensate_joints(er20, er20, q, **kw)  # type: ignore[arg-type]
    compensate_joints(er20, er20, q, max_iter=0, singular_threshold=0.0)  # the limits themselves
    with pytest.raises(InputError, match=r"targets_mm has shape \(2, 2\); expected"):
        compensate_positions(er20, er20, np.zeros((2, 2)))
    with pytest.raises(InputError, match="targets_mm row 1 holds a value that is not finite"):
        compensate_positions(er20, er20, np.array([[1000.0, 0, 500], [np.nan, 0, 0]]))
    with pytest.raises(InputError, match="q_start has 3 rows for 2 targets"):
        compensate_positions(er20, er20, np.zeros((2, 3)), q_start=np.zeros((3, 6)))
    one = compensate_positions(er20, er20, tool_points(er20, PROGRAM[:1])[0])  # a single point
    assert one.q.shape == (1, 6) and one.ok.all()


def test_tolerance_exactly_at_the_start_error(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    gap = np.linalg.norm(tool_points(true, PROGRAM) - tool_points(er20, PROGRAM), axis=1)
    top = float(gap.max())
    # Matching the position only, a tolerance of exactly the largest start error is met at once.
    at = compensate_joints(er20, true, PROGRAM, match="position", tol_mm=top)
    assert at.iterations[int(np.argmax(gap))] == 0
    below = compensate_joints(er20, true, PROGRAM, match="position", tol_mm=np.nextafter(top, 0))
    assert below.iterations[int(np.argmax(gap))] >= 1
    assert below.predicted_error[int(np.argmax(gap))] < top


def test_singular_threshold_at_the_limit(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    comp = compensate_joints(er20, true, PROGRAM)
    assert comp.ok.all()
    sigma = float(comp.min_singular_value[0])
    at = compensate_joints(er20, true, PROGRAM, singular_threshold=sigma)
    assert at.ok[0]  # exactly the threshold: accepted
    above = compensate_joints(er20, true, PROGRAM, singular_threshold=np.nextafter(sigma, 1.0))
    assert not above.ok[0]
    assert above.reasons[0] == (
        "target 0: singular configuration: the smallest scale-free singular value of the joint "
        f"Jacobian is {sigma:.3g}, below {np.nextafter(sigma, 1.0):g}."
    )
    assert above.n_refused == int(np.sum(comp.min_singular_value <= np.nextafter(sigma, 1.0)))


def test_joint_limit_slack_either_side(er20: Robot) -> None:
    """The exact correction moves joint 1 by +0.1 deg; programs placed so that the corrected
    joint 1 lands 0.5e-9 rad (inside the slack) or 3e-9 rad (outside) beyond its upper limit."""
    calibrated = er20.with_errors({"theta[1]": -0.1 * DEG})
    q = np.radians([[0, 10, 20, 30, 40, 10], [0, 10, 20, 30, 40, 10]])
    q[:, 0] = er20.q_max[0] - 0.1 * DEG + np.array([0.5e-9, 3e-9])
    comp = compensate_joints(er20, calibrated, q, tol_mm=1e-8)
    np.testing.assert_allclose(comp.q[:, 0], q[:, 0] + 0.1 * DEG, rtol=0, atol=2e-11)
    assert comp.ok.tolist() == [True, False]
    assert comp.reasons[1].startswith("target 1: joint 1 (j1) would be at 90.0000 deg")


def test_unreached_reasons_in_each_mode(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    pose = compensate_joints(er20, true, PROGRAM[:1], max_iter=0)
    position = compensate_joints(er20, true, PROGRAM[:1], max_iter=0, match="position")
    L = length_scale(true)
    assert (f"out of reach: no convergence to 1e-06 mm and {1e-6 / L:.3g} rad within 0 "
            "iterations") in pose.reasons[0]  # fmt: skip
    assert " rad" in pose.reasons[0].split("stays")[1]
    assert "out of reach: no convergence to 1e-06 mm within 0 iterations" in position.reasons[0]
    assert " rad" not in position.reasons[0]
    own = compensate_joints(er20, true, PROGRAM[:1], max_iter=0, tol_rad=2e-9)
    assert "1e-06 mm and 2e-09 rad within 0" in own.reasons[0]


def test_rotation_errors_in_each_mode(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    pose = compensate_joints(er20, true, PROGRAM)
    position = compensate_joints(er20, true, PROGRAM, match="position")
    assert pose.match == "pose" and position.match == "position"
    assert np.all(pose.predicted_rotation_error < 1e-8)
    # Matching the point only, the flange ends up turned by about the model's angle errors.
    R_nom = forward(er20, PROGRAM)[:, :3, :3]
    R_pos = forward(true, position.q)[:, :3, :3]
    cos = (np.trace(np.swapaxes(R_nom, 1, 2) @ R_pos, axis1=1, axis2=2) - 1) / 2
    np.testing.assert_allclose(position.predicted_rotation_error, np.arccos(np.clip(cos, -1, 1)),
                               atol=1e-9)  # fmt: skip
    assert np.all(position.predicted_rotation_error > 1e-5)


def _five_joints(robot: Robot) -> Robot:
    return Robot(name="five", alpha=robot.alpha[:5], a=robot.a[:5], theta=robot.theta[:5],
                 d=robot.d[:5], q_min=robot.q_min[:5], q_max=robot.q_max[:5])  # fmt: skip


def test_more_equations_than_joints(er20: Robot) -> None:
    """Five joints and a 6-D pose target: the damped normal equations. A joint-1 offset of the
    calibrated arm is compensated exactly by turning joint 1 back."""
    five = _five_joints(er20)
    calibrated = five.with_errors({"theta[1]": 0.002})
    q = np.radians([[30, 10, 20, 30, 40], [-20, 30, -10, 60, -50]])
    comp = compensate_joints(five, calibrated, q, tol_mm=1e-8)
    assert comp.ok.all(), comp.reasons
    expected = q.copy()
    expected[:, 0] -= 0.002
    np.testing.assert_allclose(comp.q, expected, rtol=0, atol=1e-10)
    assert np.all(comp.iterations >= 1)


def test_iterations_are_counted_one_per_step(er20: Robot) -> None:
    true = er20.with_errors(SEED_ERRORS)
    one = compensate_joints(er20, true, PROGRAM, max_iter=1)
    assert one.iterations.tolist() == [1, 1]
    loose = compensate_joints(er20, true, PROGRAM, tol_mm=1e-2)
    tight = compensate_joints(er20, true, PROGRAM, tol_mm=1e-9)
    assert np.all(tight.iterations > loose.iterations)
    assert np.all(tight.predicted_error <= 1e-9) and np.all(loose.predicted_error <= 1e-2)


def test_an_unreachable_target_stalls_before_the_cap(er20: Robot) -> None:
    """A calibrated arm 700 mm shorter cannot reach the nominal points: past its closest point
    every step is refused and the damping grows tenfold each time, so the row stops once the
    damping passes 1e8, long before 500 iterations."""
    short = er20.with_errors({"a[2]": 700.0})  # a[2] = -782 mm nominally
    comp = compensate_joints(er20, short, PROGRAM, max_iter=500)
    assert not comp.ok.any()
    assert all(r.startswith(f"target {i}: out of reach") for i, r in enumerate(comp.reasons))
    assert np.all(comp.iterations < 500)


def test_positions_keep_their_row_numbers_and_report_each_row(er20: Robot) -> None:
    """Row 0 out of reach (refused in stage 1), row 1 reachable only beyond joint 1's limit
    (refused in stage 2), row 2 fine: every reason names its own row."""
    calibrated = er20.with_errors({"theta[1]": -0.1 * DEG})
    q = np.radians([[90, 10, 20, 30, 40, 10], [30, 10, 20, 30, 40, 10]])
    targets = np.vstack([[9000.0, 0.0, 400.0], tool_points(er20, q)])
    comp = compensate_positions(er20, calibrated, targets, q_start=np.vstack([q[:1], q]))
    assert comp.match == "pose"
    assert comp.ok.tolist() == [False, False, True]
    assert comp.ok.dtype == bool and comp.n_refused == 2
    assert comp.reasons[0].startswith("target 0: out of reach")
    assert comp.reasons[1].startswith("target 1: joint 1 (j1) would be at 90.1000 deg")
    assert comp.reasons[2] == ""
    gap = np.linalg.norm(tool_points(calibrated, comp.q) - targets, axis=1)
    np.testing.assert_allclose(comp.predicted_error, gap, rtol=1e-9, atol=1e-9)
    assert np.all(np.isfinite(comp.predicted_rotation_error))
    assert comp.predicted_rotation_error[2] < 1e-8
    # Every row's singular value is the 6 x n one of the calibrated arm at its configuration.
    again = compensate_joints(er20, calibrated, comp.q, max_iter=0)
    np.testing.assert_allclose(comp.min_singular_value, again.min_singular_value, rtol=1e-12)


def test_q_start_is_checked_by_name(er20: Robot) -> None:
    with pytest.raises(InputError, match="q_start"):
        compensate_positions(er20, er20, np.zeros((2, 3)), q_start=np.zeros((2, 5)))


def test_targets_in_metres_are_named_below_the_share_of_the_reach(er20: Robot) -> None:
    from dataclasses import replace

    from robcal.compensation import METRES_SHARE, check_target_scale
    from robcal.errors import DataError

    reach = length_scale(er20)
    edge = METRES_SHARE * reach
    # one target exactly at the share (along x, so its norm is the value), the rest inside it
    at = np.array([[edge, 0.0, 0.0], [0.5, 0.5, 0.5]])
    check_target_scale(er20, at)
    below = at.copy()
    below[0, 0] = np.nextafter(edge, 0.0)
    with pytest.raises(DataError) as err:
        check_target_scale(er20, below)
    assert str(err.value) == (
        f"every target lies within {below[0, 0]:.4g} mm of the base origin, while {er20.name} "
        f"reaches about {reach:.4g} mm: the positions look like metres; add --length-unit m"
    )
    check_target_scale(er20, np.zeros((2, 3)))  # every target at the origin: no verdict
    check_target_scale(er20, np.zeros((0, 3)))  # no targets: none
    # a robot of at most 100 mm reach is not judged
    small = replace(er20, a=er20.a * 0 + 10.0, d=er20.d * 0, tool=np.array([0.0, 0.0, 40.0]))
    assert length_scale(small) == 100.0
    check_target_scale(small, np.array([[0.1, 0.0, 0.0]]))
    bigger = replace(small, tool=np.array([0.0, 0.0, 40.0 + 1e-9]))
    with pytest.raises(DataError):
        check_target_scale(bigger, np.array([[0.1, 0.0, 0.0]]))


def test_compensate_positions_checks_the_target_scale(er20: Robot) -> None:
    from robcal.errors import DataError

    points = tool_points(er20, PROGRAM) / 1000.0  # the program's targets written in metres
    with pytest.raises(DataError, match="look like metres"):
        compensate_positions(er20, er20, points)


def test_the_fixed_starts_lie_half_way_from_the_middle_to_the_limits(er20: Robot) -> None:
    """Without q_start, stage 1 starts from the middle of the ranges and from the points half-way
    from it to the limits: all up, all down, joints 1, 3, 5 up and 2, 4, 6 down, and the
    reverse."""
    from robcal.compensation import _starts

    lo, hi = er20.q_min, er20.q_max
    mid, up, down = (lo + hi) / 2, (lo + 3 * hi) / 4, (3 * lo + hi) / 4
    odd_joint = np.array([True, False, True, False, True, False])  # joints 1, 3, 5
    expected = [mid, up, down, np.where(odd_joint, up, down), np.where(odd_joint, down, up)]
    np.testing.assert_allclose(_starts(er20), expected, rtol=0, atol=1e-15)


def test_positions_count_both_stages_and_pass_tol_rad_on(er20: Robot) -> None:
    """``iterations`` of compensate_positions is stage 1's (the nominal solution, here from a
    start 0.05 rad off one) plus stage 2's, which is compensate_joints from that solution; an
    explicit ``tol_rad`` reaches stage 2."""
    true = er20.with_errors(SEED_ERRORS)
    targets = tool_points(er20, PROGRAM)
    start = PROGRAM + 0.05
    nominal_only = compensate_positions(er20, er20, targets, q_start=start)
    assert nominal_only.ok.all() and np.all(nominal_only.iterations > 0)
    stage2 = compensate_joints(er20, true, nominal_only.q)
    both = compensate_positions(er20, true, targets, q_start=start)
    assert both.ok.all() and np.all(stage2.iterations > 0)
    np.testing.assert_array_equal(both.iterations, nominal_only.iterations + stage2.iterations)
    np.testing.assert_allclose(both.q, stage2.q, rtol=0, atol=1e-12)
    exact = compensate_positions(er20, true, targets, q_start=nominal_only.q, max_iter=0,
                                 tol_rad=2e-9)  # fmt: skip
    assert "no convergence to 1e-06 mm and 2e-09 rad within 0 iterations" in exact.reasons[0]


def test_a_q_start_of_the_wrong_shape_is_named(er20: Robot) -> None:
    with pytest.raises(InputError, match=r"^q_start has shape \(2, 5\)"):
        compensate_positions(er20, er20, np.zeros((2, 3)), q_start=np.zeros((2, 5)))


def test_positions_a_calibrated_arm_cannot_reach_name_the_default_cap_and_the_labels(
    er20: Robot,
) -> None:
    """The nominal model reaches the targets (stage 1, from its own solutions), an arm 700 mm
    shorter does not: stage 2 gives up, naming the default cap of 50 iterations and each
    target's label."""
    short = er20.with_errors({"a[2]": 700.0})
    targets = tool_points(er20, PROGRAM)
    comp = compensate_positions(er20, short, targets, q_start=PROGRAM, labels=[7, 12])
    assert not comp.ok.any()
    for label, reason in zip((7, 12), comp.reasons, strict=True):
        assert reason.startswith(f"target {label}: out of reach: no convergence to 1e-06 mm")
        assert "rad within 50 iterations" in reason


def test_other_joint_limits_are_another_robot_beyond_a_microradian(er20: Robot) -> None:
    """check_same_robot: a joint limit exactly 1e-6 rad off is the same robot, one a step beyond
    is not, naming the joint, the side and both values in deg."""
    from dataclasses import replace

    from robcal.compensation import check_same_robot

    q_min = er20.q_min.copy()
    q_min[2] = 0.0  # so that 1e-6 is exactly 1e-6 away
    nominal = replace(er20, q_min=q_min)

    def limits(side: str, j: int, value: float) -> Robot:
        edge = (nominal.q_min if side == "min" else nominal.q_max).copy()
        edge[j] = value
        return replace(nominal, name="cal", **{f"q_{side}": edge})  # type: ignore[arg-type]

    check_same_robot(nominal, limits("min", 2, 1e-6))
    for side, j, value in (("min", 2, float(np.nextafter(1e-6, 1.0))),
                           ("max", 4, float(nominal.q_max[4] - 1e-5))):  # fmt: skip
        with pytest.raises(InputError) as err:
            check_same_robot(nominal, limits(side, j, value))
        was = (nominal.q_min if side == "min" else nominal.q_max)[j]
        assert str(err.value) == (
            f"calibrated 'cal' has joint {j + 1} limit {side} {np.degrees(value):.6g} deg, "
            f"nominal 'er20_c10' {np.degrees(was):.6g} deg: the model was not calibrated from "
            "this robot (--nominal)"
        )


def test_a_link_parameter_beyond_50_mm_or_5_deg_is_another_robot(er20: Robot) -> None:
    """check_same_robot: each link block (alpha, a, theta, d, beta) may differ by 50 mm or 5 deg
    exactly; a step more is another robot, named with both values in mm or deg; the base and the
    tool are not compared; of two beyond, the one farthest beyond (by its share) is named."""
    from dataclasses import replace

    from robcal.compensation import SAME_ROBOT_MM, SAME_ROBOT_RAD, check_same_robot

    assert SAME_ROBOT_MM == 50.0 and SAME_ROBOT_RAD == pytest.approx(np.radians(5.0), rel=1e-15)
    names = [p.name for p in er20.parameters() if p.nominal == 0.0]
    zero = {
        b: next(n for n in names if n.startswith(f"{b}[")) for b in ("alpha", "a", "theta", "d")
    }
    zero["beta"] = next(p.name for p in er20.parameters() if p.block == "beta")

    def cal(errors: dict[str, float]) -> Robot:
        return replace(er20.with_errors(errors), name="cal")

    for block, name in zero.items():
        angle = block in ("alpha", "theta", "beta")
        limit, unit, f = (SAME_ROBOT_RAD, "deg", np.degrees(1.0)) if angle else (50.0, "mm", 1.0)
        check_same_robot(er20, cal({name: limit}))
        beyond = float(np.nextafter(limit, np.inf))
        with pytest.raises(InputError) as err:
            check_same_robot(er20, cal({name: beyond}))
        assert str(err.value) == (
            f"calibrated 'cal' has {name} = {beyond * f:.6g} {unit} but nominal 'er20_c10' has 0 "
            f"{unit}, more than any calibration changes: the model was not calibrated from this "
            "robot (name the right one with --nominal)"
        ), block
    check_same_robot(er20, cal({"base.x": 1000.0, "base.rz": 1.0, "tool.z": 500.0}))
    two = cal({zero["a"]: 60.0, zero["theta"]: np.radians(7.5), zero["d"]: -55.0})
    with pytest.raises(InputError, match=rf"has {re.escape(zero['theta'])} = 7.5 deg"):
        check_same_robot(er20, two)  # 1.5 of its limit beats 1.2 and 1.1


def test_another_robots_angle_is_named_in_deg_and_ties_name_the_first(er20: Robot) -> None:
    from dataclasses import replace

    from robcal.compensation import check_same_robot

    tilted = replace(er20.with_errors({"alpha[1]": np.radians(6.0)}), name="cal")
    with pytest.raises(
        InputError, match=r"has alpha\[1\] = 96 deg but nominal 'er20_c10' has 90 deg"
    ):
        check_same_robot(er20, tilted)
    tied = replace(er20.with_errors({"a[0]": 60.0, "d[2]": 60.0}), name="cal")  # both 1.2 x 50
    with pytest.raises(InputError, match=r"has a\[0\] = 60 mm"):  # a before d, as listed
        check_same_robot(er20, tied)


def test_joints_name_the_default_cap_the_labels_and_the_program(er20: Robot) -> None:
    short = er20.with_errors({"a[2]": 700.0})
    comp = compensate_joints(er20, short, PROGRAM, labels=[4, 9])
    for label, reason in zip((4, 9), comp.reasons, strict=True):
        assert reason.startswith(f"target {label}: out of reach: no convergence to 1e-06 mm")
        assert "rad within 50 iterations" in reason
    with pytest.raises(InputError, match=r"^q_program has shape \(2, 5\)"):
        compensate_joints(er20, er20, np.zeros((2, 5)))


def test_no_targets_give_empty_results(er20: Robot) -> None:
    for comp in (compensate_joints(er20, er20, np.zeros((0, 6))),
                 compensate_positions(er20, er20, np.zeros((0, 3)))):  # fmt: skip
        assert comp.q.shape == (0, 6) and comp.reasons == ()
        for field in (comp.predicted_error, comp.ok, comp.iterations, comp.min_singular_value,
                      comp.predicted_rotation_error):  # fmt: skip
            assert field.shape == (0,)


def test_a_flange_turned_about_its_own_axis_is_turned_back(er20: Robot) -> None:
    """A joint-6 offset leaves the tool point (on the joint-6 axis) where it was and turns only
    the flange: the pose mode sees the turn from the start and turns joint 6 back; counts are
    integers."""
    assert np.all(er20.tool[:2] == 0.0)
    turned = er20.with_errors({"theta[6]": 0.002})
    comp = compensate_joints(er20, turned, PROGRAM)
    assert comp.ok.all() and np.all(comp.iterations >= 1)
    assert comp.iterations.dtype.kind == "i"
    expected = PROGRAM.copy()
    expected[:, 5] -= 0.002
    np.testing.assert_allclose(comp.q, expected, rtol=0, atol=1e-10)
    assert np.all(comp.predicted_rotation_error < 1e-9)


def test_rotation_tolerance_exactly_at_the_start_error(er20: Robot) -> None:
    """The rotation residual is the rotation vector of R_target R^T: a tol_rad of exactly the
    largest one at the start is met at once, one step below it is not."""
    from robcal.rotations import rotation_log

    true = er20.with_errors(SEED_ERRORS)
    R_nom, R_cal = forward(er20, PROGRAM)[:, :3, :3], forward(true, PROGRAM)[:, :3, :3]
    turn = np.linalg.norm(rotation_log(R_nom @ np.swapaxes(R_cal, 1, 2)), axis=1)
    row, top = int(np.argmax(turn)), float(turn.max())
    at = compensate_joints(er20, true, PROGRAM, tol_mm=1e3, tol_rad=top)
    assert at.iterations[row] == 0
    below = compensate_joints(er20, true, PROGRAM, tol_mm=1e3, tol_rad=float(np.nextafter(top, 0)))
    assert below.iterations[row] >= 1 and below.predicted_rotation_error[row] < top


@pytest.mark.parametrize(("joint", "side"), [(0, "max"), (1, "min")])
def test_positions_from_a_start_beyond_a_limit_stay_within_it(
    er20: Robot, joint: int, side: str
) -> None:
    """Stage 1 clips its start to the joint limits: a start 0.01 rad beyond one, at which the
    nominal model is exactly on the target, is not kept. (Here the clipped search finds no
    nominal solution within the limits, so the targets are refused as out of reach.)"""
    start = PROGRAM.copy()
    start[:, joint] = er20.q_max[joint] + 0.01 if side == "max" else er20.q_min[joint] - 0.01
    comp = compensate_positions(er20, er20, tool_points(er20, start), q_start=start)
    assert np.all(comp.q >= er20.q_min) and np.all(comp.q <= er20.q_max)
    assert not comp.ok.any()
    assert all(r.startswith(f"target {i}: out of reach: no configuration within the joint limits")
               for i, r in enumerate(comp.reasons))  # fmt: skip


def test_each_rows_errors_after_a_step_are_its_own(er20: Robot) -> None:
    """After one step the two rows are at different distances and turns: each reported error is
    that row's own (the tool-point distance and the flange's rotation angle)."""
    true = er20.with_errors(SEED_ERRORS)
    one = compensate_joints(er20, true, PROGRAM, max_iter=1)
    gap = np.linalg.norm(tool_points(true, one.q) - tool_points(er20, PROGRAM), axis=1)
    np.testing.assert_allclose(one.predicted_error, gap, rtol=1e-9)
    R_nom, R_cal = forward(er20, PROGRAM)[:, :3, :3], forward(true, one.q)[:, :3, :3]
    # |R - I|_F = 2 sqrt(2) sin(angle / 2): accurate at the small angles of a step's end
    rel = np.swapaxes(R_nom, 1, 2) @ R_cal - np.eye(3)
    angle = 2 * np.arcsin(np.linalg.norm(rel, axis=(1, 2)) / (2 * np.sqrt(2)))
    assert angle[0] != pytest.approx(angle[1], rel=0.1)
    np.testing.assert_allclose(one.predicted_rotation_error, angle, rtol=1e-5)


def test_tolerances_exactly_met_after_a_step_stop_there(er20: Robot) -> None:
    """A tolerance equal to the error reached after one step is met by that step: the row stops
    after 1 iteration; a step below needs more."""
    true = er20.with_errors(SEED_ERRORS)
    one = compensate_joints(er20, true, PROGRAM, max_iter=1)
    e_mm, e_rad = float(one.predicted_error[0]), float(one.predicted_rotation_error[0])
    at = compensate_joints(er20, true, PROGRAM[:1], tol_mm=e_mm, tol_rad=1.0, max_iter=5)
    assert at.iterations[0] == 1
    below = compensate_joints(er20, true, PROGRAM[:1], tol_mm=float(np.nextafter(e_mm, 0)),
                              tol_rad=1.0, max_iter=5)  # fmt: skip
    assert below.iterations[0] > 1
    at = compensate_joints(er20, true, PROGRAM[:1], tol_mm=1e3, tol_rad=e_rad, max_iter=5)
    assert at.iterations[0] == 1
