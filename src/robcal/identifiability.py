"""Which parameters the data can determine: SVD rank, a chosen subset, and why the rest are out.

Everything works on the *column-scaled* Jacobian: each column is divided by its Euclidean norm, so
the answers do not depend on units (rad against mm) and a singular value of the scaled matrix
measures how independent the parameters' effects are. The numerical rank counts singular values
above ``rtol * sigma_max``. Parameters whose effect is exactly a combination of others (joint 1
against the anchor, a ``d`` along parallel axes) give singular values at round-off level,
``~1e-15 sigma_max``; physically identifiable ones with tens of well-spread poses sit far above
``1e-6 sigma_max``. The default ``rtol = 1e-9`` sits in that gap with six orders of margin each way;
values between ``1e-9`` and ``1e-6`` are reported as weakly identifiable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from robcal.errors import IdentifiabilityError
from robcal.measurements.fixed_point import INSTRUMENT as POINTS
from robcal.measurements.plane import INSTRUMENT as PLANES
from robcal.parameters import Parameter
from robcal.problems.protocols import CalibrationProblem
from robcal.robot import Robot
from robcal.sizes import jacobian_bytes, require

FloatArray = NDArray[np.float64]

DEFAULT_RTOL = 1e-9
WEAK_RTOL = 1e-6
ZERO_RTOL = 1e-10
#: Blocks whose parameters move the whole robot relative to the instrument, like joint 1's.
FRAME_BLOCKS = ("anchor", "base", "instrument", "plane", "point")


@dataclass(frozen=True)
class Elimination:
    """A parameter left out of the identified subset, and why.

    Attributes
    ----------
    name : str
    partners : tuple of (str, float)
        Retained parameters whose combination reproduces this one's effect, with the scaled
        coefficients, largest first. Empty when the parameter has no effect at all.
    reason : str
        A sentence for a user.
    """

    name: str
    partners: tuple[tuple[str, float], ...]
    reason: str


@dataclass(frozen=True)
class IdentifiabilityReport:
    """The result of :func:`analyze`.

    Attributes
    ----------
    candidates : tuple of str
        The parameters analysed, in order.
    singular_values : array of shape (n_candidates,)
        Singular values of the column-scaled Jacobian, largest first.
    rank : int
        Numerical rank at tolerance ``rtol``.
    rtol : float
        Relative tolerance on ``singular_values / singular_values[0]``.
    chosen : tuple of str
        The identifiable subset (``rank`` names, in candidate order).
    eliminated : tuple of Elimination
        The rest, each with its partners and a reason.
    condition_number : float
        Condition number of the chosen subset's column-scaled Jacobian.
    weak : tuple of int
        Indices of singular values between ``rtol`` and ``1e-6`` relative: nearly unidentifiable.
    """

    candidates: tuple[str, ...]
    singular_values: FloatArray
    rank: int
    rtol: float
    chosen: tuple[str, ...]
    eliminated: tuple[Elimination, ...]
    condition_number: float
    weak: tuple[int, ...]


def scaled(
    J: FloatArray,
    units: Sequence[str] | None = None,
    length: float = 1000.0,
    rows: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Column-scaled copy of ``J`` and the column norms.

    A column whose effect is at round-off level is set to exactly zero, so that it counts as "no
    effect" instead of being blown up to unit norm. The test is unit-aware: a length column
    (mm per mm) is negligible below ``ZERO_RTOL * sqrt(m)``; an angle or dimensionless column
    (mm per rad) is first divided by ``length``, a characteristic distance of the problem (mm).
    ``m`` is ``rows`` when ``J`` stands for a taller matrix with the same column geometry (the
    triangular factor of a streamed problem), else ``J``'s own row count.
    """
    norms = np.linalg.norm(J, axis=0)
    if units is None:
        per_length = norms
    else:
        factor = np.array([1.0 if u == "mm" else length for u in units])
        per_length = norms / factor
    zero = per_length <= ZERO_RTOL * np.sqrt(J.shape[0] if rows is None else rows)
    out = np.where(zero, 0.0, J / np.where(zero, 1.0, norms))
    return out, np.where(zero, 0.0, norms)


def numerical_rank(singular_values: FloatArray, rtol: float = DEFAULT_RTOL) -> int:
    """Number of singular values above ``rtol`` times the largest."""
    if singular_values.size == 0 or singular_values[0] == 0.0:
        return 0
    return int(np.sum(singular_values > rtol * singular_values[0]))


def _pivoted_subset(Js: FloatArray, rank: int) -> list[int]:
    """Columns chosen by QR with column pivoting (deterministic for a given matrix)."""
    _, _, piv = scipy.linalg.qr(Js, mode="economic", pivoting=True)
    return sorted(int(i) for i in piv[:rank])


def preference_order(records: Sequence[Parameter]) -> list[int]:
    """Indices of ``records`` in robcal's preference order for keeping parameters.

    Instrument parameters come first (an anchor or a tracker pose is always needed, and it absorbs
    whatever moves the whole robot), then rotations before lengths: ``alpha``, ``beta``,
    ``theta``, ``a``, ``d``, then base and tool; within a block, problem order (each record's
    :attr:`~robcal.parameters.Parameter.preference`). On the ER20-C10 of the distance-based
    calibration paper this order reproduces the paper's hand-derived subset, its eq. 28.
    """
    return sorted(range(len(records)), key=lambda i: (records[i].preference, i))


def _ordered_subset(Js: FloatArray, records: Sequence[Parameter], tol: float) -> list[int]:
    """Greedy basis: walk the columns in preference order, keep each one not in the kept span.

    A unit column is dependent when its distance to the span of the kept ones is at most ``tol``
    (the absolute singular-value tolerance of the numerical rank).
    """
    kept: list[int] = []
    basis = np.zeros((Js.shape[0], 0))
    for j in preference_order(records):
        col = Js[:, j]
        if not np.any(col):
            continue
        resid = col - basis @ (basis.T @ col)
        resid = resid - basis @ (basis.T @ resid)  # second pass keeps the basis orthonormal
        norm = float(np.linalg.norm(resid))
        if norm > tol:
            kept.append(j)
            basis = np.hstack([basis, (resid / norm)[:, None]])
    return sorted(kept)


def _partners(
    Js: FloatArray, kept: Sequence[int], j: int, names: Sequence[str]
) -> tuple[tuple[str, float], ...]:
    if np.linalg.norm(Js[:, j]) == 0.0:
        return ()
    coef = np.linalg.lstsq(Js[:, list(kept)], Js[:, j], rcond=None)[0]
    order = np.argsort(-np.abs(coef))
    return tuple((names[kept[i]], float(coef[i])) for i in order if abs(coef[i]) > 1e-3)


def _parallel(robot: Robot, i: int, k: int) -> bool:
    """True if joint axes i and k (1-based, i < k) are nominally parallel."""
    turn = np.sum(robot.alpha[i:k])
    return bool(abs(np.sin(turn)) < 1e-9) and all(
        abs(np.sin(robot.alpha[m])) < 1e-9 for m in range(i, k)
    )


def _explain_unseen(rec: Parameter, problem: CalibrationProblem) -> str:
    """Why a parameter with no effect at all is out."""
    robot = problem.robot
    if rec.name == f"theta[{robot.n_joints}]" and np.allclose(robot.tool[:2], 0.0):
        return (
            f"{rec.name} moves nothing that is measured: the tool point lies on axis "
            f"{robot.n_joints}, so turning about it leaves the point where it is"
        )
    if (
        rec.block == "compliance"
        and not robot.masses
        and (robot.payload is None or robot.payload.mass == 0)
    ):
        return (
            f"{rec.name} has no effect: the robot states no link masses and no payload, so "
            "nothing loads its joints (give the payload, --payload, or link masses in the "
            "robot file)"
        )
    if rec.block == "compliance":
        return (
            f"{rec.name} has no effect at these poses: gravity exerts no torque about joint "
            f"{rec.joint} (a vertical axis, or a load on the axis), so the joint cannot bend"
        )
    if (rec.joint == 1 and rec.block in ("alpha", "a", "theta", "d")) or rec.block == "base":
        return (
            f"{rec.name} has no effect on any {problem.instrument} reading: it moves the whole "
            f"robot, and {problem.frame_note}"
        )
    return f"{rec.name} has no effect on any measurement at these poses"


def _explain_pair(rec: Parameter, partner: Parameter, robot: Robot) -> str | None:
    """The geometric reasons a parameter duplicates a single partner, if one applies."""
    name, other = rec.name, partner.name
    if rec.block == "d" and partner.block == "d":
        i, k = sorted((rec.joint or 0, partner.joint or 0))
        if _parallel(robot, i, k):
            return (
                f"{name} cannot be separated from {other}: axes {i} and {k} are parallel, "
                "so a shift along one is the same as a shift along the other"
            )
    n = robot.n_joints
    if {name, other} == {"tool.z", f"d[{n}]"}:
        return f"{name} cannot be separated from {other}: both move the tool point along axis {n}"
    wrist = {(f"a[{n - 1}]", f"theta[{n - 1}]"): "moving axis {n} along x{k} looks the same as "
             "turning joint {k} a little",
             (f"d[{n - 1}]", f"alpha[{n - 1}]"): "moving axis {n} along axis {k} looks the same as "
             "tilting axis {n} a little"}  # fmt: skip
    if np.allclose(robot.tool[:2], 0.0) and (name, other) in wrist:
        how = wrist[(name, other)].format(n=n, k=n - 1)
        return f"{name} cannot be separated from {other}: the tool point lies on axis {n}, so {how}"
    return None


def _moves_frame(rec: Parameter) -> bool:
    mdh = ("alpha", "a", "theta", "d")
    return rec.block in FRAME_BLOCKS or (rec.joint == 1 and rec.block in mdh)


def _reason(
    rec: Parameter, partners: tuple[tuple[str, float], ...], problem: CalibrationProblem
) -> str:
    """A sentence for a user on why ``rec`` is out, naming the instrument actually used."""
    if not partners:
        return _explain_unseen(rec, problem)
    pnames = [p for p, _ in partners]
    precs = [problem.space.record(p) for p in pnames]
    if _moves_frame(rec) and all(_moves_frame(p) for p in precs):
        return (
            f"{rec.name} cannot be separated from {', '.join(pnames)}: it moves the whole robot "
            f"relative to the {problem.instrument}, and {problem.frame_note}"
        )
    if len(precs) == 1:
        sentence = _explain_pair(rec, precs[0], problem.robot)
        if sentence is not None:
            return sentence
    term = rec.name.rsplit(".", 1)[-1]
    if rec.block == "sensor" and term == "radius":
        return (
            f"{rec.name} cannot be separated from {', '.join(pnames)}: the cable leaves the "
            "pulley at nearly the same angle from its swivel axis at every pose, so the cable "
            "wrapped on the pulley lengthens every reading alike, as moving the anchor or the "
            "sensor's zero does; add poses that pull the cable at other angles from the axis"
        )
    if rec.block == "sensor" and term == "quad":
        return (
            f"{rec.name} cannot be separated from {', '.join(pnames)}: the cable has nearly the "
            "same length at every pose, so a reading curved in the length shifts every reading "
            "alike; measure nearer to and farther from the station"
        )
    if rec.block == "compliance":
        return (
            f"{rec.name} cannot be separated from {', '.join(pnames)}: over these poses the "
            f"gravity torque on joint {rec.joint} changes too little (or in step with the "
            "geometry), so its deflection looks like a change of the geometry; measure with a "
            "second payload, or over a wider range of the joints that carry the load"
        )
    contact = _explain_contact(rec, pnames, problem)
    if contact is not None:
        return contact
    listed = ", ".join(f"{c:+.3g}·{p}" for p, c in partners)
    return (
        f"{rec.name} cannot be separated from {', '.join(pnames)}: at these poses its effect "
        f"equals {listed} (scaled units)"
    )


def _explain_contact(
    rec: Parameter, pnames: Sequence[str], problem: CalibrationProblem
) -> str | None:
    """Why a parameter of a contact calibration (planes, fixed points) is out, if a contact
    reason applies."""
    joined = ", ".join(pnames)
    n = problem.robot.n_joints
    if rec.name == f"theta[{n}]" and set(pnames) <= {"tool.x", "tool.y"}:
        return (
            f"{rec.name} cannot be separated from {joined}: turning joint {n}'s zero swings "
            f"the tool point about axis {n}, which is the same as moving it across the flange; "
            "only an instrument that sees the tool's orientation tells them apart"
        )
    if rec.block == "tip":
        return (
            f"{rec.name} cannot be separated from {joined}: a larger ball moves every touch "
            "away from its plane alike, as moving each plane does; state the radius (measure "
            "the ball) instead of identifying it"
        )
    if PLANES in problem.instrument:
        return (
            f"{rec.name} cannot be separated from {joined}: a plane does not see motion within "
            "it, and at these touches this parameter moves the probe along the planes as "
            "those do; touch planes of more orientations, over more of each face"
        )
    if POINTS in problem.instrument:
        return (
            f"{rec.name} cannot be separated from {joined}: a socket sees the robot only "
            "through how the tool turns about it, and these poses turn it too little about "
            "some axis; pivot the ball further, about every axis"
        )
    return None


def _scaled_columns(sub: CalibrationProblem, factor: tuple[FloatArray, int] | None) -> FloatArray:
    """The column-scaled Jacobian of ``sub``'s free set at its reference, or of the matrix
    ``factor`` gives in its place (see :func:`analyze`)."""
    n = sub.n_free
    if factor is None:
        require(sub.n_measurements, jacobian_bytes(1, n), "", "readings",
                fix="analyse fewer poses")  # fmt: skip
        J, rows = sub.jacobian(np.zeros(n)), None
    else:
        J, rows = factor
        if J.shape != (n, n):
            raise IdentifiabilityError(f"a factor of shape {J.shape} for {n} candidates")
    return scaled(J, sub.free_units, sub.characteristic_length, rows)[0]


def analyze(
    problem: CalibrationProblem,
    candidates: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
    subset: Sequence[str] | None = None,
    method: str = "ordered",
    factor: tuple[FloatArray, int] | None = None,
) -> IdentifiabilityReport:
    """Identifiability of ``candidates`` from ``problem``'s poses, at its reference parameters.

    Parameters
    ----------
    problem : CalibrationProblem
        The poses and the measurement model; its reference values are the linearization point.
    candidates : sequence of str, optional
        Parameters to analyse; default ``problem.free``.
    rtol : float
        Relative singular-value tolerance for the numerical rank.
    subset : sequence of str, optional
        A user's own subset. It is checked for full rank (:class:`IdentifiabilityError` if not) and
        returned as ``chosen``.
    method : {"ordered", "qr"}
        How the subset is chosen when none is given: ``"ordered"`` keeps the first independent
        parameters in :func:`preference_order`; ``"qr"`` takes QR with column pivoting. Both are
        deterministic for a given input.
    factor : (array of shape (n_candidates, n_candidates), int), optional
        Instead of the Jacobian at the reference, a matrix with its column geometry and the
        number of readings it stands for: the triangular factor of a streamed problem
        (:class:`robcal.problems.streamed.Reduced`, columns in ``candidates`` order). Every
        answer depends on the Jacobian only through its columns' lengths, angles and spans,
        which the factor keeps, so the report is the same.

    Returns
    -------
    IdentifiabilityReport
    """
    names = list(problem.free if candidates is None else candidates)
    sub = problem.with_free(names)
    Js = _scaled_columns(sub, factor)
    s = np.asarray(np.linalg.svd(Js, compute_uv=False), dtype=np.float64)
    rank = numerical_rank(s, rtol)
    if subset is None and method == "ordered":
        kept = _ordered_subset(Js, sub.space.free_records, rtol * s[0])
        if len(kept) != rank:  # the greedy walk disagrees with the SVD: trust the pivoted QR
            kept = _pivoted_subset(Js, rank)
    elif subset is None and method == "qr":
        kept = _pivoted_subset(Js, rank)
    elif subset is None:
        raise IdentifiabilityError(f"unknown subset method {method!r}; use 'ordered' or 'qr'")
    else:
        missing = [n for n in subset if n not in names]
        if missing:
            raise IdentifiabilityError(f"subset names {missing} are not among the candidates")
        kept = sorted(names.index(n) for n in subset)
        s_sub = np.asarray(np.linalg.svd(Js[:, kept], compute_uv=False), dtype=np.float64)
        r_sub = numerical_rank(s_sub, rtol)
        if r_sub < len(kept):
            dependent = _dependent_members(Js[:, kept], [names[i] for i in kept], rtol)
            raise IdentifiabilityError(
                f"the subset of {len(kept)} parameters has rank {r_sub}: {'; '.join(dependent)}"
            )
    chosen = tuple(names[i] for i in kept)
    eliminated = tuple(
        Elimination(
            names[j],
            p := _partners(Js, kept, j, names),
            _reason(sub.space.record(names[j]), p, sub),
        )
        for j in range(len(names))
        if j not in kept
    )
    s_kept = np.asarray(np.linalg.svd(Js[:, kept], compute_uv=False), dtype=np.float64)
    cond = float(s_kept[0] / s_kept[-1]) if s_kept.size and s_kept[-1] > 0 else float("inf")
    weak = tuple(int(i) for i in np.flatnonzero((s > rtol * s[0]) & (s < WEAK_RTOL * s[0])))
    return IdentifiabilityReport(tuple(names), s, rank, rtol, chosen, eliminated, cond, weak)


def _dependent_members(Js: FloatArray, names: Sequence[str], rtol: float) -> list[str]:
    """Sentences naming the parameters in each null-space direction of ``Js``."""
    _, s, Vt = np.linalg.svd(Js, full_matrices=False)
    out = []
    for k in np.flatnonzero(s <= rtol * s[0]):
        v = Vt[k]
        big = np.argsort(-np.abs(v))
        members = [names[i] for i in big if abs(v[i]) > 0.05 * np.abs(v).max()]
        out.append(f"{', '.join(members)} cannot be separated from each other")
    return out
