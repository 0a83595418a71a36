"""Position calibration on the real tracker sets: robcal against a plain scipy baseline.

Run: ``python benchmarks/bench_real_positions.py [--repeats 3]`` (needs ../shared/datasets).

The baseline is written here from scratch, independent of robcal's kinematics: a standard-DH
forward model in numpy (the published UR DH tables), a rigid tracker transform, a tool offset,
and ``scipy.optimize.least_squares`` with its default finite-difference Jacobian over every DH
parameter except the redundant ones robcal also drops. Both see the same calibration and
validation poses. The figaroh toolbox (PyPI) was not set up: it needs per-robot configuration
files of its own; that comparison is left for later.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from robcal.estimators import levenberg_marquardt
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import Position, fit_instrument
from robcal.problems import Problem
from robcal.robot import mdh_names

SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "datasets"
ALPHA = [90, 0, 0, 90, -90, 0]
UR_DH = {  # standard DH: a (mm), alpha (deg), d (mm); theta offsets 0
    "ur5": ([0, -425, -392.25, 0, 0, 0], ALPHA, [89.159, 0, 0, 109.15, 94.65, 82.3]),
    "ur10": ([0, -612, -572.3, 0, 0, 0], ALPHA, [127.3, 0, 0, 163.941, 115.7, 92.2]),
}


def dh_points(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Baseline forward model. p = [a(6), alpha(6), d(6), theta(6), tool(3), rotvec(3), t(3)]."""
    a, al, d, th = p[0:6], p[6:12], p[12:18], p[18:24]
    tool, rv, t = p[24:27], p[27:30], p[30:33]
    n = q.shape[0]
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    for j in range(6):
        ct, st = np.cos(q[:, j] + th[j]), np.sin(q[:, j] + th[j])
        ca, sa = np.cos(al[j]), np.sin(al[j])
        A = np.zeros((n, 4, 4))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a[j] * ct
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a[j] * st
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3], A[:, 3, 3] = sa, ca, d[j], 1.0
        T = T @ A
    world = T[:, :3, :3] @ tool + T[:, :3, 3]
    return np.asarray(Rotation.from_rotvec(rv).apply(world) + t)


def baseline(name: str, q_cal, m_cal, tool_z: float):  # type: ignore[no-untyped-def]
    a, al, d = UR_DH[name]
    p0 = np.concatenate([a, np.radians(al), d, np.zeros(6), [0, 0, tool_z], np.zeros(6)])
    nominal_pts = dh_points(p0, q_cal)
    inst = fit_instrument(nominal_pts, m_cal)  # same rigid start as robcal
    R = Rotation.from_euler("xyz", inst.inst[3:])
    p0[27:30], p0[30:33] = R.as_rotvec(), inst.inst[:3]
    # Free: all but the redundant d of the parallel axes, theta of joint 6 and the tool's z.
    free = np.setdiff1d(np.arange(33), [13, 14, 23, 26])

    def fun(z: np.ndarray) -> np.ndarray:
        p = p0.copy()
        p[free] = z
        return (dh_points(p, q_cal) - m_cal).ravel()

    sol = least_squares(fun, p0[free], method="lm", x_scale="jac")
    p = p0.copy()
    p[free] = sol.x
    return p, sol.nfev


def robcal_fit(name: str, q_cal, m_cal, tool_z: float):  # type: ignore[no-untyped-def]
    robot = load_robot(name).with_tool([0.0, 0.0, tool_z])
    start = fit_instrument(tool_points(robot, q_cal), m_cal)
    free = (*mdh_names(6), "tool.x", "tool.y", "tool.z", *Position.parameter_names())
    problem = Problem(robot, start, q_cal, m_cal, free)
    chosen = problem.with_free(analyze(problem).chosen)
    return chosen.split(levenberg_marquardt(chosen).full)


def split_sets():  # type: ignore[no-untyped-def]
    ur5 = SHARED / "ur5_wam_laser_tracker" / "UR5"
    g = pd.read_csv(ur5 / "3D_UR5_uncalibrated_grid_cleaned.csv")
    r = pd.read_csv(ur5 / "3D_UR5_uncalibrated_random_cleaned.csv")

    def ur5_arrays(t: pd.DataFrame):  # type: ignore[no-untyped-def]
        q = np.radians(t[[f"joint_{k}" for k in range(1, 7)]].to_numpy())
        return q, t[["x_t", "y_t", "z_t"]].to_numpy() - t[["x_dif", "y_dif", "z_dif"]].to_numpy()

    qg, mg = ur5_arrays(g)
    qr, mr = ur5_arrays(r)
    cal = np.arange(1000)[::5]
    yield "ur5", 31.0, qg[cal], mg[cal], qr, mr, "20 random poses"
    c = pd.read_csv(SHARED / "ur10_laser_tracker/Series_C/measurements_random_poses.csv", sep=";",
                    decimal=",")  # fmt: skip
    joints = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint"]  # fmt: skip
    q = c[joints].to_numpy(float)
    m = c[["measurement_x", "measurement_y", "measurement_z"]].to_numpy(float)
    order = np.random.default_rng(0).permutation(len(q))
    held, cal = np.sort(order[: len(q) // 5]), np.sort(order[len(q) // 5 :])
    yield "ur10", 109.0, q[cal], m[cal], q[held], m[held], "held-out series C"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for name, tool_z, qc, mc, qv, mv, label in split_sets():
        t_rob, t_base = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            robot, model = robcal_fit(name, qc, mc, tool_z)
            t_rob.append(time.perf_counter() - t)
            t = time.perf_counter()
            p, _ = baseline(name, qc, mc, tool_z)
            t_base.append(time.perf_counter() - t)
        e_rob = np.linalg.norm(model.predict(tool_points(robot, qv)).reshape(-1, 3) - mv, axis=1)
        e_base = np.linalg.norm(dh_points(p, qv) - mv, axis=1)
        tr, tb = statistics.median(t_rob), statistics.median(t_base)
        print(f"{name}, {len(qc)} calibration poses, validated on {label}:")
        print(f"  robcal LM (analytic J)    mean {e_rob.mean():.4f}  RMS "
              f"{np.sqrt(np.mean(e_rob**2)):.4f} mm  median {tr:.3f} s")  # fmt: skip
        print(f"  scipy FD baseline (DH)    mean {e_base.mean():.4f}  RMS "
              f"{np.sqrt(np.mean(e_base**2)):.4f} mm  median {tb:.3f} s")  # fmt: skip
        print(f"  time ratio baseline / robcal: {tb / tr:.1f}x")


if __name__ == "__main__":
    main()
