"""What a fit can be trusted for: which parameters the data determine, which changes no built
robot would show, and which joints the campaign barely moved.

Pure functions of parameter records, identified errors and their posterior standard
deviations; they print nothing. A parameter is *determined* when its posterior standard
deviation is well below its tolerance (or, without a tolerance, below the reference scale of
its kind, :data:`robcal.parameters.REFERENCE_SCALES`), *weak* when it is a fair part of it, and
*not determined* otherwise: then the prior (or nothing at all) set its value. An identified
error beyond :data:`IMPLAUSIBLE_FACTOR` times its tolerance is *implausible*.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal.parameters import Parameter
from robcal.robot import Robot
from robcal.units import display_unit, to_display

FloatArray = NDArray[np.float64]

#: Posterior std below this fraction of the tolerance: determined.
DETERMINED_RATIO = 0.3
#: Below this fraction: weak; above it the data add little to the prior.
WEAK_RATIO = 0.7
#: An identified error beyond this many tolerances is implausible.
IMPLAUSIBLE_FACTOR = 3.0
#: A joint whose campaign span is below this (deg) barely moved.
BARELY_MOVED_DEG = 10.0


@dataclass(frozen=True)
class Determination:
    """How well one parameter is determined: ``status`` is ``determined``, ``weak`` or
    ``not_determined``; ``scale`` the tolerance (or reference scale) it is judged against."""

    name: str
    unit: str
    scale: float
    std: float
    ratio: float
    status: str
    free: bool = False  # no tolerance: no prior holds it, only the data


def determination(records: Sequence[Parameter], std: FloatArray) -> list[Determination]:
    """Classify each free parameter by its posterior standard deviation ``std``."""
    out = []
    for r, s in zip(records, std, strict=True):
        ratio = float(s / r.scale) if np.isfinite(s) else float("inf")
        status = (
            "determined"
            if ratio < DETERMINED_RATIO
            else "weak"
            if ratio < WEAK_RATIO
            else "not_determined"
        )
        out.append(Determination(r.name, r.unit, r.scale, float(s), ratio, status,
                                 r.tolerance is None))  # fmt: skip
    return out


@dataclass(frozen=True)
class Implausible:
    """An identified error beyond :data:`IMPLAUSIBLE_FACTOR` tolerances, and what it means."""

    name: str
    error: float
    tolerance: float
    factor: float
    sentence: str


def implausible(
    records: Sequence[Parameter], errors: FloatArray, std: FloatArray
) -> list[Implausible]:
    """The free parameters whose identified error is beyond 3 tolerances, worst first."""
    out = []
    for r, e, s in zip(records, errors, std, strict=True):
        if r.tolerance is None or abs(e) <= IMPLAUSIBLE_FACTOR * r.tolerance:
            continue
        unit = display_unit(r.unit)
        factor = abs(e) / r.tolerance
        why = (
            "the data ask for it, so the model probably misses an error source (or the "
            "tolerance is too tight)"
            if s <= r.tolerance
            else f"the data cannot determine it (std {to_display(s, r.unit):.3g} {unit})"
            if np.isfinite(s)
            else "the data cannot determine it"
        )
        out.append(
            Implausible(
                r.name, float(e), float(r.tolerance), float(factor),
                f"{r.name} changed by {to_display(e, r.unit):+.4g} {unit}, {factor:.0f}x its "
                f"tolerance of {to_display(r.tolerance, r.unit):.3g} {unit}: no built robot is "
                f"that far from its drawing; {why}. Do not export or compensate with this model "
                "before checking it.",
            )
        )  # fmt: skip
    return sorted(out, key=lambda x: -x.factor)


@dataclass(frozen=True)
class JointUse:
    """The range (rad) one joint covered in the campaign, against its limits."""

    joint: int
    low: float
    high: float
    q_min: float
    q_max: float

    @property
    def span(self) -> float:
        """Covered range (rad)."""
        return self.high - self.low

    @property
    def fraction(self) -> float:
        """Covered share of the joint's limits."""
        full = self.q_max - self.q_min
        return self.span / full if full > 0 else 1.0


def joint_usage(q: FloatArray, robot: Robot) -> list[JointUse]:
    """Per joint: the campaign's minimum and maximum against the joint limits."""
    return [
        JointUse(j + 1, float(q[:, j].min()), float(q[:, j].max()),
                 float(robot.q_min[j]), float(robot.q_max[j]))
        for j in range(q.shape[1])
    ]  # fmt: skip


def _join(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _std_text(d: Determination) -> str:
    return f"{to_display(d.std, d.unit):.3g} {display_unit(d.unit)}"


def summary_sentence(
    usage: Sequence[JointUse],
    found: Sequence[Determination],
    prior: bool = True,
    what: str = "campaign",
    moved: Sequence[str] = (),
) -> str | None:
    """One sentence a user understands about what the campaign cannot tell, or None.

    E.g. "joints 4 and 5 moved only 8.0 and 7.9 deg: this campaign cannot tell alpha[4],
    theta[5] and d[6] apart; their tolerances (the prior) set them, not the data". The spans
    are each joint's range over the campaign, to 0.1 deg; ``what`` names it ("plan" for poses
    not measured yet). One story per parameter: a parameter without a tolerance is *free*, and
    no prior sets it ("free: the data leave tool.x undetermined (std 22 mm)"); one named in
    ``moved`` (beyond 3 tolerances) is said to have moved although the data do not determine
    it, never to be set by its tolerance.
    """
    lost = [d for d in found if d.status == "not_determined"]
    still = [u for u in usage if np.degrees(u.span) < BARELY_MOVED_DEG]
    if not lost and not still:
        return None
    head = ""
    if still:
        joints = _join([str(u.joint) for u in still])
        spans = _join([f"{np.degrees(u.span):.1f}" for u in still])
        noun = "joint" if len(still) == 1 else "joints"
        verb = "move" if what == "plan" else "moved"
        head = f"{noun} {joints} {verb} only {spans} deg"
    if not lost:
        those = "that joint" if len(still) == 1 else "those joints"
        return f"{head}: the parameters of {those} rest on few independent poses"
    names = [d.name for d in lost]
    many = len(names) > 1
    text = (
        f"this {what} cannot tell {_join(names)} apart"
        if many
        else f"this {what} cannot determine {names[0]}"
    )
    text += _who_sets(lost, prior, set(moved))
    return f"{head}: {text}" if head else f"{text[0].upper()}{text[1:]}"


def _who_sets(lost: Sequence[Determination], prior: bool, moved: set[str]) -> str:
    """What sets each undetermined parameter: its tolerance, nothing (free), or nothing that
    held it (moved beyond 3 tolerances)."""
    held = [d.name for d in lost if not d.free and d.name not in moved]
    free = [d for d in lost if d.free]
    away = [d.name for d in lost if not d.free and d.name in moved]
    parts = []
    if held:
        many = len(held) > 1
        whose = "" if len(held) == len(lost) else f" ({_join(held)})"
        parts.append(
            (f"their tolerances{whose} (the prior) set them, not the data" if many
             else f"its tolerance{whose} (the prior) sets it, not the data")
            if prior
            else ("without a prior their values are arbitrary" if many
                  else "without a prior its value is arbitrary")
        )  # fmt: skip
    if free:
        stds = ", ".join(f"{d.name} {_std_text(d)}" for d in free)
        parts.append(f"free (no tolerance, so no prior holds them): the data leave "
                     f"{_join([d.name for d in free])} undetermined (std {stds})")  # fmt: skip
    if away:
        parts.append(
            f"{_join(away)} moved beyond 3 tolerances all the same: the prior could "
            "not hold what the data pulled, so those values are not the robot's"
        )
    return "; " + "; ".join(parts)
