"""URDF to MDH: the converted robot's forward kinematics equal the URDF's (pinocchio), 1e-9 mm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import perturbed
from robcal.errors import RobotFileError
from robcal.io import builtin_names, load_robot, robot_to_urdf
from robcal.io.urdf_import import robot_from_urdf
from robcal.kinematics import tool_points
from robcal.robot import parallel_betas

pin = pytest.importorskip("pinocchio")


def _pin_tool(urdf: str, link: str, q: np.ndarray) -> np.ndarray:
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    fid = model.getFrameId(link)
    out = []
    for qi in q:
        pin.framesForwardKinematics(model, data, qi)
        out.append(data.oMf[fid].translation * 1000.0)
    return np.array(out)


def _random_urdf(rng: np.random.Generator) -> str:
    """Six revolute joints with random origins and axes, and a fixed tool link."""
    lines = ['<robot name="random">', '<link name="l0"/>']
    for j in range(1, 8):
        lines.append(f'<link name="l{j}"/>')
    for j in range(1, 7):
        xyz = " ".join(f"{v:.6f}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.6f}" for v in rng.uniform(-np.pi, np.pi, 3))
        axis = rng.normal(size=3)
        axis = " ".join(f"{v:.6f}" for v in axis / np.linalg.norm(axis))
        lines.append(f'<joint name="j{j}" type="revolute"><parent link="l{j - 1}"/>'
                     f'<child link="l{j}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                     '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')  # fmt: skip
    lines.append('<joint name="tool" type="fixed"><parent link="l6"/><child link="l7"/>'
                 '<origin xyz="0.01 -0.02 0.15" rpy="0.1 0.2 0.3"/></joint>')  # fmt: skip
    lines.append("</robot>")
    return "\n".join(lines)


@pytest.mark.parametrize("seed", range(4))
def test_random_urdf_chains(seed: int, tmp_path: Path) -> None:
    rng = np.random.default_rng(seed)
    urdf = _random_urdf(rng)
    path = tmp_path / "random.urdf"
    path.write_text(urdf)
    robot = robot_from_urdf(path)
    q = rng.uniform(-3, 3, (25, 6))
    np.testing.assert_allclose(tool_points(robot, q), _pin_tool(urdf, "l7", q), atol=1e-9)
    np.testing.assert_allclose(robot.q_min, -3.0)


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_robots_survive_export_and_import(name: str, tmp_path: Path) -> None:
    """Our own URDF of each robot (some with parallel axes), read back as MDH."""
    original = perturbed(load_robot(name), np.random.default_rng(1))
    nominal = load_robot(name).with_tool([10.0, 20.0, 130.0])
    for robot in (original, nominal):
        path = tmp_path / f"{name}.urdf"
        path.write_text(robot_to_urdf(robot))
        back = robot_from_urdf(path)
        q = np.random.default_rng(2).uniform(robot.q_min, robot.q_max, (25, 6))
        np.testing.assert_allclose(tool_points(back, q), tool_points(robot, q), atol=1e-9)
    # Parallel axes come back parallel, so beta can be offered for them.
    assert parallel_betas(robot_from_urdf(tmp_path / f"{name}.urdf")) == parallel_betas(nominal)


def test_branching_or_prismatic_urdf_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        '<robot name="b"><link name="a"/><link name="b"/><joint name="j" type="prismatic">'
        '<parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(RobotFileError, match="is prismatic"):
        robot_from_urdf(bad)
    branch = tmp_path / "branch.urdf"
    branch.write_text('<robot name="b"><link name="a"/><link name="b"/><link name="c"/>'
                      '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
                      '</joint><joint name="j2" type="revolute"><parent link="a"/>'
                      '<child link="c"/></joint></robot>')  # fmt: skip
    with pytest.raises(RobotFileError, match="branches"):
        robot_from_urdf(branch)


def test_cli_takes_a_urdf_robot(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from robcal.cli import app

    path = tmp_path / "ur5.urdf"
    path.write_text(robot_to_urdf(load_robot("ur5")))
    res = CliRunner().invoke(app, ["identifiability", "--robot", str(path), "--json"])
    assert res.exit_code == 0, res.output
    assert '"rank": ' in res.stdout


def test_a_urdf_in_millimetres_is_refused(tmp_path: Path) -> None:
    """URDF lengths are metres; a file written in mm would make a robot 1000x too large."""
    import re

    from robcal.errors import RobotFileError

    text = robot_to_urdf(load_robot("ur5"))

    def to_mm(match: re.Match[str]) -> str:
        return 'xyz="' + " ".join(f"{float(v) * 1000:g}" for v in match.group(1).split()) + '"'

    mm = re.sub(r'xyz="([^"]*)"', to_mm, text)
    assert mm != text
    path = tmp_path / "mm.urdf"
    path.write_text(mm)
    with pytest.raises(
        RobotFileError, match="URDF lengths are metres, so the file's look like mil"
    ):
        robot_from_urdf(path)
    (tmp_path / "m.urdf").write_text(text)
    robot_from_urdf(tmp_path / "m.urdf")  # the same file in metres reads
