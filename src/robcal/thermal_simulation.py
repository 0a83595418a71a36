"""A simulated campaign whose arm warms up: every length longer at each reading's temperature.

:class:`Warming` says how the temperature drifts along the rows and how much the arm expands;
:func:`with_warming` turns a simulated campaign (:class:`robcal.simulation.SyntheticStations`)
into the same campaign read by an arm whose MDH ``a`` and ``d`` and tool point are exactly
``1 + coefficient (T - 20 deg C)`` times the true robot's at each row (a scaled robot per pose,
through :class:`robcal.kinematics.ManyRobots`: not the chain's formula of
:mod:`robcal.problems.thermal`, so the tests compare two implementations), keeping its noise
and any unmodelled reading error. The true robot written beside it is the arm at 20 deg C.

Drifts (``--temperature START:END[:PROFILE]``), over the rows ``i = 0 .. n - 1``:

- ``linear`` (default): ``T = START + (END - START) i / (n - 1)``;
- ``warmup``: a first-order approach, ``T = START + (END - START) (1 - exp(-3 i / (n - 1))) /
  (1 - exp(-3))``: fast at first, levelling off, reaching ``END`` at the last row (the time
  constant a third of the campaign), as a cold robot run through a campaign from switch-on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import InputError
from robcal.joint_error_simulation import JointErrors
from robcal.kinematics import ManyRobots
from robcal.problems.thermal import DEFAULT_REFERENCE_C, TEMPERATURE
from robcal.robot import Robot, geometry_layout
from robcal.simulation import Loading, SyntheticStations

FloatArray = NDArray[np.float64]

#: The expansion coefficient (1/K) when ``--thermal-coefficient`` names none: structural steel
#: (about 11 to 13 um/(m K)); a cast-aluminium arm is about 2.3e-5.
STEEL = 1.2e-5
#: The drifts ``--temperature`` offers.
PROFILES = ("linear", "warmup")


@dataclass(frozen=True)
class Warming:
    """The temperature along a campaign's rows and the arm's expansion.

    Attributes
    ----------
    start_c, end_c : float
        The first and last row's temperature (deg C).
    coefficient : float
        Linear expansion of every length (1/K).
    profile : {"linear", "warmup"}
        The drift between them (module notes).
    """

    start_c: float
    end_c: float
    coefficient: float = STEEL
    profile: str = "linear"

    def check(self) -> None:
        """Refuse temperatures, coefficients or drifts that no shop sees."""
        if self.profile not in PROFILES:
            raise InputError(f"--temperature: the drift must be linear or warmup, got "
                             f"{self.profile!r}")  # fmt: skip
        for t in (self.start_c, self.end_c):
            if not (math.isfinite(t) and -50.0 <= t <= 100.0):
                raise InputError(f"--temperature: {t:g} deg C is outside -50 to 100 deg C")
        if not (math.isfinite(self.coefficient) and 0.0 <= self.coefficient <= 1e-4):
            raise InputError(f"--thermal-coefficient must be 0 to 1e-4 per K (steel 1.2e-5, "
                             f"aluminium 2.3e-5), got {self.coefficient:g}")  # fmt: skip

    def temperatures(self, n_poses: int) -> FloatArray:
        """Each row's temperature (deg C), shape (n_poses,)."""
        u = np.linspace(0.0, 1.0, n_poses) if n_poses > 1 else np.zeros(n_poses)
        if self.profile == "warmup":
            u = (1.0 - np.exp(-3.0 * u)) / (1.0 - np.exp(-3.0))
        return np.asarray(self.start_c + (self.end_c - self.start_c) * u)

    def description(self) -> dict[str, Any]:
        """The truth file's ``thermal`` entry, named as the block's record."""
        return {
            "expansion": self.coefficient,
            "expansion_um_per_m_k": self.coefficient * 1e6,
            "record": "expansion",
            "reference_c": DEFAULT_REFERENCE_C,
            "start_c": self.start_c,
            "end_c": self.end_c,
            "profile": self.profile,
            "convention": "every a, d and tool.x/y/z is (1 + expansion (T - reference_c)) times "
            "the true robot's at the row's temperature_c; the base is not scaled",
        }


def parse_temperature(text: str | None, coefficient: float | None) -> Warming | None:
    """``START:END[:PROFILE]`` of ``--temperature`` (deg C) with ``--thermal-coefficient``
    (1/K, default :data:`STEEL`); None without ``--temperature``."""
    if text is None:
        if coefficient is not None:
            raise InputError("--thermal-coefficient applies with --temperature START:END")
        return None
    fields = [f.strip() for f in text.split(":")]
    try:
        if len(fields) not in (2, 3):
            raise ValueError
        start, end = float(fields[0]), float(fields[1])
    except ValueError:
        raise InputError(f"--temperature must be START:END[:linear|warmup] in deg C, e.g. "
                         f"20:30 or 18:28:warmup, got {text!r}") from None  # fmt: skip
    profile = fields[2] if len(fields) == 3 else "linear"
    warming = Warming(start, end, STEEL if coefficient is None else coefficient, profile)
    warming.check()
    return warming


def scaled_points(robot: Robot, q: FloatArray, factor: FloatArray) -> FloatArray:
    """Tool points (n_poses, 3), mm, of ``robot`` with every ``a``, ``d`` and tool length
    ``factor`` (n_poses,) times longer at each pose: one robot per pose."""
    layout = geometry_layout(robot.n_joints)
    X = np.tile(robot.to_vector(), (q.shape[0], 1))
    for block in ("a", "d", "tool"):
        X[:, layout[block]] *= np.asarray(factor)[:, None]
    points = ManyRobots(X, robot.n_joints).tool_points(np.asarray(q)[:, None, :])
    return np.asarray(points[:, 0, :])


def with_warming(
    sim: SyntheticStations,
    nominal: Robot,
    warming: Warming | None,
    errors: JointErrors | None = None,
    loading: Loading | None = None,
) -> SyntheticStations:
    """``sim`` read by an arm that warms as ``warming`` says (the joints as ``errors`` and
    ``loading`` turn them, as :func:`robcal.joint_error_simulation.with_joint_errors` does):
    ``true`` recomputed, ``measured`` keeping ``sim``'s noise and unmodelled error,
    ``temperature_c`` per row, ``description`` with ``thermal``."""
    if warming is None:
        return sim
    warming.check()
    q = errors.true_joints(sim.q) if errors else np.asarray(sim.q)
    if loading is not None:
        q = q + loading.deflection(nominal, q)
    t = warming.temperatures(sim.q.shape[0])
    points = scaled_points(sim.true_robot, q, 1.0 + warming.coefficient * (t - DEFAULT_REFERENCE_C))
    true = np.empty(sim.q.shape[0])
    for k, sensor in enumerate(sim.sensors):
        rows = sim.station == k
        true[rows] = sensor.predict(points[rows])
    measured = sim.measured - sim.true + true
    description = {**sim.description, "thermal": warming.description()}
    return replace(sim, true=true, measured=measured, description=description, temperature_c=t)


__all__ = ["PROFILES", "STEEL", "TEMPERATURE", "Warming", "parse_temperature", "with_warming"]
