"""What ``robcal plan`` asks for, as one request the Python API can make too.

A :class:`PlanRequest` is a new campaign to plan (an instrument, fixed anchors or a region to
place them in, a number of stations) or, with ``audit``, a measured campaign to evaluate and
extend. :func:`run_plan` checks that its parts fit together (one
:class:`~robcal.errors.InputError` naming the option otherwise), reads the audited file, and
plans with :func:`robcal.planning.plan.plan_campaign` or
:func:`robcal.planning.plan.audit_campaign`. Nothing here prints or writes: the
:class:`~robcal.planning.plan.Plan` goes to :func:`robcal.report.plan_report.write_plan`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robcal.errors import InputError
from robcal.io.dataset import ColumnMap
from robcal.planning.candidates import Constraints
from robcal.planning.plan import CURVE_POSES, Plan
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: The smallest candidate pool worth planning from.
MIN_CANDIDATES = 100


@dataclass(frozen=True)
class PlanRequest:
    """One campaign to plan, as ``robcal plan``'s options describe it.

    Attributes
    ----------
    constraints : Constraints
        Where the candidate poses may lie.
    instrument : {"drawwire", "tracker", "ballbar", "plane", "fixed-point"}
    poses : int
        Poses to plan (with ``audit``: extra poses to add).
    anchors : sequence of (x, y, z), optional
        Fixed draw-wire anchors (mm), one per station.
    anchor_region : array (3, 2), optional
        A box (mm) in which the planner places each anchor (not with ``anchors``).
    stations : int
        Draw-wire stations (with ``anchors``: 1 or their number).
    bar_length : float, optional
        Ballbar length (mm).
    criterion : str
        Design criterion (:func:`robcal.planning.design.select`).
    sigma : float, optional
        Accuracy of one reading (mm; default: the instrument's).
    candidates : int, optional
        Candidate poses drawn inside the constraints (at least :data:`MIN_CANDIDATES`; default
        20,000, or :data:`~robcal.planning.contact.CONTACT_CANDIDATES` contacts).
    planes, points : int, optional
        How many of robcal's default planes (``plane``; 1 to 3, default 3) or sockets
        (``fixed-point``; 1 to 3, default 2) the contacts are on, as ``robcal simulate``'s.
    probe_radius : float, optional
        The probe ball's radius (mm; ``plane``; default 3).
    extras, tolerance
        As for calibrate: extra parameters, tolerance overrides.
    curve : bool
        Predict the accuracy against the number of poses
        (:data:`~robcal.planning.plan.CURVE_POSES`).
    seed : int
        Seed of the candidate pool.
    workers, scheduler
        Where the curve's designs run (:func:`robcal.fanout.run`).
    audit : Path, optional
        A measured campaign to evaluate, read with ``columns``; its anchors come from the data.
    """

    constraints: Constraints
    instrument: str = "drawwire"
    poses: int = 30
    anchors: Sequence[tuple[float, float, float]] | None = None
    anchor_region: FloatArray | None = None
    stations: int = 1
    bar_length: float | None = None
    criterion: str = "D"
    sigma: float | None = None
    candidates: int | None = None
    extras: tuple[str, ...] = ()
    tolerance: str = ""
    curve: bool = True
    seed: int = 0
    workers: int = 1
    scheduler: str | None = None
    audit: Path | None = None
    columns: ColumnMap | None = None
    planes: int | None = None
    points: int | None = None
    probe_radius: float | None = None

    @property
    def n_candidates(self) -> int:
        """The candidates to draw: as asked, or the instrument's default."""
        from robcal import instruments
        from robcal.planning.contact import CONTACT_CANDIDATES

        if self.candidates is not None:
            return self.candidates
        try:
            contact = instruments.get(self.instrument).plan_targets is not None
        except InputError:
            contact = False
        return CONTACT_CANDIDATES if contact else 20000

    def check(self) -> None:
        """Refuse options that do not fit together, before anything is read or drawn."""
        if self.n_candidates < MIN_CANDIDATES:
            raise InputError(f"--candidates must be at least {MIN_CANDIDATES}, got "
                             f"{self.candidates}")  # fmt: skip
        self._check_contact()
        fixed = self.anchors
        if self.audit is not None:
            if fixed is not None or self.anchor_region is not None:
                raise InputError("--audit takes the anchors from the data; drop --anchor "
                                 "and --anchor-region")  # fmt: skip
            return
        if self.constraints.cable is not None and self.instrument != "drawwire":
            raise InputError("--cable applies to --instrument drawwire only")
        if fixed is not None and self.anchor_region is not None:
            raise InputError("give --anchor (fixed) or --anchor-region (robcal chooses), not "
                             "both")  # fmt: skip
        if fixed is not None and self.stations not in (1, len(fixed)):
            raise InputError(f"--stations {self.stations} but {len(fixed)} anchor(s) in "
                             "--anchor")  # fmt: skip

    def _check_contact(self) -> None:
        """Refuse the contact options with another instrument, and the draw-wire ones with a
        contact instrument."""
        from robcal import instruments

        try:
            name = instruments.get(self.instrument).name
        except InputError:
            return  # make_setup names the instrument
        for opt, given, wanted in (("--planes", self.planes, "plane"),
                                   ("--probe-radius", self.probe_radius, "plane"),
                                   ("--points", self.points, "fixed-point")):  # fmt: skip
            if given is not None and name != wanted:
                raise InputError(f"{opt} applies to --instrument {wanted}")
        if name not in ("plane", "fixed-point"):
            return
        wire = [opt for opt, on in (("--anchor", self.anchors is not None),
                                    ("--anchor-region", self.anchor_region is not None),
                                    ("--stations", self.stations != 1),
                                    ("--audit", self.audit is not None)) if on]  # fmt: skip
        if wire:
            raise InputError(f"{', '.join(wire)}: not for --instrument {name}, whose plan "
                             f"states its {name}s (--{'planes' if name == 'plane' else 'points'} "
                             "K)")  # fmt: skip


def run_plan(
    robot: Robot, request: PlanRequest, progress: Callable[[str], None] | None = None
) -> Plan:
    """The plan ``request`` asks for, for ``robot`` (its tool point and payload included);
    ``progress`` is told each stage ("drawing candidates: 2,000 of 20,000", "planning",
    "fitting the measured readings")."""
    from robcal.planning.plan import (
        audit_campaign,
        fit_measured,
        make_setup,
        plan_campaign,
        setup_from_data,
    )

    request.check()
    rng = np.random.default_rng(request.seed)
    r = request

    def drawn(accepted: int, wanted: int) -> None:
        if progress is not None:
            progress(f"drawing candidates: {accepted:,} of {wanted:,}" if accepted < wanted
                     else "planning")  # fmt: skip

    if r.audit is not None:
        from robcal.io.dataset import read_dataset

        data = read_dataset(r.audit, robot.n_joints, r.columns or ColumnMap())
        setup = setup_from_data(robot, data, r.sigma, r.extras)
        result = audit_campaign(robot, setup, data.q, data.station, r.constraints, rng, r.poses,
                                r.criterion, r.n_candidates, r.extras, r.tolerance,
                                drawn)  # fmt: skip
        assert result.audit is not None
        result.audit["file"] = str(r.audit)
        if progress is not None:
            progress("fitting the measured readings")
        result.audit["fit"] = fit_measured(robot, data, result.free, setup.sigma)
        return result
    n_st = len(r.anchors) if r.anchors is not None else r.stations
    setup = make_setup(robot, r.instrument, r.sigma, r.anchors, n_st, r.bar_length,
                       r.planes if r.points is None else r.points, r.probe_radius)  # fmt: skip
    return plan_campaign(
        robot, setup, r.poses, r.constraints, rng, r.criterion, r.n_candidates, r.anchor_region,
        r.extras, r.tolerance, curve=CURVE_POSES if r.curve else None, workers=r.workers,
        scheduler=r.scheduler, progress=drawn,
    )  # fmt: skip
