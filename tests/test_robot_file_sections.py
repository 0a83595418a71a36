"""Robot files: the optional sections (compliance, gravity, masses, base and tool) read in the
file's units and refused with messages that name the file and the field, and the file that
``robot_to_yaml`` writes (its field order, flow-style lists, and no empty or default fields)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from helpers import TWO_JOINT_YAML
from robcal.errors import RobotFileError
from robcal.io import load_robot, parse_robot, robot_to_yaml


def _error(text: str) -> str:
    with pytest.raises(RobotFileError) as err:
        parse_robot(text, "r.yaml")
    return str(err.value)


# --- compliance -------------------------------------------------------------------------------
def test_compliance_is_read_in_either_unit() -> None:
    text = TWO_JOINT_YAML + "compliance: {unit: rad/(N m), values: [2e-6, 0]}\n"
    np.testing.assert_array_equal(parse_robot(text, "r.yaml").compliance, [2e-6, 0.0])
    # 1 deg/(kN m): a degree (pi / 180 rad) per 1000 N m
    text = TWO_JOINT_YAML + "compliance: {unit: deg/(kN m), values: [1, 0.5]}\n"
    per_nm = np.pi / 180.0 / 1000.0
    np.testing.assert_allclose(
        parse_robot(text, "r.yaml").compliance, [per_nm, 0.5 * per_nm], rtol=1e-15
    )
    np.testing.assert_array_equal(parse_robot(TWO_JOINT_YAML, "r.yaml").compliance, [0.0, 0.0])


@pytest.mark.parametrize(
    "section",
    [
        "{unit: rad/(N m), values: [0, 0], source: CAD}",
        "{unit: rad/(N m)}",
        "{values: [0, 0]}",
        "[0, 0]",
    ],
)
def test_a_compliance_section_of_other_keys_is_refused(section: str) -> None:
    assert _error(TWO_JOINT_YAML + f"compliance: {section}\n") == (
        "r.yaml: field 'compliance' must be {unit: rad/(N m), values: [one per joint]}"
    )


def test_compliance_unit_and_values_errors_name_the_field() -> None:
    bad_unit = TWO_JOINT_YAML + "compliance: {unit: N m, values: [0, 0]}\n"
    assert _error(bad_unit) == (
        "r.yaml: field 'compliance.unit' must be one of rad/(N m), deg/(kN m), got 'N m'"
    )
    three = TWO_JOINT_YAML + "compliance: {unit: rad/(N m), values: [0, 0, 0]}\n"
    assert _error(three).startswith(
        "r.yaml: field 'compliance.values' has 3 values, expected 2 (one per joint"
    )
    text = TWO_JOINT_YAML + "compliance: {unit: rad/(N m), values: [0, stiff]}\n"
    assert _error(text) == "r.yaml: field 'compliance.values[1]' must be a number, got 'stiff'"


def test_compliance_is_written_in_rad_per_newton_metre() -> None:
    robot = parse_robot(TWO_JOINT_YAML + "compliance: {unit: deg/(kN m), values: [1, 0]}\n", "r")
    written = yaml.safe_load(robot_to_yaml(robot))["compliance"]
    assert written == {"unit": "rad/(N m)", "values": [float(f"{np.pi / 180e3:.12g}"), 0.0]}
    np.testing.assert_allclose(
        parse_robot(robot_to_yaml(robot), "r").compliance, robot.compliance, rtol=1e-11
    )
    rigid = yaml.safe_load(robot_to_yaml(parse_robot(TWO_JOINT_YAML, "r")))
    assert "compliance" not in rigid  # a rigid robot's file states none


# --- gravity ----------------------------------------------------------------------------------
def test_gravity_keeps_each_component_in_its_place() -> None:
    robot = parse_robot(TWO_JOINT_YAML + "gravity: [1.5, -2.5, -9.0]\n", "r.yaml")
    assert robot.gravity == (1.5, -2.5, -9.0)
    again = parse_robot(robot_to_yaml(robot), "r.yaml")
    assert again.gravity == (1.5, -2.5, -9.0)
    text = TWO_JOINT_YAML + "gravity: [0, down, -9.8]\n"
    assert _error(text) == "r.yaml: field 'gravity[1]' must be a number, got 'down'"


# --- masses -----------------------------------------------------------------------------------
LINKS = "    - {mass: 1, com: [0, 0, 0]}\n    - {mass: 2, com: [1, 2, 3]}\n"


def test_masses_without_a_source_have_none() -> None:
    assert parse_robot(TWO_JOINT_YAML, "r.yaml").mass_source == ""
    for source in ("", "  source:\n", '  source: ""\n'):
        robot = parse_robot(TWO_JOINT_YAML + "masses:\n" + source + "  links:\n" + LINKS, "r")
        assert robot.mass_source == "" and [m.mass for m in robot.masses] == [1.0, 2.0]
        written = yaml.safe_load(robot_to_yaml(robot))["masses"]
        assert set(written) == {"links"}  # no empty source line


def test_mass_section_errors_name_the_file_and_field() -> None:
    plain = TWO_JOINT_YAML + "masses:\n    - {mass: 1, com: [0, 0, 0]}\n"
    assert _error(plain).startswith(
        "r.yaml: field 'masses' has 1 entries, expected 2 (one per joint"
    )
    assert _error(TWO_JOINT_YAML + "masses: {source: CAD}\n") == (
        "r.yaml: missing field 'masses.links'"
    )
    assert _error(TWO_JOINT_YAML + "masses: {links: 12}\n") == (
        "r.yaml: field 'masses.links' must list one {mass, com} per link"
    )
    assert _error(TWO_JOINT_YAML + "masses: 12\n") == (
        "r.yaml: field 'masses' must list one {mass, com} per link"
    )
    text = TWO_JOINT_YAML + "masses:\n  links:\n" + LINKS.replace("mass: 2", "mass: -2")
    assert _error(text) == "r.yaml: field 'masses.links[1].mass' must be 0 kg or more, got -2"


# --- base and tool ----------------------------------------------------------------------------
def test_base_and_tool_errors_name_the_field_in_the_files_units() -> None:
    assert _error(TWO_JOINT_YAML + "tool: 150\n") == (
        "r.yaml: field 'tool' must map x, y, z to numbers"
    )
    assert _error(TWO_JOINT_YAML + "base: [0, 0]\n") == (
        "r.yaml: field 'base' must map x, y, z, rx, ry, rz to numbers"
    )
    assert _error(TWO_JOINT_YAML + "base: {rz: abc}\n") == (
        "r.yaml: field 'base.rz' must be a number, got 'abc'"
    )
    metres = (
        TWO_JOINT_YAML.replace("length: mm", "length: m")
        .replace("[300, 0]", "[0.3, 0]")
        .replace("[0, 100]", "[0, 0.1]")
    )
    assert _error(metres + "tool: {z: 30}\n") == (
        "r.yaml: field 'tool.z' is 30 m (30000 mm), beyond 20 m: implausible for a robot; "
        "check units.length (the file says m)"
    )
    radians = (
        TWO_JOINT_YAML.replace("angle: deg", "angle: rad")
        .replace("{min: [-90, -90], max: [90, 90]}", "{min: [-1.5, -1.5], max: [1.5, 1.5]}")
        .replace("[0, 90]\n", "[0, 1.5]\n")
        .replace("[0, -90]", "[0, -1.5]")
    )
    assert _error(radians + "base: {ry: 90}\n") == (
        "r.yaml: field 'base.ry' is 90 rad, beyond 2 pi rad: it looks like degrees; the file "
        "says units.angle: rad"
    )
    # an empty section is the zero offset
    assert np.all(parse_robot(TWO_JOINT_YAML + "tool:\nbase:\n", "r").tool == 0.0)


# --- the file robot_to_yaml writes --------------------------------------------------------------
def test_the_written_file_keeps_the_readers_order_in_flow_style() -> None:
    robot = load_robot("er20_c10")
    text = robot_to_yaml(robot)
    doc = yaml.safe_load(text)
    assert list(doc)[:10] == [
        *("name", "description", "source", "convention", "units", "joints", "mdh", "limits"),
        *("base", "tool"),
    ]
    assert list(doc["mdh"]) == ["alpha", "a", "theta", "d"]  # no beta when there is none
    assert list(doc["units"]) == ["length", "angle"] and list(doc["limits"]) == ["min", "max"]
    assert "  alpha: [0.0, 90.0, 0.0, -90.0, 90.0, -90.0]\n" in text  # one line per field
    assert doc["description"] == ""
    assert yaml.safe_load(robot_to_yaml(robot, "after calibration"))["description"] == (
        "after calibration"
    )
    tilted = replace(robot, beta=np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0]))
    written = yaml.safe_load(robot_to_yaml(tilted))["mdh"]
    assert list(written) == ["alpha", "a", "theta", "d", "beta"]


# --- plausible ranges, at each limit and one step beyond -----------------------------------------
def _two(a1: float = 100.0, d0: float = 300.0, tool: str = "") -> str:
    text = TWO_JOINT_YAML.replace("[0, 100]", f"[0, {a1!r}]").replace("[300, 0]", f"[{d0!r}, 0]")
    return text + tool


def test_a_length_of_20_m_is_the_largest_read() -> None:
    assert parse_robot(_two(d0=20_000.0), "r").d[0] == 20_000.0
    beyond = float(np.nextafter(20_000.0, np.inf))
    assert _error(_two(d0=beyond)) == (
        "r.yaml: field 'mdh.d[0]' is 20000 mm, beyond 20 m: implausible for a robot; check "
        "units.length (the file says mm)"
    )
    metres = _two(a1=0.1, d0=20.0).replace("length: mm", "length: m")
    assert parse_robot(metres, "r").d[0] == 20_000.0
    assert _error(_two(a1=0.1, d0=beyond / 1000.0).replace("length: mm", "length: m")) == (
        "r.yaml: field 'mdh.d[0]' is 20 m (20000 mm), beyond 20 m: implausible for a robot; "
        "check units.length (the file says m)"
    )


def test_a_reach_of_20_mm_to_50_m_is_read() -> None:
    # reach = sum |a| + sum |d| + |tool|: a 20 mm tool on joints of no length, and 20 + 20 + 10 m
    assert parse_robot(_two(a1=0.0, d0=0.0, tool="tool: {z: 20}\n"), "r").tool[2] == 20.0
    step = repr(float(np.nextafter(20.0, 0.0)))
    small = _error(_two(a1=0.0, d0=0.0, tool=f"tool: {{z: {step}}}\n"))
    assert small.startswith("r.yaml: reach 20 mm is implausible for a robot")
    big = _two(a1=20_000.0, d0=20_000.0, tool="tool: {x: 6000, y: 8000}\n")
    assert parse_robot(big, "r").tool[1] == 8000.0
    over = _two(a1=20_000.0, d0=20_000.0, tool="tool: {x: 6000, y: 8000.00000001}\n")
    assert _error(over).startswith("r.yaml: reach 5e+04 mm is implausible for a robot")


def test_an_angle_of_a_turn_and_limits_of_two_turns_are_the_largest_read() -> None:
    turn = TWO_JOINT_YAML.replace("alpha: [0, 90]", "alpha: [0, 360.0]")
    assert parse_robot(turn, "r").alpha[1] == pytest.approx(2 * np.pi, rel=1e-15)
    over = float(np.nextafter(360.0, np.inf))
    assert _error(turn.replace("360.0", repr(over))) == (
        "r.yaml: field 'mdh.alpha[1]' is 360 deg, beyond 360 deg: implausible for a robot"
    )
    two = TWO_JOINT_YAML.replace("max: [90, 90]", "max: [90, 720.0]")
    assert parse_robot(two, "r").q_max[1] == pytest.approx(4 * np.pi, rel=1e-15)
    assert _error(two.replace("720.0", repr(float(np.nextafter(720.0, np.inf))))) == (
        "r.yaml: field 'limits.max[1]' is 720 deg, beyond 720 deg: implausible for a robot"
    )
    rad = (
        TWO_JOINT_YAML.replace("angle: deg", "angle: rad")
        .replace("[0, 90]\n", f"[0, {2 * np.pi!r}]\n")
        .replace("[0, -90]", "[0, -1.5]")
        .replace("{min: [-90, -90], max: [90, 90]}", f"{{min: [-1, -1], max: [1, {4 * np.pi!r}]}}")
    )
    robot = parse_robot(rad, "r")
    assert robot.alpha[1] == 2 * np.pi and robot.q_max[1] == 4 * np.pi
    alpha_over = rad.replace(f"[0, {2 * np.pi!r}]", f"[0, {float(np.nextafter(2 * np.pi, 7))!r}]")
    assert _error(alpha_over) == (
        "r.yaml: field 'mdh.alpha[1]' is 6.28319 rad, beyond 2 pi rad: it looks like degrees; "
        "the file says units.angle: rad"
    )
    limit_over = rad.replace(f"{4 * np.pi!r}]}}", f"{float(np.nextafter(4 * np.pi, 13))!r}]}}")
    assert _error(limit_over) == (
        "r.yaml: field 'limits.max[1]' is 12.5664 rad, beyond 4 pi rad: it looks like degrees; "
        "the file says units.angle: rad"
    )


def test_limit_section_errors_name_the_field() -> None:
    no_limits = TWO_JOINT_YAML.replace("limits: {min: [-90, -90], max: [90, 90]}\n", "")
    assert _error(no_limits) == "r.yaml: missing field 'limits'"
    assert _error(TWO_JOINT_YAML.replace(", max: [90, 90]", "")) == (
        "r.yaml: missing field 'limits.max'"
    )
    assert _error(TWO_JOINT_YAML.replace("max: [90, 90]", "max: [90, 90, 90]")).startswith(
        "r.yaml: field 'limits.max' has 3 values, expected 2 (one per joint"
    )
    assert _error(TWO_JOINT_YAML.replace("min: [-90, -90]", "min: [-90, low]")) == (
        "r.yaml: field 'limits.min[1]' must be a number, got 'low'"
    )


def test_mdh_section_errors_name_the_field() -> None:
    assert _error(TWO_JOINT_YAML.replace("a: [0, 100]", "a: 100")) == (
        "r.yaml: field 'mdh.a' must be a list of numbers, got 100"
    )
    no_mdh = "name: two\nunits: {length: mm, angle: deg}\nlimits: {min: [-90], max: [90]}\n"
    assert _error(no_mdh) == "r.yaml: missing field 'mdh'"
    assert _error(TWO_JOINT_YAML.replace("  alpha: [0, 90]\n", "")) == (
        "r.yaml: missing field 'mdh.alpha'"
    )
    assert _error(TWO_JOINT_YAML.replace("alpha: [0, 90]", "alpha: [0, right]")) == (
        "r.yaml: field 'mdh.alpha[1]' must be a number, got 'right'"
    )
    empty = "name: e\nunits: {length: mm, angle: deg}\nmdh: {alpha: [], a: [], theta: [], d: []}\n"
    assert _error(empty) == "r.yaml: field 'mdh.alpha' is empty; a robot needs joints"
    beta = TWO_JOINT_YAML.replace("  d: [300, 0]\n", "  d: [300, 0]\n  beta: [0, 1, 0]\n")
    assert _error(beta).startswith(
        "r.yaml: field 'mdh.beta' has 3 values, expected 2 (one per joint"
    )
    assert _error(beta.replace("[0, 1, 0]", "[0, tilt]")) == (
        "r.yaml: field 'mdh.beta[1]' must be a number, got 'tilt'"
    )


def test_a_one_joint_robot_is_read() -> None:
    one = (
        "name: one\nunits: {length: mm, angle: deg}\nmdh: {alpha: [0], a: [0], theta: [0], "
        "d: [400]}\nlimits: {min: [-170], max: [170]}\ntool: {x: 100}\n"
    )
    robot = parse_robot(one, "one.yaml")
    assert robot.n_joints == 1 and robot.d[0] == 400.0 and robot.joint_names == ("j1",)


# --- load_robot: files by suffix, and their text as UTF-8 ----------------------------------------
URDF = """<robot name="arm"><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>
<joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/>
 <origin xyz="0 0 0.4"/><axis xyz="0 0 1"/>
 <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
 <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
 <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="tool" type="fixed"><parent link="l2"/><child link="l3"/>
 <origin xyz="0.2 0 0.05"/></joint></robot>
"""


@pytest.mark.parametrize("name", ["arm.urdf", "arm.URDF"])
def test_a_urdf_file_is_read_as_urdf_whatever_its_suffixs_case(name: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from robcal.io.urdf_import import robot_from_urdf
    from robcal.kinematics import tool_points

    path = tmp_path / name
    path.write_text(URDF)
    robot = load_robot(path)
    assert robot.n_joints == 2 and robot.q_max[0] == 3.0
    q = np.array([[0.0, 0.0], [0.5, -1.0]])
    np.testing.assert_allclose(tool_points(robot, q), tool_points(robot_from_urdf(path), q))
    np.testing.assert_allclose(tool_points(robot, q)[0], [500.0, 0.0, 450.0], atol=1e-9)


def test_a_missing_robot_file_lists_the_builtins(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from robcal.io import builtin_names

    missing = tmp_path / "arm.urdf"
    with pytest.raises(RobotFileError) as err:
        load_robot(missing)
    assert str(err.value) == (
        f"{missing}: no such robot file and no built-in robot of that name (built-in: "
        f"{', '.join(sorted(builtin_names()))})"
    )
    assert {"er20_c10", "ur5"} <= set(builtin_names())


@pytest.mark.slow
def test_a_robot_file_is_read_as_utf8_under_an_ascii_locale(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A file's text is UTF-8 whatever the locale: a source naming a firm with an umlaut reads
    under LC_ALL=C with Python's locale coercion and UTF-8 mode off (an ASCII locale)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import robcal

    path = tmp_path / "r.yaml"
    path.write_text(TWO_JOINT_YAML + "source: Dürr Systems, ±0.1 mm\n", encoding="utf-8")
    env = dict(os.environ, LC_ALL="C", PYTHONCOERCECLOCALE="0", PYTHONUTF8="0")
    env["PYTHONIOENCODING"] = "utf-8"
    env["PYTHONPATH"] = str(Path(robcal.__file__).resolve().parents[1])
    code = "import sys; from robcal.io import load_robot; print(load_robot(sys.argv[1]).source)"
    done = subprocess.run([sys.executable, "-c", code, str(path)], env=env, capture_output=True,
                          text=True, encoding="utf-8", check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "Dürr Systems, ±0.1 mm"


def test_a_missing_unit_is_named() -> None:
    assert _error(TWO_JOINT_YAML.replace("length: mm, ", "")) == (
        "r.yaml: missing field 'units.length'"
    )
    assert _error(TWO_JOINT_YAML.replace(", angle: deg", "")) == (
        "r.yaml: missing field 'units.angle'"
    )


def test_the_document_and_its_name_are_checked() -> None:
    msg = _error("name: two\nmdh: [unclosed\n")
    assert msg.startswith("r.yaml: not valid YAML (") and "\n" not in msg
    assert "line 2" in msg  # the parser's own position, kept on the one line
    assert _error("- j1\n- j2\n") == (
        "r.yaml: expected a mapping with fields name, units, mdh, limits"
    )
    assert _error(TWO_JOINT_YAML + "convention: dh\n") == (
        "r.yaml: field 'convention' is 'dh'; expected 'mdh'"
    )
    assert parse_robot(TWO_JOINT_YAML + "convention: mdh\n", "r").name == "two"
    assert _error(TWO_JOINT_YAML.replace("name: two\n", "")) == "r.yaml: missing field 'name'"
    assert parse_robot(TWO_JOINT_YAML.replace("name: two", "name: 560"), "r").name == "560"


def test_units_and_joint_names_are_checked() -> None:
    assert _error(TWO_JOINT_YAML.replace("units: {length: mm, angle: deg}\n", "")) == (
        "r.yaml: missing field 'units'"
    )
    assert _error(TWO_JOINT_YAML.replace("length: mm", "length: inch")) == (
        "r.yaml: field 'units.length' is 'inch'; expected one of mm, m"
    )
    assert _error(TWO_JOINT_YAML.replace("angle: deg", "angle: grad")) == (
        "r.yaml: field 'units.angle' is 'grad'; expected one of deg, rad"
    )
    assert parse_robot(TWO_JOINT_YAML, "r").joint_names == ("j1", "j2")
    named = parse_robot(TWO_JOINT_YAML + "joints: [waist, shoulder]\n", "r")
    assert named.joint_names == ("waist", "shoulder")
    for joints in ("[waist]", "ab"):  # one name short; a text of two letters is no list
        assert _error(TWO_JOINT_YAML + f"joints: {joints}\n") == (
            "r.yaml: field 'joints' must list 2 joint names"
        )


def test_a_robots_source_is_read_and_none_is_empty() -> None:
    assert parse_robot(TWO_JOINT_YAML, "r").source == ""
    cited = parse_robot(TWO_JOINT_YAML + "source: the maker's data sheet, table 2\n", "r")
    assert cited.source == "the maker's data sheet, table 2"


def test_base_and_tool_in_metres_are_read_in_mm_and_tiny_limits_look_like_radians() -> None:
    metres = (
        TWO_JOINT_YAML.replace("length: mm", "length: m")
        .replace("[300, 0]", "[0.3, 0]")
        .replace("[0, 100]", "[0, 0.1]")
    )
    robot = parse_robot(metres + "tool: {z: 0.15}\nbase: {x: -0.25}\n", "r")
    assert robot.tool[2] == pytest.approx(150.0, rel=1e-15)
    assert robot.base[0] == pytest.approx(-250.0, rel=1e-15)
    tiny = TWO_JOINT_YAML.replace(
        "{min: [-90, -90], max: [90, 90]}", "{min: [-0.5, -0.5], max: [0.5, 0.5]}"
    )
    assert "look like radians: every limit lies within +-6.3" in _error(tiny)
