"""Contact parts of a calibration: a plane or fixed-point file as its problem, its validation
errors and the link length held when nothing in the campaign fixes the robot's size.

The campaign stages (:mod:`robcal.campaign`) call these for the ``plane`` and ``fixed-point``
instruments as they call the draw-wire, tracker and ballbar builders: the problem is a
:class:`~robcal.problems.contact.ContactProblem` on the identify rows, built by
:func:`~robcal.problems.contact.plane_problem` or
:func:`~robcal.problems.contact.fixed_point_problem` (whose checks name what to measure
instead: too few touches or poses for a label, planes all parallel, a socket whose tool barely
turns), started from the nominal robot's best planes or sockets.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal import instruments
from robcal.errors import DataError, RobcalError
from robcal.estimators.lm import levenberg_marquardt
from robcal.io.contact_file import ContactDataset
from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import RADIUS_NAME
from robcal.problems.base import ProblemBase
from robcal.problems.chain import Chain, JointBlock
from robcal.problems.contact import (
    ContactProblem,
    fixed_point_problem,
    label_indices,
    plane_problem,
    scale_fixed,
    scale_held,
)
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: The registry's contact instruments (a label column, no reading:
#: :mod:`robcal.io.contact_file`).
CONTACT = ("plane", "fixed-point")


def concat(items: Sequence[ContactDataset]) -> ContactDataset:
    """Several contact datasets of one instrument as one (labels matched by name)."""
    first = items[0]
    return ContactDataset(
        ", ".join(dict.fromkeys(d.path for d in items)),
        np.concatenate([d.q for d in items]),
        tuple(lab for d in items for lab in d.labels),
        np.concatenate([d.rows for d in items]),
        first.columns,
    )


def contact_problem(
    robot: Robot,
    data: ContactDataset,
    names: Sequence[str],
    sigma: float,
    blocks: Sequence[JointBlock] = (),
    where: str | None = None,
) -> tuple[ContactProblem, list[str]]:
    """The identify problem of a contact part's rows ``data`` with the robot's candidates
    ``names``, and the instrument's own candidates (each plane's tilts and offset, or each
    socket's position; never the probe radius, which every plane offset absorbs). ``where``
    names the rows in a refusal (default the file).

    Raises
    ------
    InputError
        From the problem's checks, one sentence naming what to measure instead.
    """
    cols = data.columns
    where = f"{data.path if where is None else where}: "
    try:
        if cols.instrument == "plane":
            problem = plane_problem(robot, data.q, data.labels, (), radius=cols.radius,
                                    sigma=sigma, blocks=blocks)  # fmt: skip
        else:
            known = {(a, b): d for a, b, d in cols.distances}
            problem = fixed_point_problem(robot, data.q, data.labels, (), distances=known,
                                          sigma=sigma, blocks=blocks)  # fmt: skip
            problem = _fitted_points(problem)
    except RobcalError as exc:
        raise type(exc)(where + str(exc)) from None
    own = [n for n in problem.names[problem.chain.n_parameters :] if n != RADIUS_NAME]
    return problem.with_free([*names, *own]), own


def check_contact_file(robot: Robot, data: ContactDataset, sigma: float) -> None:
    """The checks of a contact problem on every row of a file, before any split: a label with
    too few poses, planes all parallel, a socket whose tool barely turns (one sentence each,
    naming what to measure instead)."""
    contact_problem(robot, data, (), sigma)


def _fitted_points(problem: ContactProblem) -> ContactProblem:
    """The socket problem started from the points that best fit the nominal robot's ball
    centres (the group means, unless a known distance ties two of them)."""
    own = problem.names[problem.chain.n_parameters :]
    if not isinstance(problem.model, FixedPoints) or not problem.model.distances:
        return problem
    est = levenberg_marquardt(problem.with_free(own), with_covariance=False)
    _, points = problem.split(problem.with_free(own).full(est.delta))
    return ContactProblem(problem.robot, points, problem.q, problem.station, (),
                          blocks=problem.chain.blocks,
                          pose_data=problem.chain.pose_data)  # fmt: skip


def contact_errors(ref: ContactProblem, data: ContactDataset, full: FloatArray) -> FloatArray:
    """Per-row errors (mm) of ``data`` under ``ref``'s full vector ``full``: a touch's signed
    distance from its plane, a seated ball's distance from its socket.

    Raises
    ------
    DataError
        A label of ``data`` that no identifying part has (its plane or socket is unknown).
    """
    labels = ref.model.labels
    missing = [lab for lab in dict.fromkeys(data.labels) if lab not in labels]
    if missing:
        kind = "plane" if data.columns.instrument == "plane" else "socket"
        raise DataError(f"{data.path}: {kind} {missing[0]!r} validates but no part identifies "
                        f"it, so where it lies is unknown")  # fmt: skip
    _, index = label_indices(data.labels, labels)
    held = ContactProblem(ref.robot, ref.model, data.q, index, ref.free, blocks=ref.chain.blocks)
    r = held.raw_residuals(full, False)[0]
    k = ref.model.n_outputs
    return r if k == 1 else np.linalg.norm(r.reshape(-1, k), axis=1)


def refit_errors(chain: Chain, x: FloatArray, data: ContactDataset) -> FloatArray:
    """Per-row errors (mm) of a contact part that only validates, a placement of its own: its
    planes or sockets re-identified by least squares with the robot held at the chain's part
    ``x`` of a full vector (the plane through each label's ball centres, each socket's mean or,
    with the part's known distances, their best fit). Re-identifying absorbs 3 unknowns per
    plane or socket, so the errors are those of the robot's shape alone, not of a placement
    known beforehand (the MUKCa tool's "mean distance to the socket mean").
    """
    robot, blocks = chain.split(x)
    sigma = data.columns.sigma  # the residuals do not depend on it
    stated = instruments.default_sigma(data.columns.instrument) if sigma is None else sigma
    problem, _ = contact_problem(robot, data, (), stated, blocks)
    r = problem.raw_residuals(problem.full(), False)[0]
    k = problem.model.n_outputs
    return r if k == 1 else np.linalg.norm(r.reshape(-1, k), axis=1)


def held_length(parts: Sequence[ProblemBase], names: Sequence[str]) -> tuple[str, str] | None:
    """The link length held at its drawing (and why) when every identifying part is a contact
    one and none fixes the robot's size (:func:`robcal.problems.contact.scale_held`); None
    when another instrument or a known distance does."""
    contact = [p for p in parts if isinstance(p, ContactProblem)]
    if len(contact) < len(parts) or any(scale_fixed(p) for p in contact):
        return None
    return scale_held(contact[0], names)
