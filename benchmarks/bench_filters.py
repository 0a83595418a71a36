"""Speed of the seed's filters (EKF, RPF, EKF+RPF) and of a full ``robcal study``.

Run: ``python benchmarks/bench_filters.py [--repeats 5] [--skip-study]``. Every timing is
repeated and reported as a median with its spread; each is also given as a ratio to LM on the
same problem, measured in the same run. Targets (issue "EKF, RPF and EKF+RPF"):

- a full RPF run with 2000 particles on 50 distances: <= 2 s (the RPF stage of the hybrid, which
  starts from the EKF's estimate and runs the seed's 10000 iterations);
- a hybrid (EKF then RPF) run: <= 3 s;
- a 20-seed ``robcal study`` (4 noise models x 20 seeds x 7 methods) on 2 cores: <= 3 minutes.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from robcal.estimators import ekf, ekf_rpf, levenberg_marquardt, rpf
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import PointDistance, fit_anchor
from robcal.problems import Problem
from robcal.simulation import SEED_SUBSET, seed_scenario, simulate
from robcal.study import noise_study


def timed(fn: Callable[[], object], repeats: int) -> list[float]:
    """Wall times of ``repeats`` calls (s), after one untimed warm-up call."""
    fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def line(label: str, times: list[float], lm: float, target: float | None) -> None:
    med = statistics.median(times)
    verdict = "" if target is None else ("PASS" if med <= target else "FAIL")
    tgt = "" if target is None else f"target <= {target:g} s"
    print(f"  {label:<44} median {med:8.3f} s  [{min(times):.3f}, {max(times):.3f}]"
          f"  {med / lm:8.0f}x LM  {tgt:<15} {verdict}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-study", action="store_true")
    args = parser.parse_args()
    robot = load_robot("er20_c10")
    problems = []
    for seed in range(args.repeats):
        data = simulate(seed_scenario(robot), np.random.default_rng(seed))
        q, m = data.q[data.identify], data.measured[data.identify]
        anchor = PointDistance(tuple(fit_anchor(tool_points(robot, q), m)))
        problems.append(Problem(robot, anchor, q, m, SEED_SUBSET))
    print(f"seed scenario: 50 distances, 19 free parameters, {args.repeats} data sets")
    lm_times = [t for p in problems for t in timed(lambda p=p: levenberg_marquardt(p), 3)]
    lm = statistics.median(lm_times)
    print(f"  {'LM (reference for the ratios)':<44} median {lm:8.4f} s")
    ekf_times = [timed(lambda p=p: ekf(p), 1)[0] for p in problems]
    line("EKF, 10000 updates", ekf_times, lm, None)
    priors = [ekf(p) for p in problems]
    rpf_times = [
        timed(
            lambda p=p, e=e: rpf(
                p, np.random.default_rng(0), prior_mean=e.delta, prior_cov=e.covariance
            ),
            1,
        )[0]
        for p, e in zip(problems, priors, strict=True)
    ]
    line("RPF, 2000 particles, 10000 iterations", rpf_times, lm, 2.0)
    hybrid_times = [timed(lambda p=p: ekf_rpf(p, np.random.default_rng(0)), 1)[0] for p in problems]
    line("EKF+RPF hybrid", hybrid_times, lm, 3.0)
    resamples = [
        rpf(p, np.random.default_rng(0), prior_mean=e.delta, prior_cov=e.covariance).message
        for p, e in zip(problems, priors, strict=True)
    ]
    print("  RPF runs: " + "; ".join(resamples))
    if not args.skip_study:
        workers = os.cpu_count() or 1
        t = time.perf_counter()
        rows = noise_study(robot, range(20), workers=workers)
        wall = time.perf_counter() - t
        ok = "PASS" if wall <= 180 else "FAIL"
        print(f"  20-seed study, {len(rows)} rows, {workers} workers: {wall:.0f} s"
              f"  target <= 180 s  {ok}  (one run: a single timing)")  # fmt: skip


if __name__ == "__main__":
    main()
