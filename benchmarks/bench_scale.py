"""Time ``calibrate()`` on long campaigns: the streamed fits beside the dense ones, same run.

Run from the repository root::

    python benchmarks/bench_scale.py                      # 1e3 .. 1e6 readings, dense to 1e5
    python benchmarks/bench_scale.py --dense-max 1000000  # the dense path at 1e6 too (~2 min)
    python benchmarks/bench_scale.py --quick              # a smoke run

What is timed: ``robcal.calibration.calibrate`` with its defaults (MAP fit, 20% random
hold-out, prior-strength curve, trust) on the paper's simulated ER20-C10 (Table 2 errors,
+-0.02 mm uniform noise, its joint ranges), once with ``solver="streamed"`` (the default) and
once with ``solver="dense"`` (every earlier release). Tracker positions (three readings per
pose, the same robot, a tracker 1.5 m away, 0.02 mm Gaussian noise) are timed streamed only.
The whole command on a Parquet file, report included, is timed with ``robcal calibrate``.

Each measurement runs in a fresh process, so its peak memory (``ru_maxrss``: the whole
process, the data included) is its own; the data are drawn before the clock starts. Timings are
medians over ``--repeats`` (the two paths alternate, so both see the same load); the machine is
shared, so read the ratios first. Targets (issue 13): 1e6 distances under 10 s and 1 GB, 1e6
tracker positions under 30 s and 2 GB, the streamed estimate equal to the dense one to 1e-6 mm
in validation RMS at 1e5, the CLI on a 1e6-row Parquet file under 20 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()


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


def _positions(n: int, seed: int = 1):  # type: ignore[no-untyped-def]
    from robcal.io import load_robot
    from robcal.io.dataset import ColumnMap, Dataset
    from robcal.kinematics import tool_points
    from robcal.simulation import SEED_ERRORS, sample_configurations, seed_scenario

    robot = load_robot("er20_c10")
    rng = np.random.default_rng(seed)
    true = robot.with_errors(dict(SEED_ERRORS))
    q = sample_configurations(rng, seed_scenario(robot).joint_ranges, n)
    p = tool_points(true, q) + np.array([1500.0, -300.0, 200.0]) + rng.normal(0, 0.02, (n, 3))
    cmap = ColumnMap(joints=tuple(f"j{i}" for i in range(1, 7)), position=("x", "y", "z"))
    rows = np.arange(2, n + 2)
    return robot, Dataset("tracker.csv", q, np.zeros(0), np.zeros(n, dtype=np.intp), ("",), rows,
                          cmap, positions=p)  # fmt: skip


def child(kind: str, n: int, solver: str) -> None:
    """One measurement in this process: print a JSON line."""
    from robcal.calibration import CalibrationOptions, calibrate

    robot, data = _distances(n) if kind == "distance" else _positions(n)
    calibrate(robot, _distances(200)[1] if kind == "distance" else _positions(200)[1])  # compile
    t = time.perf_counter()
    res = calibrate(robot, data, CalibrationOptions(solver=solver))
    wall = time.perf_counter() - t
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(json.dumps({"wall": wall, "peak_gb": peak_gb, "rms": res.validation.stats_after.rms,
                      "delta": res.estimate.delta.tolist()}))  # fmt: skip


def _run(kind: str, n: int, solver: str, one_thread: bool = False) -> dict[str, object]:
    env = dict(os.environ)
    if one_thread:
        env.update({k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")})
    out = subprocess.run([sys.executable, str(HERE), "--child", kind, str(n), solver],
                         check=True, capture_output=True, text=True, env=env)  # fmt: skip
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def _median(runs: list[dict[str, object]], key: str) -> float:
    return float(statistics.median(float(r[key]) for r in runs))  # type: ignore[arg-type]


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def distances(sizes: list[int], dense_max: int, repeats: int) -> None:
    print("distances (ER20-C10, the paper's scenario), calibrate() with its defaults; dense: as")
    print("every earlier release, and with BLAS on one thread (the streamed path holds BLAS to one")
    print("thread itself, so the last ratio is the algorithm's share of the gain):")
    print(f"{'readings':>9} {'dense s':>8} {'dense 1t':>8} {'streamed s':>10} {'ratio':>6} "
          f"{'ratio 1t':>8} {'dense GB':>8} {'streamed GB':>11} {'|d RMS| mm':>11}")  # fmt: skip
    for n in sizes:
        dense, dense1, streamed = [], [], []
        for _ in range(repeats):
            if n <= dense_max:
                dense.append(_run("distance", n, "dense"))
                dense1.append(_run("distance", n, "dense", one_thread=True))
            streamed.append(_run("distance", n, "streamed"))
        s_wall, s_gb = _median(streamed, "wall"), _median(streamed, "peak_gb")
        if dense:
            d_wall, d_gb = _median(dense, "wall"), _median(dense, "peak_gb")
            d1 = _median(dense1, "wall")
            gap = abs(float(dense[0]["rms"]) - float(streamed[0]["rms"]))  # type: ignore[arg-type]
            print(f"{n:>9} {d_wall:>8.2f} {d1:>8.2f} {s_wall:>10.2f} {d_wall / s_wall:>6.1f} "
                  f"{d1 / s_wall:>8.1f} {d_gb:>8.2f} {s_gb:>11.2f} {gap:>11.2e}")  # fmt: skip
            if n == 100_000:
                print(f"  1e5: streamed validation RMS within 1e-6 mm of dense: "
                      f"{_verdict(gap <= 1e-6)} ({gap:.2e} mm)")  # fmt: skip
        else:
            print(f"{n:>9} {'-':>8} {'-':>8} {s_wall:>10.2f} {'-':>6} {'-':>8} {'-':>8} "
                  f"{s_gb:>11.2f} {'-':>11}")  # fmt: skip
        if n == 1_000_000:
            print(f"  1e6 distances: {s_wall:.2f} s (target < 10 s) {_verdict(s_wall < 10)}, "
                  f"{s_gb:.2f} GB (target < 1 GB) {_verdict(s_gb < 1)}")  # fmt: skip


def positions(n: int, repeats: int) -> None:
    runs = [_run("position", n, "streamed") for _ in range(repeats)]
    wall, gb = _median(runs, "wall"), _median(runs, "peak_gb")
    print(f"tracker positions: {n} poses ({3 * n} readings), streamed: {wall:.2f} s, {gb:.2f} GB"
          + (f"  targets < 30 s {_verdict(wall < 30)}, < 2 GB {_verdict(gb < 2)}"
             if n == 1_000_000 else ""))  # fmt: skip


def command(n: int, repeats: int) -> None:
    import pandas as pd

    _, data = _distances(n)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "campaign.parquet"
        frame = pd.DataFrame({f"j{i + 1}": np.degrees(data.q[:, i]) for i in range(6)})
        frame["distance"] = data.distance
        frame.to_parquet(path)
        robcal = Path(sys.executable).parent / "robcal"
        times = []
        for k in range(repeats):
            t = time.perf_counter()
            subprocess.run([str(robcal), "calibrate", "--robot", "er20_c10", "--data", str(path),
                            "--out", str(Path(tmp) / f"out{k}")], check=True,
                           capture_output=True)  # fmt: skip
            times.append(time.perf_counter() - t)
    med = statistics.median(times)
    print(f"robcal calibrate on a {n}-row Parquet file, report included: median {med:.2f} s "
          f"[{min(times):.2f}, {max(times):.2f}] over {repeats}"
          + (f"  target < 20 s {_verdict(med < 20)}" if n == 1_000_000 else ""))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--sizes", default="1000,10000,100000,1000000")
    parser.add_argument("--dense-max", type=int, default=100_000,
                        help="largest size the dense path is timed at")  # fmt: skip
    parser.add_argument("--positions", type=int, default=1_000_000)
    parser.add_argument("--cli", type=int, default=1_000_000, help="rows of the Parquet file")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), args.child[2])
        return
    if args.quick:
        args.sizes, args.positions, args.cli, args.repeats = "1000,10000", 10_000, 10_000, 1
    distances([int(float(s)) for s in args.sizes.split(",")], args.dense_max, args.repeats)
    positions(args.positions, args.repeats)
    command(args.cli, args.repeats)


if __name__ == "__main__":
    main()
