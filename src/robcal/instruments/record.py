"""The record of one instrument: what it measures, its model, its columns, its sigma, its problem.

An :class:`Instrument` is data plus two small functions: ``plan_model`` (the measurement model a
plan assumes, from a sigma and the anchors a plan places) and ``plan_problem`` (the problem at
planned poses with zero readings, whose rows are the planner's candidate rows: the Jacobian does
not depend on the readings). How a predicted tool point is taken into the instrument's frame is
the measurement model's own job (``frame_jacobians``, ``stands_at``), so no caller asks which
instrument it holds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.problems.base import ProblemBase
from robcal.problems.chain import JointBlock
from robcal.robot import Robot

FloatArray = NDArray[np.float64]
#: ``plan_problem(robot, model, q, station, free, blocks)``: the zero-reading problem at ``q``.
PlanProblem = Callable[
    [Robot, Any, FloatArray, NDArray[np.intp], Sequence[str], Sequence[JointBlock]], ProblemBase
]
#: ``plan_model(sigma, anchors, labels)``: the measurement model a plan assumes.
PlanModel = Callable[[float, "FloatArray | None", tuple[str, ...]], Any]
#: ``plan_targets(model, extent, n, rng)``: where ``n`` candidate contacts put the tool point
#: (n, 3, mm, world frame) and each one's label index (n,), for a contact instrument's stated
#: planes or sockets ``model``; ``extent`` (K,) is each plane's touched half-size (mm).
PlanTargets = Callable[
    [Any, "FloatArray | None", int, np.random.Generator], tuple[FloatArray, NDArray[np.intp]]
]


@dataclass(frozen=True)
class Column:
    """A column an instrument reads: its role in a column map, its default names, its unit."""

    role: str
    default: str
    unit: str


@dataclass(frozen=True)
class Instrument:
    """One instrument robcal calibrates from.

    Attributes
    ----------
    name : str
        The one name every file and result uses (campaign ``instrument:``, plan.json,
        result.json).
    aliases : tuple of str
        Other spellings accepted on input, read as ``name``.
    measures : str
        What one reading is, in words.
    model : str
        The measurement model, in words, and its class (``model_class``).
    columns : tuple of Column
        The columns its files hold.
    sigma : float
        The default stated accuracy of one reading (mm, 1 sigma), used by every path that is
        given none; ``sigma_note`` says where the figure comes from.
    error : str
        What its validation error is: ``distance``, ``position`` or ``length``.
    problem : str
        The problem class its readings build (:mod:`robcal.problems`).
    words : str
        What identifiability calls it ("draw-wire sensor", "laser tracker", "ballbar").
    frame : str
        How a predicted tool point is taken into its frame (the model's ``frame_jacobians``).
    plan_model, plan_problem : callable or None
        How the planner makes its candidate rows; None when it cannot be planned.
    plan_targets : callable or None
        For a contact instrument (whose plan states its planes or sockets instead of a
        ``plan_model``): where its candidate contacts put the tool point, each with its label;
        the planner drives the nominal robot there from random starts.
    """

    name: str
    aliases: tuple[str, ...]
    measures: str
    model: str
    model_class: type
    columns: tuple[Column, ...]
    sigma: float
    sigma_note: str
    error: str
    problem: str
    words: str
    frame: str
    plan_model: PlanModel | None = None
    plan_problem: PlanProblem | None = None
    plan_targets: PlanTargets | None = None

    @property
    def plannable(self) -> bool:
        """Whether ``robcal plan`` plans for it."""
        made = self.plan_model is not None or self.plan_targets is not None
        return made and self.plan_problem is not None

    def row(self) -> dict[str, str]:
        """What ``robcal instruments`` prints for it: name (and aliases), what it measures, the
        default sigma and the columns it reads."""
        cols = ", ".join(f"{c.default} ({c.unit})" for c in self.columns)
        return {
            "name": self.name,
            "aliases": ", ".join(self.aliases),
            "measures": self.measures,
            "sigma_mm": f"{self.sigma:g}",
            "columns": cols,
        }
