"""Simulated joint errors of the streams and the drives: a latency between the joints and the
readings, joint transmission errors (harmonics of each joint angle) and backlash.

:class:`JointErrors` says which; :func:`with_joint_errors` turns a simulated campaign
(:class:`robcal.simulation.SyntheticStations`) into the same campaign read at the joints the
true geometry saw, keeping its noise and any unmodelled reading error. The truth is written the
way the joint blocks (:mod:`robcal.problems.latency`, :mod:`robcal.problems.harmonics`,
:mod:`robcal.problems.backlash`) name and sign it, but computed here without them:

- latency ``L`` samples: the reading of row ``i`` is taken at the joints of row ``i - L`` of
  the commanded path (a cubic spline through the rows, so ``L`` may be fractional; the first
  rows extrapolate it);
- harmonic ``(j, k, A, phi)``: joint ``j`` turns by ``A sin(k q_j + phi)``, which is
  ``harm[j].sin{k} = A cos(phi)`` and ``harm[j].cos{k} = A sin(phi)``;
- backlash ``b_j``: joint ``j`` turns by ``-b_j s / 2``, ``s`` the sign of its last row-to-row
  motion (carried while still, the first motion's before it).

The errors act in that order: the drives' errors at the joints of the reading's instant.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import InputError
from robcal.kinematics import tool_points
from robcal.robot import Robot
from robcal.simulation import Loading, SyntheticStations

FloatArray = NDArray[np.float64]

#: A joint changing by less than this between rows is still (rad), as in the backlash block.
STILL_RAD = 1e-6


@dataclass(frozen=True)
class Harmonic:
    """One transmission-error term: joint ``joint`` (1-based) turns by
    ``amplitude sin(k q + phase)`` (rad)."""

    joint: int
    k: int
    amplitude: float
    phase: float = 0.0


@dataclass(frozen=True)
class JointErrors:
    """What the true joints add to the commanded ones (see the module notes).

    Attributes
    ----------
    latency : float
        Readings late by this many samples of row order.
    harmonics : tuple of Harmonic
    backlash : tuple of float, optional
        The play of each joint (rad), or None.
    """

    latency: float = 0.0
    harmonics: tuple[Harmonic, ...] = ()
    backlash: tuple[float, ...] | None = None

    def __bool__(self) -> bool:
        return bool(self.latency or self.harmonics or
                    (self.backlash is not None and any(self.backlash)))  # fmt: skip

    def true_joints(self, q: FloatArray) -> FloatArray:
        """The joints the true geometry sees (n_poses, n_joints), rad, at commanded ``q``."""
        qa = np.asarray(q, dtype=np.float64)
        at = _late(qa, self.latency) if self.latency else qa.copy()
        out = at.copy()
        for h in self.harmonics:
            out[:, h.joint - 1] += h.amplitude * np.sin(h.k * at[:, h.joint - 1] + h.phase)
        if self.backlash is not None:
            b = np.asarray(self.backlash, dtype=np.float64)
            if b.size != qa.shape[1]:
                raise InputError(f"--backlash: {b.size} values for a robot of {qa.shape[1]} "
                                 "joints; give one value for all or one per joint")  # fmt: skip
            out += -0.5 * b * _last_directions(qa)
        return out

    def description(self) -> dict[str, Any]:
        """The truth file's ``joint_errors`` entry (deg, samples), named as the blocks' records."""
        out: dict[str, Any] = {}
        if self.latency:
            out["latency"] = {"samples": float(self.latency), "record": "latency",
                              "convention": "readings late by this many rows"}  # fmt: skip
        if self.harmonics:
            out["harmonics"] = [
                {"joint": h.joint, "k": h.k, "amplitude_deg": float(np.degrees(h.amplitude)),
                 "phase_deg": float(np.degrees(h.phase)),
                 f"harm[{h.joint}].sin{h.k}": float(np.degrees(h.amplitude * np.cos(h.phase))),
                 f"harm[{h.joint}].cos{h.k}": float(np.degrees(h.amplitude * np.sin(h.phase)))}
                for h in self.harmonics
            ]  # fmt: skip
        if self.backlash is not None:
            out["backlash"] = {f"backlash[{j + 1}]": float(np.degrees(v))
                               for j, v in enumerate(self.backlash)}  # fmt: skip
            out["backlash_convention"] = ("dq = -b s / 2, s the sign of the joint's last motion "
                                          "in row order")  # fmt: skip
        return out


def _late(q: FloatArray, samples: float) -> FloatArray:
    """The joints ``samples`` rows earlier along the path (a cubic spline over the rows)."""
    from scipy.interpolate import CubicSpline

    rows = np.arange(q.shape[0], dtype=np.float64)
    if q.shape[0] < 4:
        raise InputError("--latency needs a path of at least 4 poses")
    return np.asarray(CubicSpline(rows, q, axis=0, extrapolate=True)(rows - samples))


def _last_directions(q: FloatArray) -> FloatArray:
    """Per row and joint, the sign of the joint's last motion (a plain loop over the rows)."""
    n, m = q.shape
    out = np.zeros((n, m))
    for j in range(m):
        first = next((np.sign(q[i + 1, j] - q[i, j]) for i in range(n - 1)
                      if abs(q[i + 1, j] - q[i, j]) > STILL_RAD), 0.0)  # fmt: skip
        s = first
        out[0, j] = s
        for i in range(1, n):
            step = q[i, j] - q[i - 1, j]
            if abs(step) > STILL_RAD:
                s = np.sign(step)
            out[i, j] = s
    return out


def with_joint_errors(
    sim: SyntheticStations, nominal: Robot, errors: JointErrors, loading: Loading | None = None
) -> SyntheticStations:
    """``sim`` read at the joints its true geometry saw with ``errors`` (and bent by
    ``loading`` at those joints): ``true`` recomputed, ``measured`` keeping ``sim``'s noise
    and unmodelled error, ``description`` with ``joint_errors``."""
    if not errors:
        return sim
    q_true = errors.true_joints(sim.q)
    if loading is not None:
        q_true = q_true + loading.deflection(nominal, q_true)
    points = tool_points(sim.true_robot, q_true)
    true = np.empty(sim.q.shape[0])
    for k, sensor in enumerate(sim.sensors):
        rows = sim.station == k
        true[rows] = sensor.predict(points[rows])
    measured = sim.measured - sim.true + true
    description = {**sim.description, "joint_errors": errors.description()}
    return replace(sim, true=true, measured=measured, description=description)


def parse_harmonics(text: str | None, n_joints: int) -> tuple[Harmonic, ...]:
    """``J:K:AMP_DEG[:PHASE_DEG],...`` (``--harmonics``): joint, harmonic, amplitude and phase
    (deg, default 0) of each term."""
    if not text:
        return ()
    out = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        fields = part.split(":")
        try:
            if len(fields) not in (3, 4):
                raise ValueError
            j, k = int(fields[0]), int(fields[1])
            amp, phase = float(fields[2]), float(fields[3]) if len(fields) == 4 else 0.0
        except ValueError:
            raise InputError(f"--harmonics: {part!r} must be JOINT:K:AMPLITUDE_DEG[:PHASE_DEG], "
                             "e.g. 2:1:0.01 or 3:2:0.005:90") from None  # fmt: skip
        if not 1 <= j <= n_joints or k < 1:
            raise InputError(f"--harmonics: {part!r}: joint 1..{n_joints}, harmonic 1 or more")
        if not (np.isfinite(amp) and np.isfinite(phase) and abs(amp) <= 1.0):
            raise InputError(f"--harmonics: {part!r}: the amplitude must be a number of at "
                             "most 1 deg (transmission errors are arc minutes)")  # fmt: skip
        out.append(Harmonic(j, k, float(np.radians(amp)), float(np.radians(phase))))
    return tuple(out)


def parse_backlash(text: str | None, n_joints: int) -> tuple[float, ...] | None:
    """``DEG`` (every joint) or ``DEG,DEG,...`` (one per joint) of ``--backlash``, in rad."""
    if not text:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--backlash must be DEG or one DEG per joint, got {text!r}") from None
    if len(values) == 1:
        values *= n_joints
    if len(values) != n_joints:
        raise InputError(f"--backlash: {len(values)} values for a robot of {n_joints} joints; "
                         "give one value for all or one per joint")  # fmt: skip
    if not all(np.isfinite(v) and 0 <= v <= 1.0 for v in values):
        raise InputError(f"--backlash: each play must be 0 to 1 deg, got {text!r}")
    return tuple(float(np.radians(v)) for v in values)
