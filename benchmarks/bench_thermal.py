"""Thermal expansion of the arm (``--extras thermal``): recovered on a campaign that warms, not
invented on one that does not, ranked by ``--explain``, and how well a span determines it.

Run: ``python benchmarks/bench_thermal.py [--seeds 20] [--part all|recover|span|explain|real]``

The campaigns are ``robcal simulate``'s (the ER20-C10, random true errors within the
tolerances, one draw-wire station, uniform noise of +-0.02 mm: a floor of 0.0115 mm), 200
random poses, the arm warming linearly in row order from 20 to 30 deg C (a shop's day) with
steel's expansion, 1.2e-5 /K (``--temperature 20:30``); the clean ones are the same with a
coefficient of 0, so they carry a ``temperature_c`` column too. Each is written and read back
as a file and calibrated as ``robcal calibrate`` does (no prior-strength curve).

Parts:
- ``recover``: medians over ``--seeds`` of the recovered coefficient (um/(m K)), its std, |z|
  against the truth and the validation RMS with and without ``--extras thermal``; on the clean
  campaigns |z| against 0 and the validation RMS.
- ``span``: the coefficient's std at spans of 1, 2, 5 and 10 deg C (median over 5 seeds).
- ``explain``: ``--explain`` on 5 seeds of each: where thermal ranks and whether anything is
  found.
- ``real``: the UR10 series C (tracker positions, ``--tool 0,0,109``, the
  ``measurement_temperature`` column read as ``temperature_c``) and UR5 grid (its measured
  points as tracker positions in the base frame, and as the README's distances to one measured
  point, ``--tool 0,0,31``) files of
  ``../shared/datasets`` through ``--explain``; and on the UR10, thermal fitted although its
  temperature changes by less than ``MIN_SPAN_C`` (a finding, not robcal's default).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

STEEL = 1.2e-5
FLOOR_MM = 0.02 / np.sqrt(3.0)
DATASETS = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets"


def _campaign(folder: Path, seed: int, coefficient: float, span: float = 10.0) -> Any:
    from robcal.io import load_robot, read_dataset
    from robcal.report.simulation_files import write_simulation
    from robcal.simulation_request import SimulationRequest, simulate_request
    from robcal.thermal_simulation import Warming

    nominal = load_robot("er20_c10")
    request = SimulationRequest(poses=200, seed=seed, noise_mm=0.02,
                                warming=Warming(20.0, 20.0 + span, coefficient))  # fmt: skip
    sim = simulate_request(nominal, request)
    path, _, _ = write_simulation(sim.data, sim.errors, folder, seed=seed, noise_mm=0.02)
    return nominal, read_dataset(path, nominal.n_joints)


def _fit(robot: Any, data: Any, extras: tuple[str, ...]) -> tuple[float, float, float]:
    """The coefficient (1/K; nan without the block), its std and the validation RMS (mm)."""
    from robcal.calibration import CalibrationOptions, calibrate

    result = calibrate(robot, data, CalibrationOptions(extras=extras, curve=False))
    est = result.estimate
    rms = float(np.sqrt(np.mean(np.square(result.validation.after))))
    if "expansion" not in est.names:
        return float("nan"), float("nan"), rms
    k = est.names.index("expansion")
    return float(est.delta[k]), float(est.std[k]), rms


def recover(seeds: int) -> None:
    rows: dict[str, list[float]] = {k: [] for k in ("value", "std", "z", "rms", "base", "z0",
                                                     "rms0")}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            robot, data = _campaign(Path(tmp) / f"w{seed}", seed, STEEL)
            value, std, rms = _fit(robot, data, ("thermal",))
            rows["value"].append(value)
            rows["std"].append(std)
            rows["z"].append(abs(value - STEEL) / std)
            rows["rms"].append(rms)
            rows["base"].append(_fit(robot, data, ())[2])
            robot, data = _campaign(Path(tmp) / f"c{seed}", seed, 0.0)
            value, std, rms = _fit(robot, data, ("thermal",))
            rows["z0"].append(abs(value) / std)
            rows["rms0"].append(rms)
    med = {k: statistics.median(v) for k, v in rows.items()}
    print(f"recover: {seeds} seeds, 200 poses, 20 -> 30 deg C, truth {STEEL * 1e6:g} um/(m K)")
    print(f"  warming: coefficient {med['value'] * 1e6:.3f} um/(m K) (median), std "
          f"{med['std'] * 1e6:.3f}, |z| {med['z']:.2f} (max {max(rows['z']):.2f}); validation "
          f"RMS {med['rms']:.4f} mm with thermal, {med['base']:.4f} mm without (floor "
          f"{FLOOR_MM:.4f})")  # fmt: skip
    print(f"  clean:   |z| against 0 {med['z0']:.2f} (max {max(rows['z0']):.2f}); validation RMS "
          f"{med['rms0']:.4f} mm with thermal")  # fmt: skip


def span() -> None:
    print("span: the coefficient's std (um/(m K)), median over 5 seeds, 200 poses, steel")
    with tempfile.TemporaryDirectory() as tmp:
        for width in (1.0, 2.0, 5.0, 10.0):
            stds = []
            for seed in range(5):
                robot, data = _campaign(Path(tmp) / f"s{width}_{seed}", seed, STEEL, width)
                stds.append(_fit(robot, data, ("thermal",))[1])
            print(f"  {width:g} deg C: {statistics.median(stds) * 1e6:.3f}")


def explained() -> None:
    from robcal.calibration import CalibrationOptions
    from robcal.explain import explain

    print("explain: 5 seeds each")
    with tempfile.TemporaryDirectory() as tmp:
        for name, coefficient in (("warming", STEEL), ("clean", 0.0)):
            for seed in range(5):
                robot, data = _campaign(Path(tmp) / f"{name}{seed}", seed, coefficient)
                got = explain(robot, data, CalibrationOptions(curve=False))
                ranked = [e for e in got.entries if e.blocked_validation_rms is not None]
                first = ranked[0]
                thermal = next(e for e in got.entries if e.name == "thermal")
                print(f"  {name} seed {seed}: first {first.name} ({first.verdict}, "
                      f"{first.blocked_validation_rms:.4f} mm against the base's "
                      f"{got.base_rms:.4f}); thermal {thermal.verdict}, "
                      f"{thermal.blocked_validation_rms:.4f} mm; found {got.found}")  # fmt: skip


def real() -> None:
    """The real files through ``--explain``; on the UR10, what thermal would change if its
    0.44 deg C were accepted (``MIN_SPAN_C`` lowered here only: a finding, not the default)."""
    import pandas as pd

    from robcal.io import load_robot, read_dataset
    from robcal.io.dataset import ColumnMap

    series_c = DATASETS / "ur10_laser_tracker" / "Series_C" / "measurements_random_poses.csv"
    ur5 = DATASETS / "ur5_wam_laser_tracker" / "UR5" / "3D_UR5_uncalibrated_grid_cleaned.csv"
    if not series_c.is_file() or not ur5.is_file():
        print(f"real: {DATASETS} not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        frame = pd.read_csv(series_c, sep=";", decimal=",")
        frame = frame.rename(columns={"measurement_temperature": "temperature_c"})
        path = Path(tmp) / "series_c.csv"
        frame.to_csv(path, index=False)
        t = frame["temperature_c"]
        print(f"real: UR10 series C, {len(frame)} poses, temperature_c {t.min():.2f} to "
              f"{t.max():.2f} deg C")  # fmt: skip
        joints = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                  "wrist_2_joint", "wrist_3_joint")  # fmt: skip
        cmap = ColumnMap(joints=joints, joint_unit="rad",
                         position=("measurement_x", "measurement_y", "measurement_z"))  # fmt: skip
        ur10 = load_robot("ur10").with_tool((0.0, 0.0, 109.0))
        data = read_dataset(path, 6, cmap)
        _explained("UR10 series C (tracker positions)", ur10, data)
        _thermal_anyway(ur10, data)
        grid = pd.read_csv(ur5)
        measured = (grid[["x_t", "y_t", "z_t"]].to_numpy()
                    - grid[["x_dif", "y_dif", "z_dif"]].to_numpy())  # fmt: skip
        table = pd.DataFrame({f"j{j}": grid[f"joint_{j}"].to_numpy() for j in range(1, 7)})
        table[["x", "y", "z"]] = measured
        ur5_path = Path(tmp) / "ur5.csv"
        table.to_csv(ur5_path, index=False, float_format="%.10g")
        ur5_robot = load_robot("ur5").with_tool((0.0, 0.0, 31.0))
        ur5_data = read_dataset(ur5_path, 6, ColumnMap(position=("x", "y", "z")))
        _explained(f"UR5 grid ({len(table)} poses, tracker positions)", ur5_robot, ur5_data)
        # as the README's distances: each measured point's distance to the grid point farthest
        # from the grid's centroid (left out), as tests/helpers.ur5_distance_table
        k = int(np.argmax(np.linalg.norm(measured - measured.mean(axis=0), axis=1)))
        wires = table.drop(index=k).drop(columns=["x", "y", "z"])
        wires["distance"] = np.linalg.norm(np.delete(measured, k, axis=0) - measured[k], axis=1)
        wire_path = Path(tmp) / "ur5_distances.csv"
        wires.to_csv(wire_path, index=False, float_format="%.10g")
        _explained(f"UR5 grid ({len(wires)} poses, distances to one measured point)", ur5_robot,
                   read_dataset(wire_path, 6))  # fmt: skip


def _explained(what: str, robot: Any, data: Any) -> None:
    from robcal.calibration import CalibrationOptions
    from robcal.explain import explain

    _table(what, explain(robot, data, CalibrationOptions(curve=False)))


def _thermal_anyway(robot: Any, data: Any) -> None:
    from robcal.problems import thermal

    keep = thermal.MIN_SPAN_C
    thermal.MIN_SPAN_C = 0.1
    try:
        value, std, rms = _fit(robot, data, ("thermal",))
        base = _fit(robot, data, ())[2]
    finally:
        thermal.MIN_SPAN_C = keep
    print(f"  UR10 series C with thermal accepted anyway: expansion {value * 1e6:.1f} +- "
          f"{std * 1e6:.1f} um/(m K); validation RMS {base:.4f} -> {rms:.4f} mm")  # fmt: skip


def _table(what: str, got: Any) -> None:
    print(f"  {what}: base blocked validation RMS {got.base_rms:.4f} mm; found {got.found}")
    for e in got.entries:
        rms = "" if e.blocked_validation_rms is None else f"{e.blocked_validation_rms:.4f} mm "
        change = "" if e.change is None else f"({e.change:+.1%}, BIC {e.criterion:+.1f}) "
        print(f"    {e.name}: {rms}{change}{e.verdict}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--part", default="all",
                        choices=("all", "recover", "span", "explain", "real"))  # fmt: skip
    args = parser.parse_args(argv)
    if args.part in ("all", "recover"):
        recover(args.seeds)
    if args.part in ("all", "span"):
        span()
    if args.part in ("all", "explain"):
        explained()
    if args.part in ("all", "real"):
        real()
    sys.stdout.flush()


if __name__ == "__main__":
    main()
