"""Contact calibrations (issue 25): simulated planes and sockets, and the MUKCa Panda data.

Run: ``python benchmarks/bench_contact.py [--seeds 20] [--data DIR]``.

1. Simulated ER20-C10 with the paper's Table 2 errors (:func:`robcal.contact_study.
   run_contact_study`): 3 planes of different orientations, then 2 sockets 300 mm apart with
   that distance known; 300 poses each, the first 150 identify, the last 150 validate, uniform
   +-0.02 mm contact noise (std 0.0115 mm). Targets: validation RMS <= 0.016 mm on every seed,
   and the identified parameters within 3 sigma of the truth (as the identified subset
   expresses it). With 25 parameters a seed has all of them within 3 sigma with probability
   0.9973^25 = 0.93 even for a perfect estimator, so the benchmark counts the seeds where all
   are (printed) but judges the number of estimates outside 3 sigma against the binomial 99%
   quantile of chance. Also printed: the median fit time.
2. The MUKCa Panda (``../shared/datasets/mukca_panda_2``, MIT): calibrated on ``front_center``
   (two sockets 50 mm apart), the arm then fixed and each other placement's sockets
   re-identified as the mean ball centre of their poses; the figure is the mean distance of the
   ball centres from their socket's mean, for the nominal URDF, the upstream tool's calibrated
   URDF and robcal (plain LM, and the MAP fit with the default tolerances), with robcal's
   analysis-and-fit time (median of 5).
3. The same through ``robcal calibrate``'s stages (the one-part campaign ``--instrument
   plane|fixed-point --data`` makes, or a campaign file): ``robcal simulate`` files of 150
   contacts, 120 identify and 30 validate (the default hold-out), every seed's validation RMS
   per reading (a socket's error length over sqrt(3)); and the Panda campaign ``front_center``
   (use: identify, A-B: 50) with every other placement ``use: validate`` (a placement of its
   own: sockets re-identified under each model), ``--tolerance theta[4]=1.5`` (joint 4's offset
   moves 1.27 deg, beyond its default 0.3 deg, as upstream's does).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats

from robcal.contact_study import calibrate_contact, run_contact_study, socket_spread
from robcal.io import load_robot, robot_from_urdf
from robcal.problems import fixed_point_problem

DATA = Path(__file__).resolve().parents[2] / "shared" / "datasets" / "mukca_panda_2"


def simulated(seeds: int) -> bool:
    nominal = load_robot("er20_c10")
    ok = True
    for kind in ("planes", "sockets"):
        rows = [run_contact_study(nominal, kind, seed) for seed in range(seeds)]
        val = [r.validation_rms for r in rows]
        within = [bool(np.all(np.abs(r.z) <= 3.0)) for r in rows]
        share = np.mean(np.concatenate([np.abs(r.z) <= 3.0 for r in rows]))
        worst = max(rows, key=lambda r: float(np.abs(r.z).max()))
        held = rows[0].held[0] if rows[0].held else "none (the known distance fixes the scale)"
        print(f"\n{kind}: {len(rows[0].names)} parameters identified, held for scale: {held}")
        before = statistics.median(r.before_rms for r in rows)
        print(f"  before (nominal): median validation RMS {before:.4f} mm")
        print(f"  validation RMS: median {statistics.median(val):.4f}, max {max(val):.4f} mm; "
              f"<= 0.016 on {sum(v <= 0.016 for v in val)} of {len(rows)} seeds")  # fmt: skip
        print(f"  all parameters within 3 sigma on {sum(within)} of {len(rows)} seeds; "
              f"{share:.4f} of all estimates (worst |z| {np.abs(worst.z).max():.2f}, "
              f"{worst.names[int(np.argmax(np.abs(worst.z)))]}, seed {worst.seed})")  # fmt: skip
        print(f"  fit time: median {statistics.median(r.wall_s for r in rows) * 1e3:.0f} ms")
        outside = int(sum(np.sum(np.abs(r.z) > 3.0) for r in rows))
        n_est = int(sum(r.z.size for r in rows))
        bound = int(scipy.stats.binom.ppf(0.99, n_est, 1.0 - 0.9973))
        expected = 0.9973 ** rows[0].z.size * len(rows)
        print(f"  {outside} of {n_est} estimates outside 3 sigma; chance alone gives up to "
              f"{bound} (binomial 99%), and all of a seed's {rows[0].z.size} within 3 sigma on "
              f"{expected:.1f} of {len(rows)} seeds on average")  # fmt: skip
        passed = max(val) <= 0.016 and outside <= bound
        print(f"  {'PASS' if passed else 'FAIL'}: noise floor on every seed, 3 sigma as by chance")
        ok = ok and passed
    return ok


def _placement(data: Path, name: str) -> tuple[np.ndarray, list[str]]:
    df = pd.read_csv(data / f"panda_2_{name}.csv")
    return df[[f"j{i}" for i in range(1, 8)]].to_numpy(), df["point"].astype(str).tolist()


def panda(data: Path) -> None:
    nominal = robot_from_urdf(data / "panda.urdf")
    upstream = robot_from_urdf(data / "panda_mukca_calibrated.urdf")
    q, labels = _placement(data, "front_center")
    times, fit = [], None
    for _ in range(5):
        problem = fixed_point_problem(nominal, q, labels, (), distances={("A", "B"): 50.0},
                                      sigma=0.1)  # fmt: skip
        start = time.perf_counter()
        fit = calibrate_contact(problem)
        times.append(time.perf_counter() - start)
    assert fit is not None
    prior = calibrate_contact(fixed_point_problem(nominal, q, labels, (),
                                                  distances={("A", "B"): 50.0}, sigma=0.1),
                              prior=1.0)  # fmt: skip
    names = sorted(p.name[len("panda_2_") : -4] for p in data.glob("panda_2_*.csv"))
    print(f"\nMUKCa Panda: {len(fit.report.chosen)} parameters identified on front_center, "
          f"RMS {fit.rms:.3f} mm per coordinate; fit {statistics.median(times) * 1e3:.0f} ms "
          f"(median of 5)")  # fmt: skip
    print("  mean distance to the socket mean (mm)")
    print(f"  {'placement':14s} {'nominal':>8s} {'upstream':>9s} {'robcal':>7s} {'MAP':>7s}")
    others: dict[str, list[float]] = {"nominal": [], "upstream": [], "robcal": [], "MAP": []}
    for name in names:
        qq, ll = _placement(data, name)
        figs = {k: socket_spread(r, qq, ll) for k, r in
                (("nominal", nominal), ("upstream", upstream), ("robcal", fit.robot),
                 ("MAP", prior.robot))}  # fmt: skip
        if name != "front_center":
            for k, v in figs.items():
                others[k].append(v)
        mark = "  (training)" if name == "front_center" else ""
        print(f"  {name:14s} {figs['nominal']:8.3f} {figs['upstream']:9.3f} "
              f"{figs['robcal']:7.3f} {figs['MAP']:7.3f}{mark}")  # fmt: skip
    mean = {k: float(np.mean(v)) for k, v in others.items()}
    ratio = mean["robcal"] / mean["upstream"]
    print(f"  {'others, mean':14s} {mean['nominal']:8.3f} {mean['upstream']:9.3f} "
          f"{mean['robcal']:7.3f} {mean['MAP']:7.3f}   robcal / upstream {ratio:.3f}, "
          f"MAP / upstream {mean['MAP'] / mean['upstream']:.3f}")  # fmt: skip
    print(
        "  (robcal: Levenberg-Marquardt on the identifiable subset; MAP: with the default "
        "tolerance prior, as robcal calibrate fits)"
    )
    pairs = zip(fit.problem.free, fit.problem.free_units, fit.std, strict=True)
    big = [(n, s) for n, u, s in pairs if u == "mm" and s > 1.0]
    print(
        "  barely determined lengths (LM std > 1 mm): "
        + ", ".join(f"{n} +-{s:.1f}" for n, s in big)
    )
    for e in fit.report.eliminated:
        print(f"  out: {e.reason}")


def _campaign(robot: object, parts: list[object]) -> object:
    from robcal.calibration import CalibrationOptions
    from robcal.campaign import calibrate_campaign
    from robcal.pipeline.parts import Campaign

    options = CalibrationOptions(curve=False, tolerance="theta[4]=1.5")
    return calibrate_campaign(robot, Campaign("bench", tuple(parts)), options)  # type: ignore[arg-type]


def cli_route(seeds: int, folder: Path) -> bool:
    """Simulated files through the one-part campaign ``calibrate --instrument`` runs."""
    from robcal.calibration import CalibrationOptions
    from robcal.campaign import calibrate_campaign
    from robcal.pipeline.parts import ONE_FILE, Campaign, contact_file_part
    from robcal.report.simulation_files import write_simulation
    from robcal.simulation_request import SimulationRequest, simulate_request

    nominal = load_robot("er20_c10")
    ok = True
    for inst, radius, known in (("plane", 3.0, None), ("fixed-point", None, "A-B:300")):
        rms, helps = [], 0
        for seed in range(seeds):
            request = SimulationRequest(poses=150, errors="paper", noise_mm=0.02, seed=seed,
                                        instrument=inst)  # fmt: skip
            sim = simulate_request(nominal, request)
            data, _, _ = write_simulation(sim.data, sim.errors, folder / f"{inst}{seed}", "csv",
                                          seed, 0.02, force=True)  # fmt: skip
            part = contact_file_part(data, inst, {"radius": radius, "distances": known})
            res = calibrate_campaign(nominal, Campaign(str(data), (part,), ONE_FILE),
                                     CalibrationOptions(seed=seed))  # fmt: skip
            (v,) = res.validations
            rms.append(v.validation.stats_after.rms / (1.0 if inst == "plane" else np.sqrt(3)))
            helps += bool(res.verdict.helps)
        passed = max(rms) <= 0.016 and helps == seeds
        print(f"\ncalibrate --instrument {inst}: validation RMS per reading median "
              f"{statistics.median(rms):.4f}, max {max(rms):.4f} mm; <= 0.016 on "
              f"{sum(r <= 0.016 for r in rms)} of {seeds}; helps on {helps} of {seeds}: "
              f"{'PASS' if passed else 'FAIL'}")  # fmt: skip
        ok = ok and passed
    return ok


def panda_campaign(data: Path) -> None:
    """front_center identifies; every other placement validates as a placement of its own."""
    from robcal.io.contact_file import ContactColumns
    from robcal.pipeline.parts import Part

    nominal = robot_from_urdf(data / "panda.urdf")
    upstream = robot_from_urdf(data / "panda_mukca_calibrated.urdf")
    names = sorted(p.name[len("panda_2_") : -4] for p in data.glob("panda_2_*.csv"))
    parts = [Part(n, "fixed-point", data / f"panda_2_{n}.csv",
                  ContactColumns("fixed-point", joint_unit="rad", sigma=0.1,
                                 distances=(("A", "B", 50.0),) if n == "front_center" else ()),
                  0.1, "identify" if n == "front_center" else "validate")
             for n in names]  # fmt: skip
    res = _campaign(nominal, parts)
    print("\nMUKCa Panda through calibrate --campaign (front_center identifies; mean distance "
          "to the re-identified socket, mm)")  # fmt: skip
    print(f"  {'placement':14s} {'nominal':>8s} {'upstream':>9s} {'robcal':>7s}")
    ours, theirs = [], []
    for v in res.validations:  # type: ignore[attr-defined]
        qq, ll = _placement(data, v.name)
        up = socket_spread(upstream, qq, ll)
        ours.append(v.validation.stats_after.mean)
        theirs.append(up)
        print(f"  {v.name:14s} {v.validation.stats_before.mean:8.3f} {up:9.3f} "
              f"{v.validation.stats_after.mean:7.3f}")  # fmt: skip
    print(
        f"  {'others, mean':14s} {'':8s} {np.mean(theirs):9.3f} {np.mean(ours):7.3f}   "
        f"robcal / upstream {np.mean(ours) / np.mean(theirs):.3f}; verdict "
        f"{'helps' if res.verdict.helps else 'does not help'}"
    )  # type: ignore[attr-defined]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--data", type=Path, default=DATA)
    args = parser.parse_args()
    ok = simulated(args.seeds)
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        ok = cli_route(args.seeds, Path(folder)) and ok
    if args.data.is_dir():
        panda(args.data)
        panda_campaign(args.data)
    else:
        print(f"\nMUKCa Panda: {args.data} not found, skipped")
    print("\nPASS" if ok else "\nFAIL")


if __name__ == "__main__":
    main()
