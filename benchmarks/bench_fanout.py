"""``robcal study`` on one worker and on two: wall time and identical results.

Run: ``python benchmarks/bench_fanout.py [--seeds 200] [--repeats 3]``.

The work is what ``robcal study --seeds N`` does (every method, every noise model, 50 poses),
run by :func:`robcal.study.noise_study` three ways, each ``--repeats`` times:

- ``here``: one worker, in this process, no cluster (what ``--workers 1`` does);
- ``cluster-1``: an embedded dask cluster of one worker process (its start included: what a
  one-core machine would pay for the cluster);
- ``cluster-2``: an embedded dask cluster of two worker processes (``--workers 2``).

It prints the median wall time of each, the ratios ``here / cluster-2`` and ``cluster-1 /
cluster-2`` (the issue's target: two workers at least 1.7x faster than one), and checks that
every row but the wall times is identical across the three.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

from robcal import fanout
from robcal.io import load_robot
from robcal.study import StudyRow, noise_study


def _rows(seeds: int, workers: int, scheduler: str | None = None) -> list[StudyRow]:
    rows = noise_study(load_robot("er20_c10"), range(seeds), workers=workers, scheduler=scheduler)
    return [replace(r, wall_s=0.0) for r in rows]


def _cluster_of_one(seeds: int) -> list[StudyRow]:
    with fanout.local_cluster(1) as address:
        return _rows(seeds, 1, address)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    ways = {
        "here": lambda: _rows(args.seeds, 1),
        "cluster-1": lambda: _cluster_of_one(args.seeds),
        "cluster-2": lambda: _rows(args.seeds, 2),
    }
    walls: dict[str, list[float]] = {k: [] for k in ways}
    results: dict[str, list[StudyRow]] = {}
    for _ in range(args.repeats):
        for name, fn in ways.items():  # interleaved, so that a noisy spell hits all three
            t = time.perf_counter()
            results[name] = fn()
            walls[name].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"robcal study --seeds {args.seeds}: {len(results['here'])} rows, "
          f"median of {args.repeats} runs")  # fmt: skip
    for name in ways:
        runs = ", ".join(f"{w:.1f}" for w in walls[name])
        print(f"  {name:10s} {med[name]:8.1f} s   ({runs})")
    print(f"  speed-up of 2 workers over 1 in-process:  {med['here'] / med['cluster-2']:.2f}x")
    print(f"  speed-up of 2 workers over a 1-worker cluster: "
          f"{med['cluster-1'] / med['cluster-2']:.2f}x (target: at least 1.7x)")  # fmt: skip
    same = results["here"] == results["cluster-1"] == results["cluster-2"]
    print(f"  identical rows (wall times apart): {'yes' if same else 'NO'}")
    if not same:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
