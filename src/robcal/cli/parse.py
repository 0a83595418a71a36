"""Option text to values: coordinates, names, column maps, payloads, compliances, boxes and
ranges. Each helper raises a one-line :class:`~robcal.errors.InputError` naming the option; what
the values mean together is decided by the library (:mod:`robcal.simulation_request`,
:mod:`robcal.planning.request`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from robcal.errors import InputError
from robcal.gravity import Payload
from robcal.io.dataset import ColumnMap, load_column_map
from robcal.robot import Robot


def parse_xyz(text: str | None, option: str = "--anchor") -> tuple[float, float, float] | None:
    """``x,y,z`` (mm) as three floats, or None for None."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option} must be three numbers x,y,z in mm, got {text!r}") from None
    if len(values) != 3:
        raise InputError(f"{option} must be three numbers x,y,z in mm, got {text!r}")
    return values[0], values[1], values[2]


def names(text: str) -> tuple[str, ...]:
    """Comma-separated names, blanks dropped."""
    return tuple(t.strip() for t in text.split(",") if t.strip())


def choices(text: str, known: Sequence[str], option: str) -> list[str]:
    """Comma-separated names out of ``known``, or all of them for ``'all'``."""
    picked = list(known) if text == "all" else [k.strip() for k in text.split(",")]
    bad = [k for k in picked if k not in known]
    if bad:
        raise InputError(f"{option}: unknown {bad}; expected {', '.join(known)}")
    return picked


def column_map(
    config: Path | None,
    joints: str | None,
    distance: str | None,
    station: str | None,
    tcp: str | None,
    joint_unit: str | None,
    length_unit: str | None,
    position: str | None,
    decimal: str | None,
) -> ColumnMap:
    """The column map of ``--config`` (or the defaults), overridden by the column options."""
    cmap = load_column_map(config) if config else ColumnMap()
    cmap = ColumnMap(
        joints=names(joints) if joints else cmap.joints,
        distance=distance or cmap.distance,
        station=station or cmap.station,
        tcp=tuple(names(tcp)) if tcp else cmap.tcp,  # type: ignore[arg-type]
        joint_unit=joint_unit or cmap.joint_unit,
        length_unit=length_unit or cmap.length_unit,
        position=tuple(names(position)) if position else cmap.position,  # type: ignore[arg-type]
        decimal=decimal or cmap.decimal,
        sigma=cmap.sigma,
        sheet=cmap.sheet,
        header_row=cmap.header_row,
        station_named=bool(station) or cmap.station_named,
    )
    if cmap.tcp is not None and len(cmap.tcp) != 3:
        raise InputError("--tcp needs three column names x,y,z")
    if cmap.position is not None and len(cmap.position) != 3:
        raise InputError("--position needs three column names x,y,z")
    return cmap


def with_tool_and_payload(model: Robot, tool: str | None, payload: str | None) -> Robot:
    """``model`` with ``--tool x,y,z`` (mm, flange frame) and ``--payload KG[,x,y,z]``."""
    if tool is not None:
        xyz = parse_xyz(tool, "--tool")
        assert xyz is not None
        model = model.with_tool(xyz)
    if payload is not None:
        model = replace(model, payload=parse_payload(payload))
    return model


#: Above the heaviest payload any serial industrial robot is rated for (about 2.3 t): a mass
#: given in grams.
HEAVIEST_PAYLOAD_KG = 2500.0


def parse_payload(text: str | None) -> Payload | None:
    """``KG[,x,y,z]`` (kg; mm in the flange frame) as a :class:`robcal.gravity.Payload`."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--payload must be KG or KG,x,y,z (kg, mm), got {text!r}") from None
    if len(values) not in (1, 4) or not values[0] >= 0:
        raise InputError(f"--payload must be KG or KG,x,y,z with KG >= 0 (kg, mm), got {text!r}")
    if values[0] > HEAVIEST_PAYLOAD_KG:
        raise InputError(f"--payload {values[0]:g} kg: no serial robot carries more than "
                         f"{HEAVIEST_PAYLOAD_KG:g} kg; robcal reads kg here: did you give "
                         "grams?")  # fmt: skip
    com = values[1:] if len(values) == 4 else [0.0, 0.0, 0.0]
    return Payload(values[0], np.array(com))


def parse_compliance(text: str | None, n_joints: int) -> Any:
    """``JOINT:VALUE,...`` (rad/(N m)) as an array of one compliance per joint; None for None."""
    if text is None:
        return None
    out = np.zeros(n_joints)
    for part in (p.strip() for p in text.split(",") if p.strip()):
        try:
            joint, value = part.split(":")
            j, v = int(joint), float(value)
        except ValueError:
            raise InputError(f"--compliance: {part!r} must be JOINT:VALUE (rad/(N m)), e.g. "
                             "2:2e-6") from None  # fmt: skip
        if not 1 <= j <= n_joints:
            raise InputError(f"--compliance: joint {j} is not among 1..{n_joints}")
        if not (np.isfinite(v) and 0 <= v < 1e-3):
            raise InputError(f"--compliance: {v:g} rad/(N m) for joint {j} is not a compliance "
                             "(0 to 1e-3; industrial joints are about 1e-7 to 1e-5)")  # fmt: skip
        out[j - 1] = v
    return out


def parse_rezero(text: str | None) -> tuple[tuple[int, float], ...]:
    """``ROW:MM,...`` (file rows, header = 1; mm) as ``((row, mm), ...)``; empty for None."""
    if text is None:
        return ()
    out = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        try:
            row, mm = part.split(":")
            r, v = int(row), float(mm)
        except ValueError:
            raise InputError(f"--rezero: {part!r} must be ROW:MM (a file row, header = 1, and "
                             "the readings' change in mm), e.g. 71:2.0") from None  # fmt: skip
        out.append((r, v))
    return tuple(out)


def parse_range(text: str | None, option: str) -> tuple[float, float] | None:
    """``min,max`` (mm) with ``0 < min < max``, refused when it reads as metres."""
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option} must be two numbers min,max in mm, got {text!r}") from None
    if not 0 < lo < hi:
        raise InputError(f"{option} must be min,max with 0 < min < max (mm), got {text!r}")
    not_metres((lo, hi), option, text)
    return lo, hi


#: Lengths (mm) below which every value of a length option reads as metres typed for mm.
METRES_HINT_MM = 20.0


def not_metres(values: Sequence[float], option: str, text: str) -> None:
    """Refuse a length option whose every value is below 20 mm: metres typed for mm."""
    if values and max(abs(v) for v in values) < METRES_HINT_MM:
        raise InputError(f"{option} {text!r}: every value is below {METRES_HINT_MM:g} mm; "
                         "robcal reads mm here: did you give metres?")  # fmt: skip


def length_box(text: str | None, option: str) -> Any:
    """A (3, 2) box in mm from ``xmin,xmax,ymin,ymax,zmin,zmax``, refused when it reads as
    metres."""
    from robcal.planning.candidates import box_from_text

    if not text:
        return None
    box = box_from_text(text, option)
    not_metres([float(v) for v in box.reshape(-1)], option, text)
    return box


def parse_anchors(text: str | None) -> list[tuple[float, float, float]] | None:
    """``x,y,z;x,y,z;...`` (mm): one anchor per station."""
    if text is None:
        return None
    out = []
    for part in text.split(";"):
        xyz = parse_xyz(part.strip(), "--anchor")
        assert xyz is not None
        not_metres(xyz, "--anchor", part.strip())
        out.append(xyz)
    return out
