"""Time ``robcal calibrate`` on a 1,000-row file, report included (target: under 30 s).

Run: ``python benchmarks/bench_calibrate.py [--rows 1000] [--repeats 3]``. The file is written by
``robcal simulate``; each repeat runs the whole command in a fresh process (start-up, reading,
checks, identification, validation, plots, HTML), and the median is reported with the spread.
The same calibration in-process, without start-up and plots, is timed too, to show where the
time goes.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robcal.calibration import calibrate
from robcal.io import load_robot, read_dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rows", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    robcal = [sys.executable, "-m", "robcal.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        sim = Path(tmp) / "sim"
        subprocess.run([*robcal, "simulate", "--poses", str(args.rows), "--out", str(sim)],
                       check=True, capture_output=True)  # fmt: skip
        times = []
        for k in range(args.repeats):
            t = time.perf_counter()
            out = str(Path(tmp) / f"o{k}")
            subprocess.run([*robcal, "calibrate", "--robot", "er20_c10", "--data",
                            str(sim / "data.csv"), "--method", "lm", "--out", out],
                           check=True, capture_output=True)  # fmt: skip
            times.append(time.perf_counter() - t)
        data = read_dataset(sim / "data.csv", 6)
        robot = load_robot("er20_c10")
        t = time.perf_counter()
        calibrate(robot, data)
        core = time.perf_counter() - t
    med = statistics.median(times)
    print(f"robcal calibrate, {args.rows} rows, LM, report included: median {med:.2f} s "
          f"[{min(times):.2f}, {max(times):.2f}] over {args.repeats} runs  target < 30 s  "
          f"{'PASS' if med < 30 else 'FAIL'}")  # fmt: skip
    print(f"  of which calibrate() in-process (checks, fit, validation): {core:.2f} s "
          f"({100 * core / med:.0f}% of the command)")  # fmt: skip


if __name__ == "__main__":
    main()
