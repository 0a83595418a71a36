"""Helpers shared by the tests."""

from __future__ import annotations

import numpy as np

from robcal.robot import Robot


def random_q(robot: Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` configurations uniform within the robot's limits (rad)."""
    return rng.uniform(robot.q_min, robot.q_max, (n, robot.n_joints))


def perturbed(robot: Robot, rng: np.random.Generator, beta: bool = False) -> Robot:
    """The robot with a non-trivial base, tool and small errors on every parameter.

    Hayati's beta stays zero unless ``beta`` (the peer libraries know only plain MDH).
    """
    v = robot.to_vector().copy()
    units = robot.parameter_units()
    for i, u in enumerate(units):
        v[i] += rng.normal(0, 0.01) if u == "rad" else rng.normal(0, 1.0)
    n = robot.n_joints
    if not beta:
        v[4 * n + 9 :] = robot.beta
    v[4 * n : 4 * n + 6] = [120.0, -80.0, 45.0, 0.3, -0.2, 1.1]
    v[4 * n + 6 : 4 * n + 9] = [15.0, -7.0, 110.0]
    return robot.with_vector(v)


def ur5_distance_table(grid_csv: str, random_csv: str, out_dir: str) -> tuple[str, str]:
    """Distance-only files from the UR5 laser-tracker set: each measured point's distance to one
    measured point taken as the anchor (the grid point farthest from the grid's centroid, then
    left out). Measured point = nominal TCP minus the "target minus actual" deviation."""
    import pandas as pd

    paths = []
    grid = pd.read_csv(grid_csv)
    measured = grid[["x_t", "y_t", "z_t"]].to_numpy() - grid[["x_dif", "y_dif", "z_dif"]].to_numpy()
    k = int(np.argmax(np.linalg.norm(measured - measured.mean(axis=0), axis=1)))
    anchor = measured[k]
    for name, src in (("grid", grid.drop(index=k)), ("random", pd.read_csv(random_csv))):
        m = src[["x_t", "y_t", "z_t"]].to_numpy() - src[["x_dif", "y_dif", "z_dif"]].to_numpy()
        table = pd.DataFrame({f"j{j}": src[f"joint_{j}"].to_numpy() for j in range(1, 7)})
        table["distance"] = np.linalg.norm(m - anchor, axis=1)
        for c in ("x_t", "y_t", "z_t"):
            table[c] = src[c].to_numpy()
        path = f"{out_dir}/ur5_{name}_distances.csv"
        table.to_csv(path, index=False, float_format="%.10g")
        paths.append(path)
    return paths[0], paths[1]


def assert_jacobian_matches(problem, rng: np.random.Generator, spread: float = 1e-4) -> None:  # type: ignore[no-untyped-def]
    """A problem's analytic Jacobian against central differences of its residuals, relative
    1e-6 per column (or to a thousandth of the largest entry, for columns near zero)."""
    delta = rng.normal(0, spread, problem.n_free)
    J = problem.jacobian(delta)
    fd = np.empty_like(J)
    for k in range(problem.n_free):
        h = 1e-6 if problem.free_units[k] in ("rad", "1") else 1e-4
        e = np.zeros(problem.n_free)
        e[k] = h
        fd[:, k] = (problem.residuals(delta + e) - problem.residuals(delta - e)) / (2 * h)
    scale = np.maximum(np.abs(J).max(axis=0), 1e-3 * np.abs(J).max())
    rel = np.abs(J - fd).max(axis=0) / scale
    assert rel.max() < 1e-6, problem.free[int(np.argmax(rel))]


#: A two-joint robot file (mm, deg) for the robot-file tests: one base text that each test
#: edits with ``str.replace``.
TWO_JOINT_YAML = """
name: two
units: {length: mm, angle: deg}
mdh:
  alpha: [0, 90]
  a: [0, 100]
  theta: [0, -90]
  d: [300, 0]
limits: {min: [-90, -90], max: [90, 90]}
"""


def rigid_rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS distance between two point sets after the best rigid alignment (Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return float(np.sqrt(np.mean(np.sum(((a - ca) @ rot.T + cb - b) ** 2, axis=1))))
