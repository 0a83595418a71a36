"""Robot description files (YAML): load, validate, save.

Format (units are stated in the file; lengths ``mm`` or ``m``, angles ``deg`` or ``rad``)::

    name: er20_c10
    description: EFORT ER20-C10, 6-axis, 20 kg payload
    source: the paper, Table 1
    convention: mdh        # Rot(x, alpha[i-1]) Trans(x, a[i-1]) Rot(z, theta[i]) Trans(z, d[i])
    units: {length: mm, angle: deg}
    joints: [j1, j2, j3, j4, j5, j6]     # optional names
    mdh:                   # one value per joint; row i holds alpha[i-1], a[i-1], theta[i], d[i]
                           # (optional beta: Hayati's rotation about y after a[i-1], deg)
      alpha: [0, 90, 0, -90, 90, -90]
      a:     [0, 166.605, -782.27, -138.826, 0, 0]
      theta: [0, -90, 0, 0, 0, 0]
      d:     [504, 0, 0, 761.35, 0, 125]
    limits:
      min: [-30, -50, -45, -100, -90, -360]
      max: [90, 50, 90, 100, 90, 360]
    base: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}   # optional
    tool: {x: 0, y: 0, z: 0}                         # optional, flange frame
    tolerance:             # optional: how far the built robot may be from these values,
      a: 1.0               # in the file's units, by block (alpha, a, theta, d, beta, base,
      d[4]: 0.5            # tool), by kind (length, angle) or by parameter name; 'free'
      alpha: 0.1           # removes one. Defaults: robcal.parameters.DEFAULT_TOLERANCES
    masses:                # optional: one entry per link, kg; the centre of mass in the file's
      source: CAD export   # length unit, in the link's own MDH frame (frame i for link i)
      links:               # (a plain list of the entries is read too)
        - {mass: 60, com: [80, 0, 0]}
        - ...
    payload: {mass: 20, com: [0, 0, 100]}   # optional: kg; centre of mass in the flange frame
    gravity: [0, 0, -9.80665]               # optional: m/s^2 in the world frame (default -z)

Every error names the file and the field and says what was expected. Numbers may be written in
any form Python's ``float`` reads (``1e9``, ``1.0e+9``, ``-.5``; YAML 1.1 reads ``1e9`` as text).
Values outside a plausible physical range are refused, naming the field: a length beyond
:data:`MAX_LENGTH_MM`, an MDH angle beyond 2 pi, a joint limit beyond 4 pi (in a file that says
``angle: rad``, such values look like degrees), and a reach (the sum of ``|a|``, ``|d|`` and
``|tool|``) outside :data:`robcal.robot.REACH_MM`.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robcal.errors import RobotFileError
from robcal.gravity import GRAVITY, LinkMass, Payload
from robcal.io import yaml_text
from robcal.parameters import Parameter
from robcal.robot import REACH_MM, Robot

LENGTH_UNITS = {"mm": 1.0, "m": 1000.0}
ANGLE_UNITS = {"deg": np.pi / 180.0, "rad": 1.0}
MDH_FIELDS = ("alpha", "a", "theta", "d")
#: The largest plausible length of one robot parameter (a, d, base and tool offsets), mm.
MAX_LENGTH_MM = 20_000.0
#: The largest plausible MDH angle (alpha, theta, beta, base rotations) and joint limit, rad.
MAX_ANGLE_RAD = 2.0 * np.pi
MAX_LIMIT_RAD = 4.0 * np.pi


def builtin_names() -> list[str]:
    """Names of the robots that ship with robcal."""
    folder = resources.files("robcal") / "robots"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_robot(name_or_path: str | Path) -> Robot:
    """A built-in robot by name (see :func:`builtin_names`), a robot YAML file, or a URDF file
    (converted to MDH by :func:`robcal.io.urdf_import.robot_from_urdf`)."""
    text_path = str(name_or_path)
    if text_path in builtin_names():
        res = resources.files("robcal") / "robots" / f"{text_path}.yaml"
        return parse_robot(res.read_text(encoding="utf-8"), f"built-in robot {text_path}")
    path = Path(name_or_path)
    if path.suffix.lower() == ".urdf" and path.is_file():
        from robcal.io.urdf_import import robot_from_urdf

        return robot_from_urdf(path)
    if not path.is_file():
        raise RobotFileError(
            f"{path}: no such robot file and no built-in robot of that name "
            f"(built-in: {', '.join(builtin_names())})"
        )
    return parse_robot(path.read_text(encoding="utf-8"), str(path))


def _need(mapping: dict[str, Any], key: str, where: str, field: str) -> Any:
    if not isinstance(mapping, dict) or key not in mapping:
        raise RobotFileError(f"{where}: missing field '{field}'")
    return mapping[key]


def _number(value: Any, where: str, field: str) -> float:
    """``value`` as a finite float: a YAML number, or text that Python's ``float`` reads (YAML
    1.1 reads ``1e9`` as text)."""
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            message = f"{where}: field '{field}' must be a number, got {value!r}"
            raise RobotFileError(message) from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RobotFileError(f"{where}: field '{field}' must be a number, got {value!r}")
    if not np.isfinite(value):
        raise RobotFileError(f"{where}: field '{field}' must be finite, got {value!r}")
    return float(value)


def _array(value: Any, n: int | None, where: str, field: str) -> np.ndarray:
    if not isinstance(value, list):
        raise RobotFileError(f"{where}: field '{field}' must be a list of numbers, got {value!r}")
    out = np.array([_number(v, where, f"{field}[{i}]") for i, v in enumerate(value)])
    if n is not None and out.size != n:
        raise RobotFileError(
            f"{where}: field '{field}' has {out.size} values, expected {n} (one per joint, "
            f"as in 'mdh.alpha')"
        )
    return out


def _unit(units: dict[str, Any], key: str, table: dict[str, float], where: str) -> float:
    name = _need(units, key, where, f"units.{key}")
    if name not in table:
        raise RobotFileError(
            f"{where}: field 'units.{key}' is {name!r}; expected one of {', '.join(table)}"
        )
    return table[name]


def _check_length(value: float, factor: float, unit: str, where: str, field: str) -> None:
    """Refuse a length beyond :data:`MAX_LENGTH_MM` (``value`` in the file's ``unit``)."""
    if abs(value * factor) > MAX_LENGTH_MM:
        shown = f"{value:g} {unit}" + ("" if unit == "mm" else f" ({value * factor:g} mm)")
        raise RobotFileError(
            f"{where}: field '{field}' is {shown}, beyond {MAX_LENGTH_MM / 1000:g} m: "
            f"implausible for a robot; check units.length (the file says {unit})"
        )


def _check_angle(
    value: float, factor: float, unit: str, where: str, field: str, limit: float
) -> None:
    """Refuse an angle beyond ``limit`` rad (``value`` in the file's ``unit``)."""
    if abs(value * factor) > limit:
        bound = f"{limit / np.pi:g} pi rad" if unit == "rad" else f"{np.degrees(limit):g} deg"
        hint = "it looks like degrees; the file says units.angle: rad"
        raise RobotFileError(
            f"{where}: field '{field}' is {value:g} {unit}, beyond {bound}: "
            + (hint if unit == "rad" else "implausible for a robot")
        )


#: The fields of a robot file, and the keys of its sections.
ROBOT_KEYS = (
    *("name", "description", "source", "convention", "units", "joints", "mdh", "limits"),
    *("base", "tool", "tolerance", "masses", "payload", "gravity", "compliance"),
)
SECTION_KEYS = {
    "units": ("length", "angle"),
    "mdh": (*MDH_FIELDS, "beta"),
    "limits": ("min", "max"),
    "base": ("x", "y", "z", "rx", "ry", "rz"),
    "tool": ("x", "y", "z"),
}


def known_keys(doc: dict[Any, Any], known: Sequence[str], where: str, prefix: str) -> None:
    """Refuse a key robcal does not read (a typo would leave a setting at its default), with the
    known key it was probably meant as."""
    for key in doc:
        k = str(key)
        if k in known:
            continue
        same = [c for c in known if c.lower() == k.lower()]
        close = same or difflib.get_close_matches(k.lower(), known, n=1, cutoff=0.6)
        hint = f"; did you mean '{prefix}{close[0]}'?" if close else ""
        raise RobotFileError(f"{where}: field '{prefix}{k}' is unknown{hint} (known: "
                             f"{', '.join(known)})")  # fmt: skip


def _check_keys(doc: dict[Any, Any], where: str) -> None:
    """Every field of the file and of its sections is one robcal reads."""
    known_keys(doc, ROBOT_KEYS, where, "")
    for section, known in SECTION_KEYS.items():
        if isinstance(doc.get(section), dict):
            known_keys(doc[section], known, where, f"{section}.")


def _document(text: str, where: str) -> dict[Any, Any]:
    """The parsed YAML mapping of a robot file, its keys checked."""
    try:
        doc = yaml_text.load(text)
    except yaml.YAMLError as exc:
        raise RobotFileError(f"{where}: not valid YAML ({exc})".replace("\n", " ")) from None
    if not isinstance(doc, dict):
        raise RobotFileError(f"{where}: expected a mapping with fields name, units, mdh, limits")
    _check_keys(doc, where)
    convention = doc.get("convention", "mdh")
    if convention != "mdh":
        raise RobotFileError(f"{where}: field 'convention' is {convention!r}; expected 'mdh'")
    return doc


def _mdh(doc: dict[Any, Any], rad: float, mm: float, where: str) -> dict[str, np.ndarray]:
    """The ``mdh`` section in the file's units (``beta`` zeros when absent), values checked."""
    length_unit, angle_unit = str(doc["units"]["length"]), str(doc["units"]["angle"])
    mdh = _need(doc, "mdh", where, "mdh")
    alpha = _array(_need(mdh, "alpha", where, "mdh.alpha"), None, where, "mdh.alpha")
    n = alpha.size
    if n == 0:
        raise RobotFileError(f"{where}: field 'mdh.alpha' is empty; a robot needs joints")
    values = {"alpha": alpha}
    for key in MDH_FIELDS[1:]:
        values[key] = _array(_need(mdh, key, where, f"mdh.{key}"), n, where, f"mdh.{key}")
    values["beta"] = _array(mdh["beta"], n, where, "mdh.beta") if "beta" in mdh else np.zeros(n)
    for key in ("alpha", "a", "theta", "d", "beta"):
        for i, v in enumerate(values[key]):
            if key in ("a", "d"):
                _check_length(v, mm, length_unit, where, f"mdh.{key}[{i}]")
            else:
                _check_angle(v, rad, angle_unit, where, f"mdh.{key}[{i}]", MAX_ANGLE_RAD)
    return values


#: In a file that says ``angle: deg``, limits that all lie within +- this (deg: 2 pi, and room
#: for its rounding, 6.2832) are radians: no robot is calibrated on joints that turn a few
#: degrees at most.
RADIAN_LIMIT_DEG = 6.3


def _limits(doc: dict[Any, Any], n: int, rad: float, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The joint limits (rad), checked: plausible, min below max, not radians read as deg."""
    angle_unit = str(doc["units"]["angle"])
    limits = _need(doc, "limits", where, "limits")
    raw = {
        key: _array(_need(limits, key, where, f"limits.{key}"), n, where, f"limits.{key}")
        for key in ("min", "max")
    }
    for key, values in raw.items():
        for i, v in enumerate(values):
            _check_angle(v, rad, angle_unit, where, f"limits.{key}[{i}]", MAX_LIMIT_RAD)
    for j in range(n):
        if raw["min"][j] > raw["max"][j]:
            raise RobotFileError(f"{where}: joint {j + 1} has limits.min {raw['min'][j]:g} above "
                                 f"limits.max {raw['max'][j]:g}")  # fmt: skip
    bound = np.maximum(np.abs(raw["min"]), np.abs(raw["max"]))
    if angle_unit == "deg" and 0.0 < float(np.max(bound)) <= RADIAN_LIMIT_DEG:
        j = int(np.argmax(bound))
        raise RobotFileError(
            f"{where}: fields 'limits.min' and 'limits.max' look like radians: every limit lies "
            f"within +-{RADIAN_LIMIT_DEG:g} (the widest, joint {j + 1}: {raw['min'][j]:g} to "
            f"{raw['max'][j]:g}) while the file says units.angle: deg; write the limits in "
            "degrees"
        )
    return raw["min"] * rad, raw["max"] * rad


def _frames(doc: dict[Any, Any], rad: float, mm: float, where: str) -> tuple[np.ndarray, ...]:
    """The base (x, y, z mm; rx, ry, rz rad) and tool (x, y, z mm) offsets."""
    length_unit, angle_unit = str(doc["units"]["length"]), str(doc["units"]["angle"])
    offsets: dict[str, list[float]] = {"base": [], "tool": []}
    for frame in offsets:
        frame_doc, keys = doc.get(frame, {}) or {}, SECTION_KEYS[frame]
        if not isinstance(frame_doc, dict):
            raise RobotFileError(f"{where}: field '{frame}' must map {', '.join(keys)} to numbers")
        for k in keys:
            v = _number(frame_doc.get(k, 0.0), where, f"{frame}.{k}")
            if k.startswith("r"):
                _check_angle(v, rad, angle_unit, where, f"{frame}.{k}", MAX_ANGLE_RAD)
                offsets[frame].append(v * rad)
            else:
                _check_length(v, mm, length_unit, where, f"{frame}.{k}")
                offsets[frame].append(v * mm)
    return np.array(offsets["base"]), np.array(offsets["tool"])


def _check_reach(values: dict[str, np.ndarray], mm: float, tool: np.ndarray, doc: Any,
                 where: str) -> None:  # fmt: skip
    reach = float(np.sum(np.abs(values["a"])) + np.sum(np.abs(values["d"]))) * mm
    reach += float(np.linalg.norm(tool))
    if not REACH_MM[0] <= reach <= REACH_MM[1]:
        raise RobotFileError(
            f"{where}: reach {reach:.4g} mm is implausible for a robot; check units.length "
            f"(the file says {doc['units']['length']}; a robot reaches {REACH_MM[0]:g} mm to "
            f"{REACH_MM[1] / 1000:g} m)"
        )


def parse_robot(text: str, where: str) -> Robot:
    """Parse and validate a robot description (the YAML text of a file called ``where``).

    A field or section key robcal does not read (``tolerances:``, ``limts:``, ``tool: {Z:
    150}``) is refused with the known key it was probably meant as, so that no setting is
    silently left at its default."""
    doc = _document(text, where)
    name = str(_need(doc, "name", where, "name"))
    units = _need(doc, "units", where, "units")
    mm = _unit(units, "length", LENGTH_UNITS, where)
    rad = _unit(units, "angle", ANGLE_UNITS, where)
    values = _mdh(doc, rad, mm, where)
    n = values["alpha"].size
    q_min, q_max = _limits(doc, n, rad, where)
    base, tool = _frames(doc, rad, mm, where)
    _check_reach(values, mm, tool, doc, where)
    joint_names = doc.get("joints") or [f"j{j + 1}" for j in range(n)]
    if not isinstance(joint_names, list) or len(joint_names) != n:
        raise RobotFileError(f"{where}: field 'joints' must list {n} joint names")
    robot = Robot(
        name=name, alpha=values["alpha"] * rad, a=values["a"] * mm,
        theta=values["theta"] * rad, d=values["d"] * mm, q_min=q_min, q_max=q_max, base=base,
        tool=tool, joint_names=tuple(str(j) for j in joint_names),
        source=str(doc.get("source", "")), beta=values["beta"] * rad,
    )  # fmt: skip
    length_unit = str(units["length"])
    tolerances = _tolerances(doc.get("tolerance"), mm, rad, robot.parameters(), where)
    masses, mass_source = _masses(doc.get("masses"), n, mm, length_unit, where)
    payload = None if doc.get("payload") is None else _point_mass(
        doc["payload"], mm, length_unit, where, "payload", Payload)  # fmt: skip
    gravity = _gravity(doc.get("gravity"), where)
    compliance = _compliance(doc.get("compliance"), n, where)
    return replace(robot, tolerances=tolerances, masses=masses, mass_source=mass_source,
                   payload=payload, gravity=gravity, compliance=compliance)  # fmt: skip


#: Units a robot file's ``compliance`` section may state, and their factor to rad/(N m).
COMPLIANCE_UNITS = {"rad/(N m)": 1.0, "deg/(kN m)": np.pi / 180.0 / 1000.0}


def _compliance(doc: Any, n: int, where: str) -> np.ndarray:
    """The ``compliance`` section: ``{unit: rad/(N m) or deg/(kN m), values: [...]}``."""
    if doc is None:
        return np.zeros(n)
    if not isinstance(doc, dict) or set(doc) != {"unit", "values"}:
        raise RobotFileError(f"{where}: field 'compliance' must be {{unit: rad/(N m), values: "
                             f"[one per joint]}}")  # fmt: skip
    unit = str(doc["unit"])
    if unit not in COMPLIANCE_UNITS:
        raise RobotFileError(f"{where}: field 'compliance.unit' must be one of "
                             f"{', '.join(COMPLIANCE_UNITS)}, got {unit!r}")  # fmt: skip
    values = _array(doc["values"], n, where, "compliance.values")
    return np.asarray(values, dtype=np.float64) * COMPLIANCE_UNITS[unit]


def _point_mass(
    entry: Any, mm: float, unit: str, where: str, field: str, cls: type[LinkMass]
) -> Any:
    """One ``{mass: KG, com: [x, y, z]}`` entry (``com`` in the file's length ``unit``)."""
    if not isinstance(entry, dict):
        raise RobotFileError(f"{where}: field '{field}' must map mass (kg) and com ([x, y, z] "
                             f"in {unit}), got {entry!r}")  # fmt: skip
    unknown = sorted(str(k) for k in entry if k not in ("mass", "com"))
    if unknown:
        raise RobotFileError(f"{where}: field '{field}' has unknown key(s) {unknown}; expected "
                             "mass and com")  # fmt: skip
    mass = _number(_need(entry, "mass", where, f"{field}.mass"), where, f"{field}.mass")
    if mass < 0:
        raise RobotFileError(f"{where}: field '{field}.mass' must be 0 kg or more, got {mass:g}")
    raw = _need(entry, "com", where, f"{field}.com")
    if not isinstance(raw, list) or len(raw) != 3:
        raise RobotFileError(f"{where}: field '{field}.com' must be 3 numbers [x, y, z] in "
                             f"{unit}, got {raw!r}")  # fmt: skip
    com = _array(raw, 3, where, f"{field}.com")
    for i, v in enumerate(com):
        _check_length(v, mm, unit, where, f"{field}.com[{i}]")
    return cls(mass, com * mm)


def _masses(doc: Any, n: int, mm: float, unit: str, where: str) -> tuple[tuple[LinkMass, ...], str]:
    """The ``masses`` section: a list of one entry per link, or ``{source, links}``."""
    if doc is None:
        return (), ""
    source, links, field = "", doc, "masses"
    if isinstance(doc, dict):
        unknown = sorted(str(k) for k in doc if k not in ("source", "links"))
        if unknown:
            raise RobotFileError(f"{where}: field 'masses' has unknown key(s) {unknown}; "
                                 "expected source and links")  # fmt: skip
        source = str(doc.get("source", "") or "")
        links, field = _need(doc, "links", where, "masses.links"), "masses.links"
    if not isinstance(links, list):
        raise RobotFileError(f"{where}: field '{field}' must list one {{mass, com}} per link")
    if len(links) != n:
        raise RobotFileError(f"{where}: field '{field}' has {len(links)} entries, expected {n} "
                             "(one per joint, as in 'mdh.alpha')")  # fmt: skip
    masses = tuple(
        _point_mass(e, mm, unit, where, f"{field}[{i}]", LinkMass) for i, e in enumerate(links)
    )
    return masses, source


def _gravity(doc: Any, where: str) -> tuple[float, float, float]:
    if doc is None:
        return GRAVITY
    if not isinstance(doc, list) or len(doc) != 3:
        raise RobotFileError(f"{where}: field 'gravity' must be 3 numbers [x, y, z] in m/s^2, "
                             f"got {doc!r}")  # fmt: skip
    g = _array(doc, 3, where, "gravity")
    return float(g[0]), float(g[1]), float(g[2])


def _tolerances(
    doc: Any, mm: float, rad: float, records: list[Parameter], where: str
) -> tuple[tuple[str, float | None], ...]:
    """The ``tolerance`` section in internal units; keys checked against the names, blocks and
    kinds of the robot's ``records``.

    A block of mixed units (``base``) takes the value as a length for its lengths and as an
    angle for its angles, one entry per parameter name (leaving out names stated on their own,
    so that a name beats its block whatever the order).
    """
    if doc is None:
        return ()
    if not isinstance(doc, dict):
        raise RobotFileError(f"{where}: field 'tolerance' must map names to values")
    keys = {r.name for r in records} | {r.block for r in records} | {r.kind for r in records}
    named = {str(k) for k in doc}
    out: list[tuple[str, float | None]] = []
    for key, raw in doc.items():
        k = str(key)
        if k not in keys:
            raise RobotFileError(f"{where}: field 'tolerance.{k}' names no parameter, block or "
                                 "kind (e.g. a, alpha, d[4], tool, length)")  # fmt: skip
        value: float | None = None
        if not (isinstance(raw, str) and raw.strip().lower() in ("free", "none")):
            value = _number(raw, where, f"tolerance.{k}")
            if not value > 0:
                raise RobotFileError(f"{where}: field 'tolerance.{k}' must be positive, got {raw}")
        kinds = sorted({r.kind for r in records if k in (r.name, r.block, r.kind)})
        for kind in kinds:
            v = None if value is None else value * (mm if kind == "length" else rad)
            if len(kinds) == 1:
                out.append((k, v))
            else:
                own = (r for r in records if r.block == k and r.kind == kind)
                out += [(r.name, v) for r in own if r.name not in named]
    return tuple(out)


def robot_to_yaml(robot: Robot, description: str = "") -> str:
    """YAML text of ``robot`` in mm and degrees, loadable by :func:`parse_robot`.

    Values are written with 12 significant digits, enough to keep sub-nanometre lengths.
    """

    def deg(v: np.ndarray) -> list[float]:
        return [float(f"{x:.12g}") for x in np.degrees(v)]

    def mm(v: np.ndarray) -> list[float]:
        return [float(f"{x:.12g}") for x in v]

    doc: dict[str, Any] = {
        "name": robot.name,
        "description": description,
        "source": robot.source,
        "convention": "mdh",
        "units": {"length": "mm", "angle": "deg"},
        "joints": list(robot.joint_names),
        "mdh": {
            "alpha": deg(robot.alpha),
            "a": mm(robot.a),
            "theta": deg(robot.theta),
            "d": mm(robot.d),
        }
        | ({"beta": deg(robot.beta)} if np.any(robot.beta) else {}),
        "limits": {"min": deg(robot.q_min), "max": deg(robot.q_max)},
        "base": dict(zip(("x", "y", "z"), mm(robot.base[:3]), strict=True))
        | dict(zip(("rx", "ry", "rz"), deg(robot.base[3:]), strict=True)),
        "tool": dict(zip(("x", "y", "z"), mm(robot.tool), strict=True)),
    }
    if robot.tolerances:
        doc["tolerance"] = _tolerances_doc(robot)
    if robot.masses:
        links = [{"mass": float(f"{m.mass:.12g}"), "com": mm(m.com)} for m in robot.masses]
        doc["masses"] = ({"source": robot.mass_source} if robot.mass_source else {}) | {
            "links": links
        }
    if robot.payload is not None:
        doc["payload"] = {"mass": float(f"{robot.payload.mass:.12g}"), "com": mm(robot.payload.com)}
    if robot.gravity != GRAVITY:
        doc["gravity"] = [float(f"{g:.12g}") for g in robot.gravity]
    if np.any(robot.compliance):
        doc["compliance"] = {"unit": "rad/(N m)",
                             "values": [float(f"{c:.12g}") for c in robot.compliance]}  # fmt: skip
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def _tolerances_doc(robot: Robot) -> dict[str, Any]:
    """The robot's stated tolerances in mm and deg, as the ``tolerance`` section reads them."""
    kind_of = {r.name: r.kind for r in robot.parameters()}
    kind_of |= {r.block: r.kind for r in robot.parameters()} | {
        "length": "length",
        "angle": "angle",
    }
    out: dict[str, Any] = {}
    for key, value in robot.tolerances:
        if value is None:
            out[key] = "free"
        else:
            angle = kind_of.get(key) == "angle"
            out[key] = float(f"{(np.degrees(value) if angle else value):.12g}")
    return out
