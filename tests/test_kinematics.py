from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import perturbed, random_q
from robcal.errors import InputError
from robcal.io import load_robot
from robcal.kinematics import base_transform, forward, rpy_matrix, tool_point_jacobian, tool_points
from robcal.robot import Robot


def _central_differences(robot: Robot, q: np.ndarray) -> np.ndarray:
    x0 = robot.to_vector()
    out = np.empty((q.shape[0], 3, x0.size))
    for k, unit in enumerate(robot.parameter_units()):
        h = 1e-6 if unit == "rad" else 1e-4
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        out[:, :, k] = (
            tool_points(robot.with_vector(xp), q) - tool_points(robot.with_vector(xm), q)
        ) / (2 * h)
    return out


def test_shapes(er20: Robot, rng: np.random.Generator) -> None:
    q = random_q(er20, rng, 7)
    T = forward(er20, q)
    assert T.shape == (7, 4, 4)
    np.testing.assert_array_equal(T[:, 3], np.tile([0, 0, 0, 1.0], (7, 1)))
    p, J = tool_point_jacobian(er20, q)
    assert p.shape == (7, 3) and J.shape == (7, 3, er20.n_parameters)
    assert tool_points(er20, q[0]).shape == (1, 3)


def test_rotations_are_orthonormal(builtin: Robot, rng: np.random.Generator) -> None:
    R = forward(perturbed(builtin, rng), random_q(builtin, rng, 50))[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_er20_home_pose_by_hand(er20: Robot) -> None:
    # At q = 0: joint 2 offset -90 deg points link 2 straight up; the wrist is then
    # 166.605 + 138.826 out along x... computed step by step from seed eq. 1.
    T = forward(er20, np.zeros((1, 6)))[0]
    x = 166.605 + 761.35 + 125.0  # a1, then d4 and d6 along the horizontal wrist axis
    z = 504.0 + 782.27 + 138.826  # d1, then |a2| up, then |a3| up
    np.testing.assert_allclose(T[:3, 3], [x, 0.0, z], atol=1e-9)


def test_analytic_jacobian_matches_central_differences(
    builtin: Robot, rng: np.random.Generator
) -> None:
    robot = perturbed(builtin, rng, beta=True)  # Hayati's beta too, away from zero
    q = random_q(robot, rng, 25)
    _, J = tool_point_jacobian(robot, q)
    J_fd = _central_differences(robot, q)
    scale = np.abs(J).max(axis=(0, 1))
    rel = np.abs(J - J_fd).max(axis=(0, 1)) / scale
    worst = int(np.argmax(rel))
    assert rel.max() < 1e-6, f"{robot.parameter_names()[worst]}: relative error {rel.max():.2e}"


def _rtb_mdh(robot: Robot):  # type: ignore[no-untyped-def]
    rtb = pytest.importorskip("roboticstoolbox")
    from spatialmath import SE3

    links = [
        rtb.RevoluteMDH(alpha=al, a=a / 1000.0, d=d / 1000.0, offset=th)
        for al, a, th, d in zip(robot.alpha, robot.a, robot.theta, robot.d, strict=True)
    ]
    B = base_transform(robot)
    B[:3, 3] /= 1000.0
    return rtb.DHRobot(links, base=SE3(B, check=False), tool=SE3(robot.tool / 1000.0))


def test_forward_matches_roboticstoolbox_mdh(builtin: Robot, rng: np.random.Generator) -> None:
    robot = perturbed(builtin, rng)
    bot = _rtb_mdh(robot)
    q = random_q(robot, rng, 30)
    T = forward(robot, q)
    p = tool_points(robot, q)
    for i in range(q.shape[0]):
        ref = bot.fkine(q[i]).A
        np.testing.assert_allclose(p[i], ref[:3, 3] * 1000.0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(T[i, :3, :3], ref[:3, :3], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("name", "model"), [("puma560", "Puma560"), ("irb140", "IRB140"),
                                             ("kr5", "KR5")])  # fmt: skip
def test_builtin_tables_match_the_toolbox_models(
    name: str, model: str, rng: np.random.Generator
) -> None:
    rtb = pytest.importorskip("roboticstoolbox")
    robot = load_robot(name)
    ref = getattr(rtb.models.DH, model)()
    np.testing.assert_allclose(robot.q_min, ref.qlim[0], atol=1e-6)
    np.testing.assert_allclose(robot.q_max, ref.qlim[1], atol=1e-6)
    q = random_q(robot, rng, 30)
    T = forward(robot, q)
    for i in range(q.shape[0]):
        np.testing.assert_allclose(T[i, :3, 3], ref.fkine(q[i]).A[:3, 3] * 1000.0, atol=1e-9)


def test_forward_matches_pinocchio(builtin: Robot, rng: np.random.Generator) -> None:
    pin = pytest.importorskip("pinocchio")
    robot = perturbed(builtin, rng)
    model = pin.Model()
    parent = 0
    for j in range(robot.n_joints):
        Rx = pin.SE3(pin.utils.rotate("x", robot.alpha[j]), np.array([robot.a[j], 0.0, 0.0]))
        Rz = pin.SE3(pin.utils.rotate("z", robot.theta[j]), np.array([0.0, 0.0, robot.d[j]]))
        parent = model.addJoint(parent, pin.JointModelRZ(), Rx * Rz, f"j{j + 1}")
    data = model.createData()
    B = base_transform(robot)
    q = random_q(robot, rng, 20)
    T = forward(robot, q)
    for i in range(q.shape[0]):
        pin.forwardKinematics(model, data, q[i])
        M = data.oMi[robot.n_joints]
        np.testing.assert_allclose(B[:3, :3] @ M.translation + B[:3, 3], T[i, :3, 3], atol=1e-9)
        np.testing.assert_allclose(B[:3, :3] @ M.rotation, T[i, :3, :3], atol=1e-12)


def test_rpy_matrix_is_z_y_x() -> None:
    R = rpy_matrix(0.1, 0.2, 0.3)
    c, s = np.cos, np.sin
    Rx = np.array([[1, 0, 0], [0, c(0.1), -s(0.1)], [0, s(0.1), c(0.1)]])
    Ry = np.array([[c(0.2), 0, s(0.2)], [0, 1, 0], [-s(0.2), 0, c(0.2)]])
    Rz = np.array([[c(0.3), -s(0.3), 0], [s(0.3), c(0.3), 0], [0, 0, 1]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-15)


def test_wrong_number_of_joints(er20: Robot) -> None:
    with pytest.raises(InputError, match="shape \\(3, 7\\)"):
        forward(er20, np.zeros((3, 7)))


angles = st.floats(-np.pi, np.pi, allow_nan=False)
offsets = st.floats(-2000.0, 2000.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(x=offsets, y=offsets, z=offsets, rx=angles, ry=angles, rz=angles,
       seed=st.integers(0, 2**32 - 1))  # fmt: skip
def test_change_of_base_keeps_every_distance(
    x: float, y: float, z: float, rx: float, ry: float, rz: float, seed: int
) -> None:
    robot = load_robot("er20_c10").with_tool([10.0, 20.0, 30.0])
    rng = np.random.default_rng(seed)
    q = random_q(robot, rng, 12)
    moved = robot.with_vector(
        np.concatenate([robot.to_vector()[:24], [x, y, z, rx, ry, rz], robot.tool, robot.beta])
    )
    p, pm = tool_points(robot, q), tool_points(moved, q)

    def pairwise(points: np.ndarray) -> np.ndarray:
        return np.linalg.norm(points[:, None] - points[None], axis=-1)

    np.testing.assert_allclose(pairwise(pm), pairwise(p), atol=1e-9)
    # ...while the points themselves do move (the test would catch a base that is ignored).
    if max(abs(x), abs(y), abs(z)) > 1.0:
        assert np.abs(pm - p).max() > 1e-3


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(0, 5))
def test_last_joint_turns_the_tool_about_its_axis(seed: int, k: int) -> None:
    robot = load_robot("er20_c10").with_tool([0.0, 0.0, 55.0])
    rng = np.random.default_rng(seed)
    q = random_q(robot, rng, 5)
    q2 = q.copy()
    q2[:, 5] += rng.uniform(-np.pi, np.pi)
    # A tool on the last axis does not move when only that joint turns.
    np.testing.assert_allclose(tool_points(robot, q2), tool_points(robot, q), atol=1e-9)
    # A joint before it does move the tool.
    q3 = q.copy()
    q3[:, k % 5] += 0.5
    assert np.linalg.norm(tool_points(robot, q3) - tool_points(robot, q), axis=1).min() > 1e-6


def test_ur10_matches_the_toolbox_model(rng: np.random.Generator) -> None:
    rtb = pytest.importorskip("roboticstoolbox")
    robot = load_robot("ur10")
    ref = rtb.models.DH.UR10()
    q = rng.uniform(-np.pi, np.pi, (30, 6))
    T = forward(robot, q)
    for i in range(q.shape[0]):
        np.testing.assert_allclose(T[i, :3, 3], ref.fkine(q[i]).A[:3, 3] * 1000.0, atol=1e-9)


def test_ur5_reproduces_the_data_sets_nominal_positions() -> None:
    """The UR5 laser-tracker set lists the TCP its controller expects (x_t): robcal's UR5 with the
    set's 31 mm tool gives the same points to 0.1 mm (the file's own rounding of the model)."""
    from pathlib import Path

    import pandas as pd

    table = pd.read_csv(Path(__file__).parent / "data" / "ur5" / "grid_subset.csv")
    q = np.radians(table[[f"joint_{k}" for k in range(1, 7)]].to_numpy())
    robot = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    gap = np.abs(tool_points(robot, q) - table[["x_t", "y_t", "z_t"]].to_numpy())
    assert gap.max() < 0.1
    # ...and the test can fail: a 1 mm change to d[4] is far outside that.
    wrong = robot.with_errors({"d[4]": 1.0})
    assert np.abs(tool_points(wrong, q) - table[["x_t", "y_t", "z_t"]].to_numpy()).max() > 0.5
