"""Speed of robcal against peer libraries, measured in one run and reported as ratios.

Run from the repository root::

    python benchmarks/bench_speed.py            # full sizes (about a minute on 2 cores)
    python benchmarks/bench_speed.py --quick    # smoke run with small sizes

Shared machines are noisy, so every timing is repeated, the two sides of a comparison are timed
alternately (A, B, A, B, ...) so that both see the same load, and the result is the ratio of the
MEDIAN times. Absolute times are printed only as context. Targets:

1a. ``robcal.kinematics.forward`` on a batch is, per configuration, no slower than a Python loop
    of ``pinocchio.forwardKinematics`` calls on the same robot.
1b. ``forward`` is at least 20x faster per configuration than roboticstoolbox-python's
    ``DHRobot.fkine`` on a trajectory array.
2.  ``tool_point_jacobian`` costs at most 3x ``forward`` on the same batch.
3.  ``levenberg_marquardt`` (analytic Jacobian) solves the seed scenario at least 5x faster than
    ``scipy.optimize.least_squares(method="lm", x_scale="jac")`` with its default finite-difference
    Jacobian, reaching the same cost.

Before timing a peer, the script asserts that it computes the same robot as robcal (flange pose
to 1e-9 mm), so the comparison is between equal work. The script always exits 0; PASS/FAIL is
printed per target. Environment variables (e.g. ``OPENBLAS_CORETYPE``) are reported, not changed.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio
import roboticstoolbox as rtb
import scipy
from numpy.typing import NDArray
from scipy.optimize import least_squares

from robcal.estimators import levenberg_marquardt
from robcal.io import load_robot
from robcal.kinematics import forward, tool_point_jacobian, tool_points
from robcal.measurements.point_distance import PointDistance, fit_anchor
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import SEED_SUBSET, seed_scenario, simulate

FloatArray = NDArray[np.float64]

#: Agreement required between robcal and a peer before the peer is timed (mm).
SAME_ROBOT_TOL_MM = 1e-9


@dataclass(frozen=True)
class Sizes:
    """Problem sizes and repeat counts of one run."""

    n_fk: int  # configurations for robcal forward / Jacobian (target size: 10^5)
    n_pin: int  # configurations in the pinocchio Python loop
    n_rtb: int  # configurations in one roboticstoolbox fkine call
    rep_fast: int  # repeats of the robcal batch calls and the pinocchio loop
    rep_rtb: int  # repeats of the (slow) roboticstoolbox call
    rep_lm: int  # repeats of each least-squares solve


FULL = Sizes(n_fk=100_000, n_pin=100_000, n_rtb=100_000, rep_fast=11, rep_rtb=5, rep_lm=15)
QUICK = Sizes(n_fk=10_000, n_pin=10_000, n_rtb=2_000, rep_fast=5, rep_rtb=3, rep_lm=5)


@dataclass(frozen=True)
class Timing:
    """Repeated wall-clock times of one callable (s)."""

    times: list[float]

    @property
    def median(self) -> float:
        """Median time (s)."""
        return statistics.median(self.times)

    def spread(self) -> str:
        """Minimum and maximum, as a short string in ms."""
        return f"[{1e3 * min(self.times):.2f}, {1e3 * max(self.times):.2f}] ms"


def time_alternating(funcs: list[Callable[[], object]], repeats: list[int]) -> list[Timing]:
    """Time each callable ``repeats[k]`` times, interleaving them round-robin.

    Every callable is run once untimed first (warm-up: imports, caches, allocator). Interleaving
    makes a slow spell on a shared machine hit all sides of a comparison rather than one.
    """
    for f in funcs:
        f()
    times: list[list[float]] = [[] for _ in funcs]
    for round_ in range(max(repeats)):
        for k, f in enumerate(funcs):
            if round_ < repeats[k]:
                t0 = time.perf_counter()
                f()
                times[k].append(time.perf_counter() - t0)
    return [Timing(t) for t in times]


def verdict(ok: bool) -> str:
    """``PASS`` or ``FAIL``."""
    return "PASS" if ok else "FAIL"


def target_line(tag: str, ok: bool, label: str, ratio: float, target: str, note: str) -> None:
    """Print one target's ratio and verdict on an aligned line."""
    print(f"[{tag + ']':<3} {verdict(ok)}  {label:<51} = {ratio:7.2f}x  (target {target}){note}")


# --- peer models of the same robot ------------------------------------------------------------
def _rot_x(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pinocchio_model(robot: Robot) -> pinocchio.Model:
    """A chain of revolute-Z joints with MDH placements, lengths in mm."""
    if np.any(robot.base != 0.0) or np.any(robot.tool != 0.0):
        raise SystemExit("bench_speed assumes a robot with zero base and tool (er20_c10)")
    model = pinocchio.Model()
    parent = 0
    for i in range(robot.n_joints):
        rot_alpha = pinocchio.SE3(_rot_x(robot.alpha[i]), np.zeros(3))
        move_a = pinocchio.SE3(np.eye(3), np.array([robot.a[i], 0.0, 0.0]))
        rot_theta = pinocchio.SE3(_rot_z(robot.theta[i]), np.zeros(3))
        move_d = pinocchio.SE3(np.eye(3), np.array([0.0, 0.0, robot.d[i]]))
        placement = rot_alpha * move_a * rot_theta * move_d
        parent = model.addJoint(parent, pinocchio.JointModelRZ(), placement, f"j{i + 1}")
    return model


def rtb_robot(robot: Robot) -> rtb.DHRobot:
    """The same MDH chain in roboticstoolbox-python, lengths in metres."""
    links = [
        rtb.RevoluteMDH(
            alpha=float(robot.alpha[i]),
            a=float(robot.a[i]) / 1000.0,
            d=float(robot.d[i]) / 1000.0,
            offset=float(robot.theta[i]),
        )
        for i in range(robot.n_joints)
    ]
    return rtb.DHRobot(links, name=robot.name)


def rtb_poses_mm(bot: rtb.DHRobot, q: FloatArray) -> FloatArray:
    """``bot.fkine(q)`` as an (n, 4, 4) array with the translation in mm."""
    T = np.array(bot.fkine(q).A, dtype=np.float64).reshape(-1, 4, 4)
    T[:, :3, 3] *= 1000.0
    return T


# --- the benchmarks ---------------------------------------------------------------------------
def bench_kinematics(robot: Robot, sizes: Sizes) -> list[bool]:
    """Targets 1a, 1b and 2."""
    rng = np.random.default_rng(0)
    n = sizes.n_fk
    q = rng.uniform(robot.q_min, robot.q_max, size=(n, robot.n_joints))
    q_pin = np.ascontiguousarray(q[: sizes.n_pin])
    q_rtb = np.ascontiguousarray(q[: sizes.n_rtb])

    # Same robot? pinocchio's last joint frame and rtb's fkine against robcal's flange pose.
    model = pinocchio_model(robot)
    data = model.createData()
    bot = rtb_robot(robot)
    check = q[:: max(1, n // 7)][:7]
    ref = forward(robot, check)
    pin_err = 0.0
    for k, qk in enumerate(check):
        pinocchio.forwardKinematics(model, data, qk)
        pin_err = max(pin_err, float(np.abs(data.oMi[robot.n_joints].homogeneous - ref[k]).max()))
    rtb_err = float(np.abs(rtb_poses_mm(bot, check) - ref).max())
    assert pin_err < SAME_ROBOT_TOL_MM, f"pinocchio differs from robcal by {pin_err:.3g} mm"
    assert rtb_err < SAME_ROBOT_TOL_MM, f"roboticstoolbox differs from robcal by {rtb_err:.3g} mm"
    print(
        f"same robot: max |pose difference| over {len(check)} configurations: "
        f"pinocchio {pin_err:.1e} mm, roboticstoolbox {rtb_err:.1e} mm "
        f"(tolerance {SAME_ROBOT_TOL_MM:g} mm)"
    )

    def pin_loop() -> None:
        for qk in q_pin:
            pinocchio.forwardKinematics(model, data, qk)

    pin_out = np.empty((sizes.n_pin, 4, 4))

    def pin_loop_collect() -> None:
        for k, qk in enumerate(q_pin):
            pinocchio.forwardKinematics(model, data, qk)
            pin_out[k] = data.oMi[robot.n_joints].homogeneous

    t_fwd, t_jac, t_pin, t_pin_c = time_alternating(
        [
            lambda: forward(robot, q),
            lambda: tool_point_jacobian(robot, q),
            pin_loop,
            pin_loop_collect,
        ],
        [sizes.rep_fast] * 4,
    )
    # The collecting loop really computed the same poses (last timed run).
    assert np.abs(pin_out - forward(robot, q_pin)).max() < SAME_ROBOT_TOL_MM
    (t_rtb,) = time_alternating([lambda: bot.fkine(q_rtb)], [sizes.rep_rtb])

    us = 1e6
    per_fwd = t_fwd.median / n
    per_jac = t_jac.median / n
    per_pin = t_pin.median / sizes.n_pin
    per_pin_c = t_pin_c.median / sizes.n_pin
    per_rtb = t_rtb.median / sizes.n_rtb

    print()
    print(f"{'call':<52} {'n':>7} {'reps':>4} {'median':>10} {'per config':>11}  spread")
    rows = [
        ("robcal forward (batch)", n, t_fwd),
        ("robcal tool_point_jacobian (batch)", n, t_jac),
        ("pinocchio forwardKinematics, Python loop", sizes.n_pin, t_pin),
        ("  same loop + copy oMi[6] into an (n,4,4) array", sizes.n_pin, t_pin_c),
        ("roboticstoolbox DHRobot.fkine(Q) (batch)", sizes.n_rtb, t_rtb),
    ]
    for label, size, t in rows:
        print(
            f"{label:<52} {size:>7} {len(t.times):>4} {1e3 * t.median:>8.2f}ms "
            f"{us * t.median / size:>9.3f}us  {t.spread()}"
        )
    print()

    results: list[bool] = []
    r1a = per_pin / per_fwd
    ok = r1a >= 1.0
    results.append(ok)
    note = "" if sizes.n_pin == n else f" (pinocchio loop over {sizes.n_pin}, per configuration)"
    target_line("1a", ok, "pinocchio loop / robcal forward, per configuration", r1a, ">= 1x", note)
    print(
        f"     context: with the loop also copying each pose out, the ratio is "
        f"{per_pin_c / per_fwd:.2f}x (not the target)"
    )
    r1b = per_rtb / per_fwd
    ok = r1b >= 20.0
    results.append(ok)
    note = "" if sizes.n_rtb == n else f" (fkine on {sizes.n_rtb}, per configuration)"
    target_line("1b", ok, "roboticstoolbox fkine / robcal forward, per config", r1b, ">= 20x", note)
    r2 = per_jac / per_fwd
    ok = r2 <= 3.0
    results.append(ok)
    target_line("2", ok, "robcal tool_point_jacobian / robcal forward", r2, "<= 3x", f" (n={n})")
    return results


def bench_solver(robot: Robot, sizes: Sizes) -> list[bool]:
    """Target 3: robcal's LM against scipy's LM with a finite-difference Jacobian."""
    data = simulate(seed_scenario(robot), np.random.default_rng(0))
    q_id = data.q[data.identify]
    measured_id = data.measured[data.identify]
    anchor_guess = fit_anchor(tool_points(robot, q_id), measured_id)
    problem = Problem(
        robot,
        PointDistance((float(anchor_guess[0]), float(anchor_guess[1]), float(anchor_guess[2]))),
        q_id,
        measured_id,
        SEED_SUBSET,
    )
    x0 = np.zeros(problem.n_free)
    n_calls = [0]

    def counted_residuals(delta: FloatArray) -> FloatArray:
        n_calls[0] += 1
        return problem.residuals(delta)

    def scipy_fd() -> object:
        return least_squares(counted_residuals, x0, method="lm", x_scale="jac")

    t_lm, t_fd = time_alternating(
        [lambda: levenberg_marquardt(problem), scipy_fd], [sizes.rep_lm, sizes.rep_lm]
    )
    est = levenberg_marquardt(problem)
    n_calls[0] = 0
    ref = least_squares(counted_residuals, x0, method="lm", x_scale="jac")
    cost_lm = float(np.sum(problem.residuals(est.delta) ** 2))
    cost_fd = float(np.sum(problem.residuals(ref.x) ** 2))
    rel = abs(cost_lm - cost_fd) / max(cost_lm, cost_fd)
    cost0 = float(np.sum(problem.residuals(x0) ** 2))

    print()
    print(
        f"seed scenario: {problem.n_measurements} distances, {problem.n_free} free parameters, "
        f"start cost {cost0:.6g} mm^2"
    )
    print(
        f"  robcal levenberg_marquardt (analytic J): median {1e3 * t_lm.median:7.2f} ms "
        f"{t_lm.spread()}, {est.iterations} Jacobians, cost {cost_lm:.10g} mm^2"
    )
    print(
        f"  scipy least_squares lm (2-point FD J):   median {1e3 * t_fd.median:7.2f} ms "
        f"{t_fd.spread()}, {n_calls[0]} residual calls, cost {cost_fd:.10g} mm^2"
    )
    worst = int(np.argmax(np.abs(est.delta - ref.x)))
    print(
        f"  relative cost difference {rel:.2e}; largest |delta difference| "
        f"{abs(est.delta[worst] - ref.x[worst]):.2e} {problem.free_units[worst]} "
        f"({problem.free[worst]}, 1-sigma {est.std[worst]:.2e})"
    )
    same = rel < 1e-6
    r3 = t_fd.median / t_lm.median
    ok = r3 >= 5.0 and same
    same_text = f" (same cost: {'yes' if same else 'NO'})"
    target_line("3", ok, "scipy FD-LM / robcal LM on the seed scenario", r3, ">= 5x", same_text)
    return [ok]


def main(argv: list[str] | None = None) -> int:
    """Run every benchmark and print the ratios; always returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else FULL

    print(
        "robcal speed benchmark"
        + (" (QUICK: smaller sizes than the targets name)" if args.quick else "")
    )
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"pinocchio {pinocchio.__version__}, roboticstoolbox {rtb.__version__}"
    )
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs; "
        f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')}"
    )
    print("results are ratios of median times; the two sides are timed alternately")
    print()

    start = time.perf_counter()
    robot = load_robot("er20_c10")
    results = bench_kinematics(robot, sizes)
    results += bench_solver(robot, sizes)
    print()
    print(
        f"{sum(results)}/{len(results)} targets pass "
        f"(benchmark wall time {time.perf_counter() - start:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
