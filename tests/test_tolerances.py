"""Tolerances: the defaults on a robot's records, ``--tolerance`` text (display units in, internal
out; mixed blocks split by unit), the precedence of name over block over kind, and the robot
file's ``tolerance`` section (file units, errors by field, the YAML round trip)."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import TWO_JOINT_YAML
from robcal.errors import InputError, RobotFileError
from robcal.io.robot_file import parse_robot, robot_to_yaml
from robcal.parameters import (
    DEFAULT_TOLERANCES,
    Parameter,
    default_tolerance,
    parse_tolerances,
    with_tolerances,
)
from robcal.robot import Robot

DEG = np.pi / 180.0

TWO = TWO_JOINT_YAML

TWO_M_RAD = """
name: two
units: {length: m, angle: rad}
mdh:
  alpha: [0, 1.5707963267948966]
  a: [0, 0.1]
  theta: [0, -1.5707963267948966]
  d: [0.3, 0]
limits: {min: [-1.5, -1.5], max: [1.5, 1.5]}
"""


def _tol(records: list[Parameter]) -> dict[str, float | None]:
    return {r.name: r.tolerance for r in records}


def _applied(robot: Robot, text: str) -> dict[str, float | None]:
    records = robot.parameters()
    return _tol(with_tolerances(records, parse_tolerances(text, records)))


def _with_section(section: str, base: str = TWO) -> Robot:
    return parse_robot(base + "tolerance:\n" + section, "two.yaml")


# --- defaults ----------------------------------------------------------------------------------
def test_defaults_on_the_robots_records(er20: Robot) -> None:
    """alpha/beta/theta 0.3 deg, a/d 2 mm; base and tool free."""
    tol = _tol(er20.parameters())
    for j in range(6):
        assert tol[f"alpha[{j}]"] == pytest.approx(0.3 * DEG, rel=1e-15)
        assert tol[f"a[{j}]"] == 2.0
        assert tol[f"theta[{j + 1}]"] == pytest.approx(0.3 * DEG, rel=1e-15)
        assert tol[f"d[{j + 1}]"] == 2.0
        assert tol[f"beta[{j}]"] == pytest.approx(0.3 * DEG, rel=1e-15)
    for name in (
        "base.x",
        "base.y",
        "base.z",
        "base.rx",
        "base.ry",
        "base.rz",
        "tool.x",
        "tool.y",
        "tool.z",
    ):
        assert tol[name] is None, name
    assert default_tolerance("a", "length") == DEFAULT_TOLERANCES[("a", "length")] == 2.0
    assert default_tolerance("a", "angle") is None and default_tolerance("tool", "length") is None


# --- parse_tolerances --------------------------------------------------------------------------
def test_values_are_read_in_mm_and_deg_and_kept_in_mm_and_rad(er20: Robot) -> None:
    """a=1 is 1 mm, alpha=0.1 is 0.1 deg (in rad), d[4]=0.5 mm, tool=free."""
    entries = parse_tolerances(" a=1, alpha = 0.1 ,d[4]=0.5,tool=free,,", er20.parameters())
    assert entries[0] == ("a", 1.0)
    assert entries[1][0] == "alpha" and entries[1][1] == pytest.approx(0.1 * DEG, rel=1e-15)
    assert entries[2:] == (("d[4]", 0.5), ("tool", None))
    tol = _applied(er20, "a=1,alpha=0.1,d[4]=0.5,theta[2]=0.05")
    assert tol["a[3]"] == 1.0 and tol["d[4]"] == 0.5 and tol["d[3]"] == 2.0
    assert tol["alpha[5]"] == pytest.approx(0.1 * DEG) and tol["theta[2]"] == pytest.approx(
        0.05 * DEG
    )
    assert tol["theta[3]"] == pytest.approx(0.3 * DEG)  # untouched: the default


def test_free_and_none_remove_a_tolerance(er20: Robot) -> None:
    """free / none (any case) drop the prior of a block, a kind or one name."""
    tol = _applied(er20, "d=free,alpha[2]=None,angle=NONE")
    assert all(tol[f"d[{j}]"] is None for j in range(1, 7))
    assert all(tol[f"theta[{j}]"] is None for j in range(1, 7)) and tol["alpha[2]"] is None
    assert tol["a[2]"] == 2.0


def test_a_kind_key_applies_to_every_block_of_that_kind(er20: Robot) -> None:
    """length=3: every length, tool and base included; angles keep their defaults."""
    tol = _applied(er20, "length=3")
    assert tol["a[1]"] == tol["d[6]"] == tol["tool.z"] == tol["base.x"] == 3.0
    assert tol["base.rz"] is None and tol["alpha[1]"] == pytest.approx(0.3 * DEG)


def test_a_block_of_mixed_kinds_is_split_by_unit(er20: Robot) -> None:
    """base=1: base.x/y/z 1 mm and base.rx/ry/rz 1 deg."""
    entries = parse_tolerances("base=1", er20.parameters())
    names = [k for k, _ in entries]
    assert sorted(names) == sorted(["base.x", "base.y", "base.z", "base.rx", "base.ry", "base.rz"])
    tol = _applied(er20, "base=1")
    assert tol["base.x"] == tol["base.y"] == tol["base.z"] == 1.0
    for axis in ("rx", "ry", "rz"):
        assert tol[f"base.{axis}"] == pytest.approx(DEG, rel=1e-15)
    tol = _applied(er20, "base=free,length=4")
    assert tol["base.x"] is None and tol["base.rx"] is None and tol["tool.x"] == 4.0


@pytest.mark.parametrize("text", ["base.x=5,base=1", "base=1,base.x=5"])
def test_a_name_beats_its_mixed_block_in_either_order(er20: Robot, text: str) -> None:
    """base.x=5 with base=1: base.x is 5 mm, the other base entries 1 mm / 1 deg."""
    tol = _applied(er20, text)
    assert tol["base.x"] == 5.0 and tol["base.y"] == 1.0
    assert tol["base.rx"] == pytest.approx(DEG)


@pytest.mark.parametrize(
    "text",
    ["d[4]=0.5,d=1,length=3", "length=3,d=1,d[4]=0.5", "d=1,d[4]=0.5,length=3",
     "d[4]=0.5,length=3,d=1"],
)  # fmt: skip
def test_name_beats_block_beats_kind_whatever_the_order(er20: Robot, text: str) -> None:
    """d[4] by name 0.5, the other d's by block 1, every other length by kind 3."""
    tol = _applied(er20, text)
    assert tol["d[4]"] == 0.5
    assert tol["d[1]"] == tol["d[6]"] == 1.0
    assert tol["a[2]"] == tol["tool.y"] == 3.0


def test_with_tolerances_precedence_on_plain_entries() -> None:
    """with_tolerances itself: same rank, the later entry wins; other ranks by rank."""
    records = [
        Parameter("d[4]", "length", "d", 4, 0.0, 2.0),
        Parameter("d[5]", "length", "d", 5),
        Parameter("alpha[1]", "angle", "alpha", 2, 0.0, 0.01),
    ]
    out = _tol(
        with_tolerances(
            records, [("d[4]", 0.5), ("length", 7.0), ("d", 1.0), ("d", 1.5), ("d[4]", 0.25)]
        )
    )
    assert out == {"d[4]": 0.25, "d[5]": 1.5, "alpha[1]": 0.01}
    assert _tol(with_tolerances(records, [])) == _tol(records)
    assert _tol(with_tolerances(records, [("alpha[1]", None)]))["alpha[1]"] is None
    assert records[0].tolerance == 2.0  # the inputs are not changed


def test_keys_of_a_problems_own_records_are_accepted() -> None:
    """Instrument blocks and scale kinds (display unit 1) parse against the records given."""
    records = [
        Parameter("anchor.x", "length", "anchor"),
        Parameter("sensor.scale", "scale", "sensor"),
    ]
    assert parse_tolerances("anchor=5,sensor.scale=1e-3", records) == (
        ("anchor", 5.0),
        ("sensor.scale", 1e-3),
    )


def test_a_problem_takes_tolerances_when_built_and_keeps_the_original(er20: Robot) -> None:
    """``with_tolerances`` gives a new problem whose records carry the stated tolerances (an
    anchor's too), in mm and deg; the problem it came from keeps its own."""
    from robcal.measurements.point_distance import PointDistance
    from robcal.problems import Problem

    q = np.zeros((3, er20.n_joints))
    model = PointDistance(np.array([1000.0, 0.0, 0.0]))
    problem = Problem(er20, model, q, np.full(3, 900.0), ("a[2]", "anchor.x"))
    stated = problem.with_tolerances("a[2]=0.25,anchor=7,alpha=free")
    tol = {r.name: r.tolerance for r in stated.space.records}
    before = {r.name: r.tolerance for r in problem.space.records}
    assert tol["a[2]"] == 0.25 and tol["anchor.x"] == 7.0 and tol["alpha[1]"] is None
    assert before["a[2]"] != 0.25 and before["alpha[1]"] is not None
    assert stated.free == problem.free
    assert problem.with_tolerances("") is problem
    with pytest.raises(InputError, match=r"unknown 'tool\.w'"):
        problem.with_tolerances("tool.w=1")


@pytest.mark.parametrize(
    ("text", "message"),
    [("foo=1", r"unknown 'foo'; expected a parameter name or one of .*alpha"),
     ("d[9]=1", r"unknown 'd\[9\]'"),
     ("a", r"'a' is not key=value"), ("a=", r"'a=' is not key=value"),
     ("=1", r"'=1' is not key=value"), ("a=1,alpha", r"'alpha' is not key=value"),
     ("a=one", r"a='one' is not a number"), ("a=0", r"a=0 must be a positive number"),
     ("alpha=-0.1", r"alpha=-0.1 must be a positive number"),
     ("d=inf", r"d=inf must be a positive number"), ("d=nan", r"d=nan must be a positive")],
)  # fmt: skip
def test_bad_tolerance_text_is_refused_by_entry(er20: Robot, text: str, message: str) -> None:
    """Unknown keys, missing '=', non-numbers, 0, negatives, inf and NaN: an InputError."""
    with pytest.raises(InputError, match=rf"^--tolerance: {message}"):
        parse_tolerances(text, er20.parameters())


# --- the robot file's tolerance section ----------------------------------------------------------
def test_robot_file_tolerances_by_block_kind_and_name_in_mm_and_deg() -> None:
    """a: 1 mm, alpha: 0.1 deg, d[2]: 0.5 mm, length applies to the tool, beta free."""
    robot = _with_section("  a: 1.0\n  alpha: 0.1\n  d[2]: 0.5\n  length: 3\n  beta: free\n")
    tol = _tol(robot.parameters())
    assert tol["a[0]"] == tol["a[1]"] == 1.0  # block beats kind
    assert tol["d[2]"] == 0.5 and tol["d[1]"] == 3.0  # name, then kind over the default
    assert tol["alpha[1]"] == pytest.approx(0.1 * DEG, rel=1e-15)
    assert tol["theta[1]"] == pytest.approx(0.3 * DEG)  # default
    assert tol["tool.z"] == tol["base.y"] == 3.0 and tol["base.rx"] is None
    assert tol["beta[0]"] is None and tol["beta[1]"] is None


def test_robot_file_tolerances_in_metres_and_radians() -> None:
    """units m and rad: a: 0.001 is 1 mm, alpha: 0.002 is 0.002 rad, as in the mm/deg file."""
    in_m = _with_section("  a: 0.001\n  alpha: 0.002\n  d[1]: free\n", TWO_M_RAD)
    in_mm = _with_section(f"  a: 1\n  alpha: {float(np.degrees(0.002))!r}\n  d[1]: none\n")
    a, b = _tol(in_m.parameters()), _tol(in_mm.parameters())
    assert a["a[1]"] == pytest.approx(1.0, rel=1e-12) and a["alpha[1]"] == pytest.approx(0.002)
    assert a["d[1]"] is None and a["d[2]"] == 2.0
    assert a.keys() == b.keys()
    for name, value in a.items():
        assert value == (None if b[name] is None else pytest.approx(b[name], rel=1e-12)), name


def test_robot_file_base_block_takes_mm_and_deg() -> None:
    """base: 1 is 1 mm for x, y, z and 1 deg for rx, ry, rz; base.rx: 2 alone is 2 deg."""
    tol = _tol(_with_section("  base: 1\n").parameters())
    assert tol["base.x"] == tol["base.y"] == tol["base.z"] == 1.0
    assert all(tol[f"base.{a}"] == pytest.approx(DEG, rel=1e-15) for a in ("rx", "ry", "rz"))
    tol = _tol(_with_section("  base.rx: 2\n  base.y: 3\n").parameters())
    assert tol["base.rx"] == pytest.approx(2 * DEG) and tol["base.y"] == 3.0
    assert tol["base.x"] is None and tol["base.ry"] is None
    tol = _tol(_with_section("  base: 1\n  base.z: 0.5\n", TWO_M_RAD).parameters())
    assert tol["base.x"] == pytest.approx(1000.0) and tol["base.rz"] == pytest.approx(1.0)
    assert tol["base.z"] == pytest.approx(500.0)


@pytest.mark.parametrize("section", ["  base.x: 5\n  base: 1\n", "  base: 1\n  base.x: 5\n"])
def test_robot_file_name_beats_its_mixed_block_in_either_order(section: str) -> None:
    """The robot file keeps the same precedence as --tolerance."""
    tol = _tol(_with_section(section).parameters())
    assert tol["base.x"] == 5.0 and tol["base.y"] == 1.0 and tol["base.rx"] == pytest.approx(DEG)


@pytest.mark.parametrize(
    ("section", "message"),
    [("  furlong: 1\n", r"'tolerance\.furlong' names no parameter, block or kind"),
     ("  d[7]: 1\n", r"'tolerance\.d\[7\]' names no parameter"),
     ("  anchor: 1\n", r"'tolerance\.anchor' names no parameter"),
     ("  a: wide\n", r"'tolerance\.a' must be a number, got 'wide'"),
     ("  a: [1, 2]\n", r"'tolerance\.a' must be a number"),
     ("  d[1]: 0\n", r"'tolerance\.d\[1\]' must be positive, got 0"),
     ("  alpha: -0.1\n", r"'tolerance\.alpha' must be positive, got -0.1"),
     ("  a: .inf\n", r"'tolerance\.a' must be finite")],
)  # fmt: skip
def test_robot_file_tolerance_errors_name_the_field(section: str, message: str) -> None:
    """An unknown key, a non-number, a non-positive or infinite value: the file and the field."""
    with pytest.raises(RobotFileError, match=rf"^two\.yaml: field {message}"):
        _with_section(section)


def test_a_tolerance_section_that_is_not_a_mapping_is_refused() -> None:
    """A list where a mapping of names to values belongs."""
    with pytest.raises(RobotFileError, match=r"^two\.yaml: field 'tolerance' must map names"):
        _with_section("  - a\n")


def test_no_tolerance_section_means_the_defaults() -> None:
    """Without the section the robot states nothing and the defaults apply."""
    robot = parse_robot(TWO, "two.yaml")
    assert robot.tolerances == ()
    assert _tol(robot.parameters())["a[1]"] == 2.0


def test_robot_to_yaml_round_trips_stated_tolerances() -> None:
    """Stated tolerances (block, kind, name, free, a mixed block) survive save and load."""
    section = "  a: 1.5\n  alpha: 0.1\n  d[2]: 0.5\n  length: 3\n  base: 0.2\n  theta[1]: free\n"
    for base, mm, rad in ((TWO, 1.0, DEG), (TWO_M_RAD, 1000.0, 1.0)):
        robot = _with_section(section, base)
        text = robot_to_yaml(robot)
        assert "tolerance:" in text
        again = parse_robot(text, "again.yaml")
        a, b = _tol(robot.parameters()), _tol(again.parameters())
        assert a.keys() == b.keys()
        for name in a:
            assert (a[name] is None) == (b[name] is None), name
            if a[name] is not None:
                assert b[name] == pytest.approx(a[name], rel=1e-11), name
        # The mixed block kept its two units: 0.2 of a length and 0.2 of an angle.
        assert b["base.x"] == pytest.approx(0.2 * mm) and b["base.rx"] == pytest.approx(0.2 * rad)
    assert "tolerance" not in robot_to_yaml(parse_robot(TWO, "two.yaml"))
