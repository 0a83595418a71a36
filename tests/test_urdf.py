"""URDF export: pinocchio's kinematics of the exported file must equal robcal's."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helpers import perturbed, random_q
from robcal.errors import InputError
from robcal.io import builtin_names, load_robot
from robcal.io.urdf import robot_to_urdf, rpy_from_matrix, write_urdf
from robcal.kinematics import forward, rpy_matrix, tool_points
from robcal.robot import Robot

try:  # a dev dependency: missing, its tests fail loudly unless ROBCAL_SKIP_PINOCCHIO=1 says so
    import pinocchio as pin
except ImportError:  # pragma: no cover - exercised only on a machine without pinocchio
    pin = None


@pytest.fixture
def pinocchio_installed() -> None:
    """Fail the test if pinocchio is missing, or skip it where ROBCAL_SKIP_PINOCCHIO=1 says so."""
    if pin is None:
        if os.environ.get("ROBCAL_SKIP_PINOCCHIO") == "1":
            pytest.skip("pinocchio is not installed (ROBCAL_SKIP_PINOCCHIO=1)")
        pytest.fail("pinocchio is not installed: pip install -e '.[dev]' (it is a dev dependency)")


#: The tests that call pinocchio; the others (document structure, RPY) run without it.
needs_pinocchio = pytest.mark.usefixtures("pinocchio_installed")


N_CONFIGS = 20
POINT_TOL_MM = 1e-6
ROTATION_TOL = 1e-9


def _calibrated(name: str, seed: int) -> Robot:
    """A built-in robot with errors on every MDH parameter and Hayati's beta, a rotated base and
    a tool point."""
    robot = perturbed(load_robot(name), np.random.default_rng(seed), beta=True)
    assert np.all(robot.base[3:] != 0.0)
    np.testing.assert_array_equal(robot.tool, [15.0, -7.0, 110.0])
    return robot


def _pinocchio_frames(xml: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
    """World positions (mm) of ``tool0`` and rotations of ``flange`` at each row of ``q``."""
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    tool_id = model.getFrameId("tool0")
    flange_id = model.getFrameId("flange")
    assert tool_id < model.nframes and flange_id < model.nframes
    points = np.empty((q.shape[0], 3))
    rotations = np.empty((q.shape[0], 3, 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, np.ascontiguousarray(qk))
        points[k] = 1000.0 * data.oMf[tool_id].translation
        rotations[k] = data.oMf[flange_id].rotation
    return points, rotations, model


@needs_pinocchio
@pytest.mark.parametrize("name", builtin_names())
def test_pinocchio_matches_robcal(name: str) -> None:
    robot = _calibrated(name, seed=11)
    q = random_q(robot, np.random.default_rng(5), N_CONFIGS)
    points, rotations, model = _pinocchio_frames(robot_to_urdf(robot), q)

    assert model.nq == robot.n_joints and model.nv == robot.n_joints
    # joint 0 is pinocchio's universe; the rest must follow the chain in order
    assert list(model.names)[1:] == list(robot.joint_names)
    assert all(model.parents[k] == k - 1 for k in range(1, model.njoints))

    point_err = np.max(np.abs(points - tool_points(robot, q)))
    rotation_err = np.max(np.abs(rotations - forward(robot, q)[:, :3, :3]))
    print(f"{name}: tool0 max error {point_err:.3g} mm, flange rotation {rotation_err:.3g}")
    assert point_err < POINT_TOL_MM
    assert rotation_err < ROTATION_TOL


@needs_pinocchio
@pytest.mark.parametrize("name", builtin_names())
def test_flange_position_and_nominal_robot(name: str) -> None:
    """The nominal (zero base, zero tool) robot too, and the flange origin itself."""
    robot = load_robot(name)
    q = random_q(robot, np.random.default_rng(2), N_CONFIGS)
    model = pin.buildModelFromXML(robot_to_urdf(robot, tool_frame=False))
    assert not model.existFrame("tool0")
    data = model.createData()
    flange_id = model.getFrameId("flange")
    T = forward(robot, q)
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        np.testing.assert_allclose(
            1000.0 * data.oMf[flange_id].translation, T[k, :3, 3], rtol=0, atol=POINT_TOL_MM
        )
        np.testing.assert_allclose(
            data.oMf[flange_id].rotation, T[k, :3, :3], rtol=0, atol=ROTATION_TOL
        )


@needs_pinocchio
def test_comparison_detects_a_wrong_model() -> None:
    """The check above is sensitive: a 0.01 mm change of one parameter is seen."""
    robot = _calibrated("er20_c10", seed=3)
    wrong = robot.with_errors({"d[4]": 0.01})
    q = random_q(robot, np.random.default_rng(1), N_CONFIGS)
    points, _, _ = _pinocchio_frames(robot_to_urdf(wrong), q)
    assert np.max(np.abs(points - tool_points(robot, q))) > 100 * POINT_TOL_MM


@needs_pinocchio
@pytest.mark.parametrize("name", builtin_names())
def test_joint_limits(name: str) -> None:
    robot = _calibrated(name, seed=4)
    xml = robot_to_urdf(robot)
    root = ET.fromstring(xml)
    revolute = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in revolute] == list(robot.joint_names)
    for j, joint in enumerate(revolute):
        limit = joint.find("limit")
        axis = joint.find("axis")
        assert limit is not None and axis is not None
        assert axis.get("xyz") == "0 0 1"
        # shortest round-trip text: exactly the same floats
        assert float(limit.get("lower", "nan")) == robot.q_min[j]
        assert float(limit.get("upper", "nan")) == robot.q_max[j]
        assert float(limit.get("effort", "nan")) > 0 and float(limit.get("velocity", "nan")) > 0
    model = pin.buildModelFromXML(xml)
    np.testing.assert_allclose(model.lowerPositionLimit, robot.q_min, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.upperPositionLimit, robot.q_max, rtol=0, atol=1e-15)


def test_document_structure() -> None:
    robot = _calibrated("puma560", seed=7)
    xml = robot_to_urdf(robot)
    assert "robcal" in xml and "Craig" in xml
    root = ET.fromstring(xml)
    assert root.tag == "robot" and root.get("name") == robot.name
    n = robot.n_joints
    links = [link.get("name") for link in root.iter("link")]
    assert links == ["world", *[f"link{k}" for k in range(n + 1)], "flange", "tool0"]
    joints = {j.get("name"): j for j in root.iter("joint")}
    base = joints["base_joint"].find("origin")
    assert base is not None
    np.testing.assert_array_equal(
        [float(v) for v in base.get("xyz", "").split()], robot.base[:3] / 1000.0
    )
    np.testing.assert_array_equal([float(v) for v in base.get("rpy", "").split()], robot.base[3:])
    tool = joints["tool0_joint"].find("origin")
    assert tool is not None
    np.testing.assert_array_equal(
        [float(v) for v in tool.get("xyz", "").split()], robot.tool / 1000.0
    )
    assert tool.get("rpy") == "0.0 0.0 0.0"
    assert "tool0" not in robot_to_urdf(robot, tool_frame=False).split("-->")[-1]


@needs_pinocchio
def test_write_urdf(tmp_path: Path) -> None:
    robot = _calibrated("kr5", seed=8)
    out = write_urdf(robot, tmp_path / "kr5.urdf")
    assert out == tmp_path / "kr5.urdf"
    assert out.read_text(encoding="utf-8") == robot_to_urdf(robot)
    assert pin.buildModelFromUrdf(str(out)).nq == robot.n_joints
    with pytest.raises(InputError, match="cannot write"):
        write_urdf(robot, tmp_path / "missing" / "kr5.urdf")


def test_names_are_escaped() -> None:
    robot = replace(load_robot("kr5"), name='arm <"A&B">')
    root = ET.fromstring(robot_to_urdf(robot))
    assert root.get("name") == 'arm <"A&B">'


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"name": ""}, "non-empty"),
        ({"name": "   "}, "non-empty"),
        ({"name": " arm"}, "white space"),
        ({"name": "arm\x01"}, "control"),
        ({"joint_names": ("j1", "j2", "j3", "j4", "j5", "j5")}, "twice"),
        ({"joint_names": ("j1", "j2", "j3", "j4", "j5", "tool0")}, "clashes"),
        ({"joint_names": ("j1", "j2", "j3", "j4", "link2", "j6")}, "clashes"),
        ({"joint_names": ("j1", "j2", "j3", "j4", "j 5", "j6")}, "white space"),
    ],
)
def test_invalid_input(change: dict[str, Any], message: str) -> None:
    robot = replace(load_robot("kr5"), **change)
    with pytest.raises(InputError, match=message):
        robot_to_urdf(robot)


def test_not_a_robot() -> None:
    with pytest.raises(InputError, match="Robot"):
        robot_to_urdf("kr5")  # type: ignore[arg-type]


# --- rpy extraction ---------------------------------------------------------------------------


@pytest.mark.slow
def test_rpy_round_trip_random(rng: np.random.Generator) -> None:
    for _ in range(2000):
        angles = rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi])
        R = rpy_matrix(*angles)
        roll, pitch, yaw = rpy_from_matrix(R)
        np.testing.assert_allclose(rpy_matrix(roll, pitch, yaw), R, rtol=0, atol=1e-15)
        np.testing.assert_allclose([roll, pitch, yaw], angles, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("offset", [0.0, 1e-17, 1e-13, 1e-9, 1e-6])
def test_rpy_gimbal_lock(sign: float, offset: float) -> None:
    pitch = sign * (math.pi / 2 - offset)
    for roll, yaw in [(0.0, 0.0), (0.4, -1.3), (-2.9, 2.2), (math.pi, -math.pi / 2)]:
        R = rpy_matrix(roll, pitch, yaw)
        r, p, y = rpy_from_matrix(R)
        assert abs(p) <= math.pi / 2
        assert p == pytest.approx(pitch, abs=1e-7)
        if offset < 1e-16:  # locked in float64: the yaw is 0 and the roll carries the rotation
            assert y == 0.0
        np.testing.assert_allclose(rpy_matrix(r, p, y), R, rtol=0, atol=2e-15)


@pytest.mark.parametrize("sign", [1, -1])
def test_rpy_exact_gimbal_lock(sign: int) -> None:
    """Matrices with exact zeros: first column (0, 0, -+1)."""
    for angle in np.linspace(-np.pi, np.pi, 13):
        c, s = math.cos(angle), math.sin(angle)
        # Ry(+-90) Rx(angle), written with exact zeros
        R = np.array([[0.0, sign * s, sign * c], [0.0, c, -s], [-sign * 1.0, 0.0, 0.0]])
        r, p, y = rpy_from_matrix(R)
        assert p == sign * math.pi / 2
        assert y == 0.0
        np.testing.assert_allclose(rpy_matrix(r, p, y), R, rtol=0, atol=1e-15)


def test_rpy_rejects_non_rotations() -> None:
    with pytest.raises(InputError, match="shape"):
        rpy_from_matrix(np.eye(4))
    with pytest.raises(InputError, match="proper rotation"):
        rpy_from_matrix(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match="proper rotation"):
        rpy_from_matrix(2 * np.eye(3))
    with pytest.raises(InputError, match="finite"):
        rpy_from_matrix(np.full((3, 3), np.nan))
