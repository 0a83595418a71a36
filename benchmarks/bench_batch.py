"""``robcal batch`` on 50 simulated campaigns, two broken on purpose (issue 13's target).

Run: ``python benchmarks/bench_batch.py [--campaigns 50] [--poses 40] [--workers N]
[--no-curve] [--keep DIR]``.

The truth: one ER20-C10 (the nominal plus drawn errors, :func:`robcal.simulation.random_errors`)
measured in every campaign at its own poses and noise (uniform +-0.02 mm), three campaigns with
a known drift of one parameter (several posterior sigmas); one file loses its distance column,
one is written in metres. The whole command runs in a fresh process; then it checks, printing
PASS or FAIL for each:

- the campaigns calibrated are exactly the 48 good ones, the two broken ones failed with their
  reasons, the exit status is 1;
- the fleet table's figures are those of each campaign's result.json;
- the calibrated validation RMS against the RMS of the noise actually drawn in each file: out
  of sample, a least-squares fit of p parameters to n random poses leaves about
  sqrt((n - 1) / (n - p - 1)) times the noise (1.6 for 19 parameters and 32 poses per fold), so
  the median ratio must lie within 0.8..1.25 times that and every one below twice it; and every
  campaign below a fifth of its tool-fitted baseline;
- every true drift flagged (campaign and parameter), each move within 3 of its combined sigmas
  of the true change; and the flags on parameters that did not drift no more than the 3-sigma
  rule gives by chance (the binomial 99% quantile of 0.27% of the judged estimates).

Every campaign is validated by 5-fold cross-validation (``--kfold 5``): with a 20% hold-out of
40 poses, 8 validation poses are too few for the verdict's sign test on some campaigns.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import binom

from robcal.io import load_robot
from robcal.report.simulation_files import write_simulation
from robcal.simulation import NoiseModel, campaign_series, random_errors
from robcal.units import from_display

#: The true drifts: campaign index -> (parameter, change in display units: mm or deg).
DRIFTS = {9: ("a[2]", 0.6), 24: ("theta[3]", 0.1), 41: ("d[4]", 0.4)}
#: The broken files: campaign index -> what is wrong and the words its reason must hold.
BROKEN = {17: ("no distance column", "missing column(s) distance"),
          33: ("distances in metres", "--length-unit m")}  # fmt: skip


def write_campaigns(folder: Path, n: int, poses: int) -> dict[str, dict[str, float]]:
    """The campaign files ``campaign_NN.csv``; their true errors (internal units) by stem."""
    robot = load_robot("er20_c10")
    units = {r.name: r.unit for r in robot.parameters()}
    base = random_errors(robot, np.random.default_rng(2026))
    drifts = {k: {p: from_display(v, units[p])} for k, (p, v) in DRIFTS.items() if k < n}
    series = campaign_series(robot, base, n, poses, seed=1000, drifts=drifts,
                             noise=NoiseModel("uniform", 0.02))  # fmt: skip
    truth = {}
    sims = folder / "sims"
    for k, (sim, errs) in enumerate(series):
        data, _, _ = write_simulation(sim, errs, sims / f"c{k}")
        path = folder / f"campaign_{k:02d}.csv"
        shutil.copyfile(data, path)
        truth[path.stem] = errs
    for k, (what, _) in BROKEN.items():
        if k >= n:
            continue
        path = folder / f"campaign_{k:02d}.csv"
        df = pd.read_csv(path)
        if what == "no distance column":
            df = df.drop(columns=["distance"])
        else:
            df["distance"] /= 1000.0
        df.to_csv(path, index=False)
    return truth


def check(name: str, ok: bool, detail: str) -> bool:
    print(f"{'PASS' if ok else 'FAIL'}  {name}: {detail}")
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--campaigns", type=int, default=50)
    parser.add_argument("--poses", type=int, default=40)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--kfold", type=int, default=5)
    parser.add_argument("--no-curve", action="store_true")
    parser.add_argument("--keep", type=Path, default=None, help="Keep the files in this folder.")
    args = parser.parse_args()
    tmp = tempfile.mkdtemp(prefix="bench-batch-") if args.keep is None else str(args.keep)
    folder = Path(tmp)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    truth = write_campaigns(folder, args.campaigns, args.poses)
    print(f"wrote {len(truth)} campaigns of {args.poses} poses in {time.perf_counter() - t0:.1f} s")
    out = folder / "fleet"
    cmd = [sys.executable, "-m", "robcal.cli", "batch", "--robot", "er20_c10",
           "--data", str(folder / "campaign_*.csv"), "--out", str(out)]  # fmt: skip
    if args.kfold:
        cmd += ["--kfold", str(args.kfold)]
    if args.workers:
        cmd += ["--workers", str(args.workers)]
    if args.no_curve:
        cmd.append("--no-curve")
    print("command:", " ".join(cmd))
    t = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    print(run.stdout[-3000:])
    results = [check_all(out, folder, truth, run.returncode, args.campaigns)]
    print(f"wall time of robcal batch: {wall:.1f} s for {args.campaigns} campaigns "
          f"({wall / args.campaigns:.2f} s each)")  # fmt: skip
    if args.keep is None:
        shutil.rmtree(folder, ignore_errors=True)
    print("ALL PASS" if all(results) else "SOME FAILED")


def check_all(out: Path, folder: Path, truth: dict[str, dict[str, float]], code: int,
              n: int) -> bool:  # fmt: skip
    with (out / "fleet.csv").open() as f:
        rows = {r["folder"]: r for r in csv.DictReader(f)}
    broken = {f"campaign_{k:02d}": words for k, (_, words) in BROKEN.items() if k < n}
    good = [s for s in truth if s not in broken]
    ok = [s for s, r in rows.items() if r["status"] == "ok"]
    passed = [check("calibrated", sorted(ok) == sorted(good),
                    f"{len(ok)} of {len(rows)} ok (expected {len(good)})")]  # fmt: skip
    reasons = {s: rows[s]["reason"] for s in broken}
    passed.append(check("broken files reported",
                        all(rows[s]["status"] == "failed" and w in reasons[s]
                            for s, w in broken.items()),
                        "; ".join(f"{s}: {reasons[s]}" for s in broken)))  # fmt: skip
    passed.append(check("exit status", code == 1, f"{code} (expected 1)"))
    same = all(
        math.isclose(float(rows[s]["after_rms_mm"]), json.loads(
            (out / s / "result.json").read_text())["validation"]["after"]["rms"], rel_tol=1e-5)
        for s in ok
    )  # fmt: skip
    passed.append(check("fleet table against result.json", same, f"{len(ok)} campaigns"))
    first = json.loads((out / ok[0] / "result.json").read_text())
    n_fit = first["n_poses"] * (1 - 1 / 5)  # poses per fold's fit (--kfold 5)
    p = len(first["parameters"])
    expect = math.sqrt((n_fit - 1) / (n_fit - p - 1))
    ratios, gains = [], []
    for s in good:
        df = pd.read_csv(folder / f"{s}.csv")
        noise = float(np.sqrt(np.mean((df["distance"] - df["true_distance"]) ** 2)))
        ratios.append(float(rows[s]["after_rms_mm"]) / noise)
        gains.append(float(rows[s]["tool_rms_mm"]) / float(rows[s]["after_rms_mm"]))
    passed.append(check("after-RMS against the drawn noise",
                        0.8 * expect < float(np.median(ratios)) < 1.25 * expect
                        and max(ratios) < 2 * expect,
                        f"calibrated RMS / noise RMS from {min(ratios):.2f} to {max(ratios):.2f} "
                        f"(median {np.median(ratios):.2f}; expected {expect:.2f})"))  # fmt: skip
    spread = f"baseline / calibrated from {min(gains):.1f} to {max(gains):.1f}"
    passed.append(check("after-RMS against the tool-fitted baseline", min(gains) > 5.0, spread))
    passed.append(check_drift(out, n))
    return all(passed)


def check_drift(out: Path, n: int) -> bool:
    with (out / "fleet_parameters.csv").open() as f:
        params = list(csv.DictReader(f))
    expected = {(f"campaign_{k:02d}", p) for k, (p, _) in DRIFTS.items() if k < n}
    flagged = {(r["campaign"], r["parameter"]): r for r in params if r["drifted"] == "yes"}
    sizes = []
    close = True
    for k, (p, change) in DRIFTS.items():
        r = flagged.get((f"campaign_{k:02d}", p))
        if r is None:
            continue
        sigma = float(r["move"]) / float(r["sigmas"])
        close &= abs(float(r["move"]) - change) < 3 * abs(sigma)
        sizes.append(f"{p} in campaign_{k:02d}: {float(r['move']):+.4g} (true {change:+g}, "
                     f"{abs(float(r['sigmas'])):.1f} sigma)")  # fmt: skip
    judged = sum(r["drifted"] in ("yes", "no") for r in params)
    extra = sorted(set(flagged) - expected)
    found = check(
        "drift found",
        expected <= set(flagged) and close,
        f"{len(expected & set(flagged))} of {len(expected)}: {'; '.join(sizes)}",
    )
    chance = int(binom.ppf(0.99, judged, 0.0027))
    false = check("drift flags where nothing drifted", len(extra) <= chance,
                  f"{len(extra)} of {judged} judged estimates (chance at 3 sigma: "
                  f"{judged * 0.0027:.1f}, 99% quantile {chance}): {extra}")  # fmt: skip
    return found and false


if __name__ == "__main__":
    main()
