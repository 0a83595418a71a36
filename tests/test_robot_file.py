from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from helpers import TWO_JOINT_YAML, perturbed, random_q
from robcal.cli import app
from robcal.errors import RobotFileError
from robcal.io import builtin_names, load_robot, parse_robot, robot_to_yaml
from robcal.kinematics import forward
from robcal.robot import Robot

GOOD = TWO_JOINT_YAML


def test_builtins_load_and_name_sources() -> None:
    assert {"er20_c10", "puma560", "irb140", "kr5"} <= set(builtin_names())
    for name in builtin_names():
        robot = load_robot(name)
        assert robot.n_joints == 6
        assert robot.source, f"{name} must name its source"


def test_er20_matches_seed_table1(er20: Robot) -> None:
    np.testing.assert_allclose(np.degrees(er20.alpha), [0, 90, 0, -90, 90, -90])
    np.testing.assert_allclose(er20.a, [0, 166.605, -782.27, -138.826, 0, 0])
    np.testing.assert_allclose(np.degrees(er20.theta), [0, -90, 0, 0, 0, 0])
    np.testing.assert_allclose(er20.d, [504, 0, 0, 761.35, 0, 125])


def test_units_are_applied() -> None:
    r_mm = parse_robot(GOOD, "good.yaml")
    r_m = parse_robot(
        GOOD.replace("length: mm", "length: m")
        .replace("[300, 0]", "[0.3, 0]")
        .replace("[0, 100]", "[0, 0.1]")
        .replace("angle: deg", "angle: rad")
        .replace("[0, 90]\n", f"[0, {np.pi / 2}]\n")
        .replace("[0, -90]", f"[0, {-np.pi / 2}]")
        .replace("{min: [-90, -90], max: [90, 90]}", "{min: [-1.5, -1.5], max: [1.5, 1.5]}"),
        "m.yaml",
    )
    np.testing.assert_allclose(r_m.to_vector(), r_mm.to_vector(), atol=1e-9)


def test_yaml_round_trip(builtin: Robot, rng: np.random.Generator) -> None:
    robot = perturbed(builtin, rng, beta=True)
    again = parse_robot(robot_to_yaml(robot), "round-trip")
    q = random_q(robot, rng, 20)
    np.testing.assert_allclose(forward(again, q), forward(robot, q), atol=1e-7)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("  d: [300, 0]\n", ""), "good.yaml: missing field 'mdh.d'"),
        (("a: [0, 100]", "a: [0, abc]"), "good.yaml: field 'mdh.a[1]' must be a number, got 'abc'"),
        (("length: mm", "length: inch"), "field 'units.length' is 'inch'; expected one of mm, m"),
        (("min: [-90, -90]", "min: [-90, 100]"), "joint 2 has limits.min 100 above limits.max 90"),
        (("theta: [0, -90]", "theta: [0, -90, 0]"), "field 'mdh.theta' has 3 values, expected 2"),
    ],
)
def test_bad_robot_files(edit: tuple[str, str], message: str, tmp_path: Path) -> None:
    text = GOOD.replace(*edit)
    assert text != GOOD
    with pytest.raises(RobotFileError) as info:
        parse_robot(text, "good.yaml")
    assert message in str(info.value)
    # The CLI prints the same message on one line and exits with status 2.
    path = tmp_path / "good.yaml"
    path.write_text(text)
    result = CliRunner().invoke(app, ["identifiability", "--robot", str(path)])
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robcal: error:")
    assert message.split(": ", 1)[-1] in lines[0]


def test_missing_file_names_the_builtins() -> None:
    with pytest.raises(RobotFileError, match=r"no such robot file.*er20_c10"):
        load_robot("no_such_robot")
