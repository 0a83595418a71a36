"""Planning a contact campaign: which poses touch which plane, or sit in which socket.

A contact plan states its planes (or sockets) as :mod:`robcal.contact_simulation` places them
for ``robcal simulate`` (the first ``--planes K`` of its default planes, the first ``--points K``
of its sockets, scaled by the robot's size). Its candidates are contacts of the nominal robot:
the instrument record's ``plan_targets`` says where each puts the tool point (a point of a
plane's patch lifted by the probe radius, or a socket), and the robot is driven there from a
random start in the joint box (:func:`robcal.contact_simulation.drive`), so the tool's
orientation varies from candidate to candidate; a candidate is kept when it reaches its target
inside the joint box and passes every constraint of the pool (workspace, floor, singularity).
The rows of a candidate are then those of the :class:`~robcal.problems.contact.ContactProblem`
``robcal calibrate --instrument plane|fixed-point`` builds, with the same candidate parameters:
the robot's MDH and tool point, each plane's tilts and offset or each socket's position, and,
when nothing fixes the robot's size, its longest link held at the drawing
(:func:`robcal.problems.contact.scale_held`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal import instruments
from robcal.contact_simulation import default_planes, default_sockets, drive
from robcal.errors import DataError, InputError
from robcal.kinematics import tool_points
from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import RADIUS_NAME, Planes
from robcal.planning.candidates import Constraints, Pool, check_constraints, satisfied
from robcal.problems.contact import (
    MIN_TURN_DEG,
    ContactProblem,
    check_plane_orientations,
    turn_angles,
)
from robcal.problems.contact import scale_held as _scale_held_of
from robcal.robot import Robot, parallel_betas

FloatArray = NDArray[np.float64]

#: Candidate contacts drawn when the request names none: each costs a damped least-squares
#: drive of the robot (about 1 ms), so fewer than the 20,000 free poses of a draw-wire plan.
CONTACT_CANDIDATES = 3000
#: The label column of each contact instrument's files (:mod:`robcal.io.contact_file`).
LABEL_COLUMN = {"plane": "plane", "fixed-point": "point"}
#: What a contact plan's predicted validation RMS is of: what ``robcal calibrate``'s
#: validation reports for the instrument, at fresh contacts.
VALIDATION_WORDS = {
    "plane": "a touch's distance from its plane (mm), at fresh touches of the stated planes",
    "fixed-point": "a seated ball centre's distance from its socket (mm, the length of its "
    "3-vector), at fresh poses in the stated sockets",
}
#: Poses per plane or socket below which its 3 unknowns are not determined.
MIN_PER_LABEL = 3
#: Distance (mm) within which a drive counts as having reached its contact.
REACH_TOL = 1e-6
_BATCH = 2048


@dataclass(frozen=True)
class Fixture:
    """The planes or sockets a contact plan states, as its measurement model, and each plane's
    touched half-size (mm; None for sockets)."""

    model: Planes | FixedPoints
    extent: FloatArray | None = None

    @property
    def labels(self) -> tuple[str, ...]:
        """The planes' or sockets' labels."""
        return self.model.labels

    def to_dict(self) -> dict[str, Any]:
        """``plan.json``'s ``planes`` or ``sockets`` entry (mm): each label's point and normal
        (and patch half-size), the probe radius; or each socket's position and the known
        distances."""
        m = self.model
        if isinstance(m, Planes):
            assert self.extent is not None
            rows = zip(m.labels, m.points, m.normals, self.extent, strict=True)
            planes = {lab: {"point_mm": list(p), "normal": list(n), "half_size_mm": float(h)}
                      for lab, p, n, h in rows}  # fmt: skip
            return {"planes": planes, "probe_radius_mm": m.radius}
        pos = zip(m.labels, m.positions()[0], strict=True)
        return {
            "sockets_mm": {lab: [float(v) for v in p] for lab, p in pos},
            "distances_mm": {f"{a}-{b}": d for a, b, d in m.distances},
        }


def default_fixture(
    robot: Robot, instrument: str, count: int | None, sigma: float, radius: float | None
) -> Fixture:
    """robcal's default planes (``count`` of them, default 3, probe radius ``radius``, default
    3 mm) or sockets (default 2, the first two a known distance apart), as ``robcal simulate``
    places them.

    Raises
    ------
    InputError
        A count outside the defaults, or planes all parallel (one plane), in one sentence.
    """
    if instrument == "plane":
        planes, half = default_planes(robot, 3.0 if radius is None else float(radius),
                                      3 if count is None else count)  # fmt: skip
        planes = Planes(planes.labels, planes.points, planes.normals, radius=planes.radius,
                        sigma=sigma)  # fmt: skip
        check_plane_orientations(planes)
        return Fixture(planes, half)
    if radius is not None:
        raise InputError("--probe-radius applies to --instrument plane")
    free, known = default_sockets(robot, 2 if count is None else count)
    tied = tuple((a, b, d) for (a, b), d in known.items())
    return Fixture(FixedPoints(free.labels, free.start, tied, sigma=sigma))


def check_poses(instrument: str, fixture: Fixture, n_poses: int) -> None:
    """Refuse fewer poses than every plane or socket needs for its 3 unknowns."""
    k = len(fixture.labels)
    need = MIN_PER_LABEL * k
    if n_poses < need:
        what, verb = (("plane", "touch each") if instrument == "plane"
                      else ("socket", "seat the ball in each"))  # fmt: skip
        raise InputError(f"--poses {n_poses} for {k} {what}(s): each {what} has 3 unknowns, so "
                         f"{verb} at least {MIN_PER_LABEL} times: plan at least {need} poses, "
                         f"better 10 per {what}")  # fmt: skip


def contact_pool(
    robot: Robot,
    instrument: str,
    fixture: Fixture,
    constraints: Constraints,
    n: int,
    rng: np.random.Generator,
    progress: Callable[[int, int], None] | None = None,
) -> Pool:
    """``n`` candidate contacts of the nominal ``robot`` (a :class:`Pool` with ``label``):
    targets from the instrument record's ``plan_targets``, each reached from a random start in
    the joint box and kept when it passes the constraints. ``rejected`` counts the contacts
    not reached inside the joint box (``reach``) and each constraint's refusals.

    Raises
    ------
    InputError
        When fewer than ``n`` of ``20 n`` drives give a contact inside the constraints.
    """
    check_constraints(robot, constraints)
    targets_of = instruments.get(instrument).plan_targets
    assert targets_of is not None
    box = constraints.joint_box
    kept_q: list[FloatArray] = []
    kept_l: list[NDArray[np.intp]] = []
    rejected = {"reach": 0, "constraints": 0}
    accepted = drawn = 0
    while accepted < n and drawn < 20 * n:
        size = min(_BATCH, 20 * n - drawn)
        targets, label = targets_of(fixture.model, fixture.extent, size, rng)
        start = rng.uniform(box[:, 0], box[:, 1], (size, robot.n_joints))
        q, reached = drive(robot, start, targets, REACH_TOL, box)
        ok = reached & satisfied(robot, constraints, q, tool_points(robot, q))
        rejected["reach"] += int(np.sum(~reached))
        rejected["constraints"] += int(np.sum(reached & ~ok))
        take = np.flatnonzero(ok)[: n - accepted]
        kept_q.append(q[take])
        kept_l.append(label[take])
        accepted += take.size
        drawn += size
        if progress is not None:
            progress(accepted, n)
    if accepted < n:
        raise InputError(f"only {accepted:,} of {drawn:,} contacts drawn are reached inside the "
                         f"joint box and the constraints ({rejected['reach']:,} not "
                         f"reached), {n:,} are needed: widen --joint-box or the constraints, "
                         "or lower --candidates")  # fmt: skip
    q = np.concatenate(kept_q)
    return Pool(q, tool_points(robot, q), drawn, rejected, np.concatenate(kept_l))


def contact_candidates(
    robot: Robot, problem: ContactProblem, extras: Sequence[str]
) -> tuple[list[str], tuple[str, str] | None]:
    """The candidates a contact calibration starts from (as :mod:`robcal.campaign` builds a
    contact part's): MDH, the tool point, the betas with ``beta``, each plane's or socket's
    own parameters (never the probe radius), without the link held to fix the size; and that
    link with its sentence, or None."""
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    names += [r.name for r in robot.parameters() if r.block == "tool"]
    if "beta" in extras:
        names += parallel_betas(robot)
    held = _scale_held_of(problem, names)
    own = [n for n in problem.names[problem.chain.n_parameters :] if n != RADIUS_NAME]
    return [n for n in names if held is None or n != held[0]] + own, held


def check_design(robot: Robot, fixture: Fixture, q: FloatArray, label: NDArray[np.intp]) -> None:
    """Refuse a design that ``robcal calibrate`` would refuse: a plane or socket with fewer
    than 3 poses, a socket whose poses turn the tool by less than the calibration's minimum."""
    counts = np.bincount(label, minlength=len(fixture.labels))
    what = "plane" if isinstance(fixture.model, Planes) else "socket"
    for lab, c in zip(fixture.labels, counts, strict=True):
        if c < MIN_PER_LABEL:
            raise InputError(f"the plan gives {what} {lab!r} only {c} pose(s), fewer than its 3 "
                             "unknowns need: plan more poses")  # fmt: skip
    if what == "socket":
        turns = turn_angles(robot, q, label, len(fixture.labels))
        for lab, t in zip(fixture.labels, turns, strict=True):
            if t < MIN_TURN_DEG:
                raise InputError(f"the plan's poses of socket {lab!r} turn the tool by only "
                                 f"{t:.1f} deg: widen the joint box of the wrist")  # fmt: skip


def fixture_from_plan(doc: Mapping[str, Any], instrument: str, where: str) -> Fixture:
    """The planes or sockets a ``plan.json`` states (its ``fixture`` entry, written by
    :meth:`Fixture.to_dict`).

    Raises
    ------
    DataError
        A plan of another instrument, or an entry that is not as written.
    """
    if doc.get("instrument") != instrument:
        raise DataError(f"{where} plans --instrument {doc.get('instrument')!r}, not "
                        f"{instrument!r}: simulate it with --instrument "
                        f"{doc.get('instrument')}")  # fmt: skip
    f: Any = doc.get("fixture")
    try:
        if instrument == "plane":
            rows = f["planes"]
            labels = tuple(rows)
            pts = tuple(tuple(float(v) for v in rows[k]["point_mm"]) for k in labels)
            nrm = tuple(tuple(float(v) for v in rows[k]["normal"]) for k in labels)
            half = np.array([float(rows[k]["half_size_mm"]) for k in labels])
            radius = float(f["probe_radius_mm"])
            return Fixture(Planes(labels, pts, nrm, radius=radius), half)  # type: ignore[arg-type]
        pos = f["sockets_mm"]
        labels = tuple(pos)
        tied = []
        for key, d in f.get("distances_mm", {}).items():
            a, b = str(key).split("-")
            tied.append((a, b, float(d)))
        start = tuple(tuple(float(v) for v in pos[k]) for k in labels)
        return Fixture(FixedPoints(labels, start, tuple(tied)))  # type: ignore[arg-type]
    except (KeyError, TypeError, ValueError, AttributeError):
        raise DataError(f"{where}: its 'fixture' entry does not state the planned "
                        f"{'planes' if instrument == 'plane' else 'sockets'}; plan again with "
                        f"robcal plan --instrument {instrument}") from None  # fmt: skip


def read_plan_fixture(path: Any, instrument: str) -> Fixture:
    """The planes or sockets of the ``plan.json`` at ``path``."""
    import json
    from pathlib import Path

    where = str(path)
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{where}: cannot read the plan ({exc})") from None
    if not isinstance(doc, dict):
        raise DataError(f"{where}: not a plan (a JSON object)")
    return fixture_from_plan(doc, instrument, where)
