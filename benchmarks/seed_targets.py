"""The foundation issue's accuracy targets as medians over 20 seeds of the seed's study.

Run: ``python benchmarks/seed_targets.py [--seeds 20]``. For each seed it runs the study with the
seed's eq. 28 subset and with robcal's automatic subset, and prints per-seed figures, then the
medians against the targets. Accuracy only; speed is in ``bench_speed.py``.
"""

from __future__ import annotations

import argparse

import numpy as np

from robcal.io import load_robot
from robcal.simulation import SEED_ERRORS
from robcal.study import run_seed_study


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    robot = load_robot("er20_c10")
    rows = []
    print(f"{'seed':>4} {'rank':>4} {'LM meas':>8} {'LM true':>8} {'LS true':>8} "
          f"{'max|z|':>7} {'auto fresh':>10}")  # fmt: skip
    for seed in range(args.seeds):
        res = run_seed_study(robot, seed=seed, subset="seed")
        auto = run_seed_study(robot, seed=seed, subset="auto", methods=("lm",))
        z = max(abs(p.z) for p in res.parameters if p.name in SEED_ERRORS)
        row = (
            res.report.rank,
            res.methods["lm"].validation_measured.rms,
            res.methods["lm"].validation_true.rms,
            res.methods["ls"].validation_true.rms,
            z,
            auto.methods["lm"].fresh_true.rms,
        )
        rows.append(row)
        print(f"{seed:>4} {row[0]:>4} {row[1]:>8.4f} {row[2]:>8.4f} {row[3]:>8.4f} "
              f"{row[4]:>7.2f} {row[5]:>10.4f}")  # fmt: skip
    a = np.array(rows, dtype=float)
    med = np.median(a, axis=0)
    n_z = int(np.sum(a[:, 4] <= 4.0))
    print()
    print(f"median over {args.seeds} seeds (mm):")
    checks = [
        ("rank", med[0], med[0] == 19, "== 19"),
        ("LM validation RMS vs measured", med[1], med[1] <= 0.015, "<= 0.015"),
        ("LM validation RMS vs true", med[2], med[2] <= 0.010, "<= 0.010"),
        ("LS validation RMS vs true (the seed's 'LS')", med[3], True, "(reported)"),
        ("auto subset, 1000 fresh poses RMS vs true", med[5], med[5] <= 0.010, "<= 0.010"),
    ]
    for label, value, ok, target in checks:
        print(f"  {label:<46} {value:8.4f}  target {target:<9} {'PASS' if ok else 'FAIL'}")
    print(f"  seeds with every Table 2 error within 4 std   {n_z}/{args.seeds}"
          f"  (median max|z| {med[4]:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
