"""URDF to MDH on the chains the random and built-in ones do not make: one joint, two joints on
one axis, axes that meet at an angle other than 90 deg, parallel first axes; and the words and
defaults of a URDF's limits, mimic joints and malformed joints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robcal.errors import RobotFileError
from robcal.io.urdf_import import robot_from_urdf
from robcal.kinematics import tool_points

pin = pytest.importorskip("pinocchio")


LIMIT = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'


def _urdf(joints: list[tuple[str, str, str]], tool: str = "0.05 0.02 0.12",
          kind: str = "revolute", limit: str = LIMIT) -> str:  # fmt: skip
    """A serial chain of revolute joints, each (origin xyz, origin rpy, axis), and a tool."""
    n = len(joints)
    lines = ['<robot name="edge">', *(f'<link name="l{j}"/>' for j in range(n + 2))]
    for j, (xyz, rpy, axis) in enumerate(joints, start=1):
        lines.append(f'<joint name="j{j}" type="{kind}"><parent link="l{j - 1}"/>'
                     f'<child link="l{j}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                     f"{limit}</joint>")  # fmt: skip
    lines.append(f'<joint name="tool" type="fixed"><parent link="l{n}"/><child link="l{n + 1}"/>'
                 f'<origin xyz="{tool}"/></joint></robot>')  # fmt: skip
    return "\n".join(lines)


def _matches_pinocchio(urdf: str, tmp_path: Path) -> None:
    path = tmp_path / "edge.urdf"
    path.write_text(urdf)
    robot = robot_from_urdf(path)
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    frame = model.getFrameId(f"l{robot.n_joints + 1}")
    q = np.random.default_rng(0).uniform(-3, 3, (20, robot.n_joints))
    expect = []
    for qi in q:
        pin.framesForwardKinematics(model, data, qi)
        expect.append(data.oMf[frame].translation * 1000.0)
    np.testing.assert_allclose(tool_points(robot, q), np.array(expect), atol=1e-9)


@pytest.mark.parametrize("axis", ["0 0.6 0.8", "0.6 0 0.8", "1 0 0"])
def test_one_joint(axis: str, tmp_path: Path) -> None:
    _matches_pinocchio(_urdf([("0.1 0.2 0.3", "0.3 -0.2 0.1", axis)]), tmp_path)


def test_two_joints_on_one_axis(tmp_path: Path) -> None:
    joints = [("0 0 0.4", "0 0 0", "0 0 1"), ("0 0 0.2", "0 0 0", "0 0 1"),
              ("0.3 0 0", "0 0 0", "0 1 0"), ("0.2 0.1 0", "0 0 0", "1 0 0")]  # fmt: skip
    _matches_pinocchio(_urdf(joints), tmp_path)
    tilted = [("0 0 0.4", "0 0 0", "1 0 0"), ("0.2 0 0", "0 0 0", "1 0 0"),
              ("0.3 0 0.1", "0 0 0", "0 0 1")]  # coaxial along x  # fmt: skip
    _matches_pinocchio(_urdf(tilted), tmp_path)
    along_y = [("0 0 0.4", "0 0 0", "0 1 0"), ("0 0.2 0", "0 0 0", "0 1 0"),
               ("0.3 0 0.1", "0 0 0", "0 0 1")]  # fmt: skip
    _matches_pinocchio(_urdf(along_y), tmp_path)


def test_axes_that_meet_at_sixty_degrees(tmp_path: Path) -> None:
    s = np.sin(np.radians(60.0))
    joints = [("0 0 0.3", "0 0 0", "0 0 1"), ("0 0 0.2", "0 0 0", f"0 {s:.15f} 0.5"),
              ("0.25 0 0", "0 0 0", "0 1 0")]  # fmt: skip
    _matches_pinocchio(_urdf(joints), tmp_path)


def test_parallel_first_axes(tmp_path: Path) -> None:
    joints = [("0 0 0.3", "0 0 0", "0 0 1"), ("0.35 0 0.05", "0 0 0", "0 0 1"),
              ("0.3 0 0", "0 0 0", "0 0 1"), ("0 0 -0.1", "0 0 0", "1 0 0")]  # a SCARA  # fmt: skip
    _matches_pinocchio(_urdf(joints), tmp_path)
    close = [("0 0 0.3", "0 0 0", "0 0 1"), ("0.0005 0 0.05", "0 0 0", "0 0 1"),
             ("0.3 0 0", "0 0 0", "0 1 0")]  # parallel axes half a millimetre apart  # fmt: skip
    _matches_pinocchio(_urdf(close), tmp_path)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "x.urdf"
    path.write_text(text)
    return path


ARM = [("0 0 0.4", "0 0 0", "0 0 1"), ("0.1 0 0", "0 0 0", "0 1 0"), ("0.5 0 0", "0 0 0", "0 1 0")]


def test_limits_default_to_half_a_turn_each_way(tmp_path: Path) -> None:
    read = robot_from_urdf(_write(tmp_path, _urdf(ARM, limit='<limit lower="-1.5" upper="2"/>')))
    np.testing.assert_array_equal(read.q_min, -1.5)
    np.testing.assert_array_equal(read.q_max, 2.0)
    for kind, limit in (("revolute", "<limit/>"), ("revolute", ""),
                        ("continuous", '<limit lower="-1" upper="1"/>')):  # fmt: skip
        robot = robot_from_urdf(_write(tmp_path, _urdf(ARM, kind=kind, limit=limit)))
        np.testing.assert_array_equal(robot.q_min, -np.pi)
        np.testing.assert_array_equal(robot.q_max, np.pi)


def test_a_mimic_joint_is_named_with_its_defaults(tmp_path: Path) -> None:
    text = _urdf(ARM).replace(f"{LIMIT}</joint>", f"{LIMIT}<mimic/></joint>", 1)
    with pytest.raises(RobotFileError) as err:
        robot_from_urdf(_write(tmp_path, text))
    assert str(err.value) == (
        f"{tmp_path / 'x.urdf'}: joint 'j1' of the chain mimics joint '?' (multiplier 1, offset "
        "0); robcal models every joint of a chain as driven on its own, so it cannot calibrate a "
        "coupled one: describe the robot without the <mimic> joint (a robot YAML file, or a URDF "
        "whose chain has only independent joints)"
    )
    text = text.replace("<mimic/>", '<mimic joint="j0" multiplier="2.5" offset="0.1"/>')
    with pytest.raises(RobotFileError, match=r"mimics joint 'j0' \(multiplier 2.5, offset 0.1\)"):
        robot_from_urdf(_write(tmp_path, text))


def test_malformed_joints_are_named(tmp_path: Path) -> None:
    where = tmp_path / "x.urdf"
    no_child = '<robot name="b"><link name="a"/><joint name="j"><parent link="a"/></joint></robot>'
    no_parent = '<robot name="b"><link name="a"/><joint name="j"><child link="a"/></joint></robot>'
    for text in (no_child, no_parent):
        with pytest.raises(RobotFileError) as err:
            robot_from_urdf(_write(tmp_path, text))
        assert str(err.value) == f"{where}: joint 'j' needs a parent and a child"
    loop = ('<robot name="b"><link name="a"/><link name="b"/><joint name="j1" type="revolute">'
            '<parent link="a"/><child link="b"/></joint><joint name="j2" type="revolute">'
            '<parent link="b"/><child link="a"/></joint></robot>')  # fmt: skip
    with pytest.raises(RobotFileError) as err:
        robot_from_urdf(_write(tmp_path, loop))
    assert str(err.value) == f"{where}: expected one root link, found []"
    short = _urdf(ARM).replace('xyz="0.1 0 0"', 'xyz="0.1 0"', 1)
    with pytest.raises(RobotFileError) as err:
        robot_from_urdf(_write(tmp_path, short))
    assert str(err.value) == f"{where} joint 'j2' origin xyz: expected 3 numbers, got '0.1 0'"
    bad = _urdf(ARM).replace('rpy="0 0 0"', 'rpy="0 a 0"', 1)
    with pytest.raises(RobotFileError, match=r"origin rpy: expected 3 numbers, got '0 a 0'$"):
        robot_from_urdf(_write(tmp_path, bad))
    zero = _urdf(ARM).replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', 1)
    with pytest.raises(RobotFileError) as err:
        robot_from_urdf(_write(tmp_path, zero))
    assert str(err.value) == f"{where}: joint 'j2' has a zero axis"


def test_an_origin_without_rpy_and_a_joint_without_axis(tmp_path: Path) -> None:
    text = _urdf(ARM).replace(' rpy="0 0 0"', "").replace('<axis xyz="0 0 1"/>', "", 1)
    robot = robot_from_urdf(_write(tmp_path, text))  # URDF's defaults: rpy 0, axis x
    with_defaults = _urdf([("0 0 0.4", "0 0 0", "1 0 0"), *ARM[1:]])
    assert np.allclose(robot.a, robot_from_urdf(_write(tmp_path, with_defaults)).a)
    _matches_pinocchio(text, tmp_path)
