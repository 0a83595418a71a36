"""Robot files: every key robcal does not read refused with the one it was probably meant as,
limits that look like radians blamed on the file at RADIAN_LIMIT_DEG exactly and one step
beyond, and the messages of the checks split out of parse_robot (issue 24)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from robcal.errors import RobotFileError
from robcal.io import load_robot, parse_robot, robot_to_yaml
from robcal.io.robot_file import RADIAN_LIMIT_DEG, ROBOT_KEYS, SECTION_KEYS


def _doc() -> dict:  # type: ignore[type-arg]
    return yaml.safe_load(robot_to_yaml(load_robot("er20_c10")))  # type: ignore[no-any-return]


def _error(doc: dict) -> str:  # type: ignore[type-arg]
    with pytest.raises(RobotFileError) as err:
        parse_robot(yaml.safe_dump(doc, sort_keys=False), "r.yaml")
    return str(err.value)


def test_every_key_of_a_robot_file_is_read() -> None:
    doc = _doc()
    assert parse_robot(yaml.safe_dump(doc), "r.yaml").name == doc["name"]
    assert set(doc) <= set(ROBOT_KEYS)


@pytest.mark.parametrize(
    ("section", "key", "meant"),
    [
        ("", "Name", "name"),  # the same but for case
        ("", "tolerances", "tolerance"),
        ("", "limts", "limits"),
        ("units", "Length", "units.length"),
        ("mdh", "bet", "mdh.beta"),
        ("limits", "mx", "limits.max"),
        ("base", "RZ", "base.rz"),
        ("tool", "Z", "tool.z"),
    ],
)
def test_unknown_keys_with_a_likely_meaning(section: str, key: str, meant: str) -> None:
    doc = _doc()
    place = doc if not section else doc.setdefault(section, {})
    place[key] = 0
    known = ROBOT_KEYS if not section else SECTION_KEYS[section]
    prefix = f"{section}." if section else ""
    assert _error(doc) == (
        f"r.yaml: field '{prefix}{key}' is unknown; did you mean '{meant}'? (known: "
        f"{', '.join(known)})"
    )


def test_unknown_keys_with_no_likely_meaning() -> None:
    doc = _doc()
    doc["colour"] = "orange"
    assert _error(doc) == f"r.yaml: field 'colour' is unknown (known: {', '.join(ROBOT_KEYS)})"
    doc = _doc()
    doc["tool"] = {"x": 0, "y": 0, "z": 100, "w": 1}
    assert _error(doc) == "r.yaml: field 'tool.w' is unknown (known: x, y, z)"
    doc = _doc()
    doc["limits"]["middle"] = 0  # 0.6 of a match to nothing
    assert "field 'limits.middle' is unknown (known: min, max)" in _error(doc)


def _limits(largest: float) -> dict:  # type: ignore[type-arg]
    doc = _doc()
    doc["units"]["angle"] = "deg"
    doc["limits"] = {"min": [-1.0] * 6, "max": [1.0] * 5 + [largest]}
    return doc


def test_limits_within_the_radian_bound_are_blamed_on_the_file() -> None:
    msg = _error(_limits(RADIAN_LIMIT_DEG))
    assert msg == (
        "r.yaml: fields 'limits.min' and 'limits.max' look like radians: every limit lies within "
        f"+-{RADIAN_LIMIT_DEG:g} (the widest, joint 6: -1 to {RADIAN_LIMIT_DEG:g}) while the "
        "file says units.angle: deg; write the limits in degrees"
    )
    doc = _limits(1.0)
    doc["limits"]["min"][2] = -RADIAN_LIMIT_DEG  # the widest by its magnitude, below zero
    assert "(the widest, joint 3: -6.3 to 1)" in _error(doc)
    over = parse_robot(
        yaml.safe_dump(_limits(float(np.nextafter(RADIAN_LIMIT_DEG, 7.0)))), "r.yaml"
    )
    assert over.q_max[5] == pytest.approx(np.radians(RADIAN_LIMIT_DEG))


def test_zero_limits_and_radian_files_are_not_blamed() -> None:
    doc = _limits(0.0)
    doc["limits"] = {"min": [0.0] * 6, "max": [0.0] * 6}  # every joint held: no verdict
    assert parse_robot(yaml.safe_dump(doc), "r.yaml").q_max[5] == 0.0
    rad = _limits(1.0)
    rad["units"]["angle"] = "rad"
    for key in ("alpha", "theta", "beta"):
        if key in rad["mdh"]:
            rad["mdh"][key] = [float(np.radians(v)) for v in rad["mdh"][key]]
    for key in ("rx", "ry", "rz"):
        if key in rad.get("base", {}):
            rad["base"][key] = float(np.radians(rad["base"][key]))
    assert parse_robot(yaml.safe_dump(rad), "r.yaml").q_max[0] == 1.0


def test_min_above_max_names_the_joint_in_the_files_units() -> None:
    doc = _limits(100.0)
    doc["limits"]["min"][1], doc["limits"]["max"][1] = 50.0, 40.0
    assert _error(doc) == "r.yaml: joint 2 has limits.min 50 above limits.max 40"
    doc["limits"]["min"][1] = 40.0  # equal limits hold the joint: accepted
    assert parse_robot(yaml.safe_dump(doc), "r.yaml").q_min[1] == pytest.approx(np.radians(40))


def test_reach_message_names_the_files_length_unit() -> None:
    doc = _doc()
    for key in ("a", "d"):
        doc["mdh"][key] = [v / 1000.0 for v in doc["mdh"][key]]  # a robot of a few mm
    doc["tool"] = {"x": 0.0, "y": 0.0, "z": 0.0}
    msg = _error(doc)
    assert msg.startswith("r.yaml: reach ") and msg.endswith(
        " mm is implausible for a robot; check units.length (the file says mm; a robot reaches "
        "20 mm to 50 m)"
    )


def test_a_payload_of_zero_kg_and_the_payloads_messages() -> None:
    doc = _doc()
    doc["payload"] = {"mass": 0.0, "com": [0.0, 0.0, 50.0]}
    robot = parse_robot(yaml.safe_dump(doc), "r.yaml")
    assert robot.payload is not None and robot.payload.mass == 0.0  # an empty gripper
    for payload, says in (
        ({"mass": -0.5, "com": [0, 0, 50]}, "field 'payload.mass' must be 0 kg or more, got -0.5"),
        ({"com": [0, 0, 50]}, "missing field 'payload.mass'"),
        ({"mass": "heavy", "com": [0, 0, 50]}, "field 'payload.mass' must be a number"),
        ({"mass": 1.0}, "missing field 'payload.com'"),
        ({"mass": 1.0, "com": [0, "x", 50]}, "field 'payload.com[1]' must be a number, got 'x'"),
        ({"mass": 1.0, "com": [0, 0, 3e7]}, "field 'payload.com[2]' is 3e+07 mm"),
    ):
        doc["payload"] = payload
        msg = _error(doc)
        assert msg.startswith("r.yaml: ") and says in msg, msg


def test_the_generic_tolerances_round_trip_in_the_files_units() -> None:
    doc = _doc()
    doc["tolerance"] = {"length": 0.5, "angle": 0.02, "theta": "free"}
    robot = parse_robot(yaml.safe_dump(doc), "r.yaml")
    written = yaml.safe_load(robot_to_yaml(robot))["tolerance"]
    assert written == {"length": 0.5, "angle": 0.02, "theta": "free"}  # deg, as read
    assert dict(parse_robot(robot_to_yaml(robot), "r.yaml").tolerances) == dict(robot.tolerances)
