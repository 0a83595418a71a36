"""Contact plans (touch-probe planes, ball-in-socket points) checked by simulation.

Run: ``python benchmarks/bench_plan_contact.py [--seeds 20] [--part all|plane|fixed-point]
[--poses 25]``.

As ``benchmarks/bench_plan.py`` checks the draw-wire plan: the ER20-C10 with the paper's Table 2
errors (*Kinematic Calibration of Industrial Robots Based on Distance Information Using a Hybrid
Identification Method*), uniform noise of +-0.02 mm on every contact (along a plane's normal, on
each coordinate of a seated ball; the plan's sigma its standard deviation), candidate contacts
inside the joint limits. Per seed: ``robcal plan --instrument plane --planes 3`` (or
``fixed-point --points 2``, the sockets 300 mm apart) of ``--poses`` contacts from 3,000
candidates, its contacts made by the true robot from each planned pose
(:func:`robcal.contact_simulation.contacts_at`), calibrated as ``robcal calibrate
--instrument ...`` builds the problem (planes or sockets started from the nominal robot's) by
its default maximum a posteriori fit of the plan's subset, and validated at 500 fresh
noise-free contacts of the true robot (:func:`robcal.contact_study.check_contact_plan`): a
touch's distance from its identified plane, or a seated ball centre's distance from its
identified socket. The same number of random contacts from the same pool is simulated beside.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from robcal.contact_study import check_contact_plan
from robcal.io import load_robot
from robcal.planning.candidates import Constraints
from robcal.planning.plan import make_setup, plan_campaign
from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS, NoiseModel

NOISE = NoiseModel("uniform", 0.02)
POOL = 3000
COUNTS = {"plane": 3, "fixed-point": 2}


def _med(xs: list[float]) -> float:
    return float(statistics.median(xs))


def part(robot: Robot, instrument: str, seeds: int, n: int) -> None:
    k = COUNTS[instrument]
    what = "plane" if instrument == "plane" else "socket"
    print(f"\n== {instrument}: {n} planned contacts on {k} {what}(s), {seeds} seeds; "
          "validation RMS at 500 fresh contacts (mm) and tool-point error RMS against the "
          "true robot (mm)")  # fmt: skip
    cons = Constraints(joint_box=np.stack([robot.q_min, robot.q_max], axis=1))
    rows = []
    for seed in range(seeds):
        t = time.perf_counter()
        setup = make_setup(robot, instrument, sigma=NOISE.std, count=k)
        plan = plan_campaign(robot, setup, n, cons, np.random.default_rng(seed),
                             n_candidates=POOL, curve=None)  # fmt: skip
        t_plan = time.perf_counter() - t
        rng = np.random.default_rng(10_000 + seed)
        sim = check_contact_plan(robot, dict(SEED_ERRORS), instrument, setup.fixture, plan.q,
                                 plan.station, plan.free, cons, rng, NOISE)  # fmt: skip
        assert plan.pool.label is not None
        pick = rng.choice(plan.pool.q.shape[0], n, replace=False)
        try:
            rnd = check_contact_plan(robot, dict(SEED_ERRORS), instrument, setup.fixture,
                                     plan.pool.q[pick], plan.pool.label[pick], plan.free, cons,
                                     rng, NOISE).validation_rms  # fmt: skip
        except Exception as exc:  # a random draw calibrate refuses (too few per label)
            print(f"  (random {n}: {exc})")
            rnd = float("nan")
        p = plan.planned
        rows.append((p.validation_rms, sim.validation_rms, plan.random.validation_rms, rnd,
                     p.position_rms, sim.position_rms, sim.before_rms))  # fmt: skip
        print(f"seed {seed:2d}: validation RMS predicted {p.validation_rms:.5f} simulated "
              f"{sim.validation_rms:.5f} (x{p.validation_rms / sim.validation_rms:.2f}); random "
              f"{n}: predicted {plan.random.validation_rms:.5f} simulated {rnd:.5f}; start "
              f"{sim.before_rms:.4f}; tool point predicted {p.position_rms:.4f} simulated "
              f"{sim.position_rms:.4f}; plan {t_plan:.1f} s")  # fmt: skip
    cols = list(zip(*rows, strict=True))
    ratio = [a / b for a, b in zip(cols[0], cols[1], strict=True)]
    inside = sum(0.75 <= r <= 1.25 for r in ratio)
    print(f"median validation RMS: predicted {_med(list(cols[0])):.5f}, simulated "
          f"{_med(list(cols[1])):.5f} (median predicted / median simulated "
          f"x{_med(list(cols[0])) / _med(list(cols[1])):.3f}); per seed predicted / simulated: "
          f"median {_med(ratio):.3f}, range {min(ratio):.3f} .. {max(ratio):.3f}, within 25% on "
          f"{inside} of {seeds} seeds")  # fmt: skip
    finite = [x for x in cols[3] if np.isfinite(x)]
    print(f"median random {n}: predicted {_med(list(cols[2])):.5f}, simulated "
          f"{_med(finite) if finite else float('nan'):.5f}; the start (nominal robot, "
          f"{what}s fitted) {_med(list(cols[6])):.4f}")  # fmt: skip
    print(f"median tool-point error RMS: predicted {_med(list(cols[4])):.4f}, simulated "
          f"{_med(list(cols[5])):.4f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--poses", type=int, default=25)
    ap.add_argument("--part", default="all", choices=["all", "plane", "fixed-point"])
    args = ap.parse_args()
    robot = load_robot("er20_c10")
    for name in ("plane", "fixed-point"):
        if args.part in ("all", name):
            part(robot, name, args.seeds, args.poses)


if __name__ == "__main__":
    main()
