"""Time ``calibrate --explain`` (:func:`robcal.explain.explain`) on a long draw-wire campaign,
against the same candidates run as separate ``calibrate`` runs in the same session.

Run from the repository root::

    python benchmarks/bench_explain.py                  # 100,000 rows, 3 repeats
    python benchmarks/bench_explain.py --rows 20000     # a shared or slow machine
    python benchmarks/bench_explain.py --quick          # a smoke run (2,000 rows, 1 repeat)

The campaign: the paper's simulated ER20-C10 (Table 2 errors, +-0.02 mm uniform noise, its
joint ranges), one draw-wire station, poses drawn at random (so a latency is not offered;
harmonics, backlash, the sensor's quadratic term and the pulley are), drawn before the clock
starts. Both paths use ``CalibrationOptions(curve=False)`` (no prior-strength curve):

- explain: ``explain(robot, data, options)``: the base calibration, then blocked 5-fold
  validation and one fit on every pose for the base and each offered candidate, the checks once;
- separate: ``calibrate`` with the base options (what is written), then ``calibrate`` with
  ``split="blocked", kfold=5`` for the base and for each candidate the explanation offered
  (extras added alone): the same figures, each run doing its own checks, screening,
  baselines and trust.

Timings are medians over ``--repeats`` (the two paths alternate, so both see the same load);
the machine is shared, so read the ratio first. Target (issue 23): ``--explain`` on 100,000
rows within 60 s on 2 cores.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np


def _distances(n: int, seed: int = 0):  # type: ignore[no-untyped-def]
    from robcal.io import load_robot
    from robcal.io.dataset import ColumnMap, Dataset
    from robcal.simulation import sample_configurations, seed_scenario, true_distances

    robot = load_robot("er20_c10")
    scenario = seed_scenario(robot)
    rng = np.random.default_rng(seed)
    q = sample_configurations(rng, scenario.joint_ranges, n)
    d = true_distances(scenario, q) + rng.uniform(-0.02, 0.02, n)
    cmap = ColumnMap(joints=tuple(f"j{i}" for i in range(1, 7)))
    rows = np.arange(2, n + 2)
    return robot, Dataset("sim.csv", q, d, np.zeros(n, dtype=np.intp), ("A",), rows, cmap)


def main() -> None:
    from robcal.calibration import CalibrationOptions, calibrate
    from robcal.explain import explain

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    n, repeats = (2_000, 1) if args.quick else (args.rows, args.repeats)
    robot, data = _distances(n)
    options = CalibrationOptions(curve=False)
    explain(robot, _distances(300)[1], options)  # compile the kernels, import everything
    times: dict[str, list[float]] = {"explain": [], "separate": []}
    offered: list[tuple[str, ...]] = []
    names: list[str] = []
    for _ in range(repeats):
        t = time.perf_counter()
        got = explain(robot, data, options)
        times["explain"].append(time.perf_counter() - t)
        offered = [e.extras for e in got.entries if e.blocked_validation_rms is not None]
        names = [e.name for e in got.entries if e.blocked_validation_rms is not None]
        t = time.perf_counter()
        calibrate(robot, data, options)
        blocked = replace(options, split="blocked", kfold=5)
        for extras in [(), *offered]:
            calibrate(robot, data, replace(blocked, extras=options.extras + extras))
        times["separate"].append(time.perf_counter() - t)
    explain_s = statistics.median(times["explain"])
    separate_s = statistics.median(times["separate"])
    print(f"{n:,} draw-wire rows, {len(offered)} candidates offered "
          f"({', '.join(names)}), {repeats} repeat(s)")  # fmt: skip
    print(f"  explain:  median {explain_s:.1f} s "
          f"({', '.join(f'{t:.1f}' for t in times['explain'])})")  # fmt: skip
    print(f"  separate: median {separate_s:.1f} s "
          f"({', '.join(f'{t:.1f}' for t in times['separate'])})")  # fmt: skip
    print(f"  ratio separate / explain: {separate_s / explain_s:.2f}")
    print(f"  explain found: {got.command() or 'nothing'}; base blocked validation RMS "
          f"{got.base_rms:.4f} mm")  # fmt: skip


if __name__ == "__main__":
    main()
