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
from robcal.problem import Problem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

DEFAULT_RTOL = 1e-9
WEAK_RTOL = 1e-6
ZERO_RTOL = 1e-10
ORDER = ("anchor", "sensor", "inst.", "alpha[", "beta[", "theta[", "a[", "d[", "base.", "tool.")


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
    J: FloatArray, units: Sequence[str] | None = None, length: float = 1000.0
) -> tuple[FloatArray, FloatArray]:
    """Column-scaled copy of ``J`` and the column norms.

    A column whose effect is at round-off level is set to exactly zero, so that it counts as "no
    effect" instead of being blown up to unit norm. The test is unit-aware: a length column
    (mm per mm) is negligible below ``ZERO_RTOL * sqrt(m)``; an angle or dimensionless column
    (mm per rad) is first divided by ``length``, a characteristic distance of the problem (mm).
    """
    norms = np.linalg.norm(J, axis=0)
    if units is None:
        per_length = norms
    else:
        factor = np.array([length if u in ("rad", "1") else 1.0 for u in units])
        per_length = norms / factor
    zero = per_length <= ZERO_RTOL * np.sqrt(J.shape[0])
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


def preference_order(names: Sequence[str]) -> list[int]:
    """Indices of ``names`` in robcal's preference order for keeping parameters.

    Instrument parameters come first (an anchor or a tracker pose is always needed, and it absorbs
    whatever moves the whole robot), then rotations before lengths: ``alpha``, ``beta``,
    ``theta``, ``a``, ``d``, then base and tool; within a kind, joint order. On the seed's
    ER20-C10 this order reproduces the seed's hand-derived subset, eq. 28.
    """

    def key(i: int) -> tuple[int, int]:
        name = names[i]
        rank = next((k for k, p in enumerate(ORDER) if name.startswith(p)), len(ORDER))
        return rank, i

    return sorted(range(len(names)), key=key)


def _ordered_subset(Js: FloatArray, names: Sequence[str], tol: float) -> list[int]:
    """Greedy basis: walk the columns in preference order, keep each one not in the kept span.

    A unit column is dependent when its distance to the span of the kept ones is at most ``tol``
    (the absolute singular-value tolerance of the numerical rank).
    """
    kept: list[int] = []
    basis = np.zeros((Js.shape[0], 0))
    for j in preference_order(names):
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


def _joint_of(name: str) -> int | None:
    """The joint a parameter belongs to (1-based), in MDH indexing: alpha/a[i-1] -> joint i."""
    if not name.endswith("]") or "[" not in name:
        return None
    kind, idx = name[:-1].split("[", 1)
    if not idx.isdigit():
        return None
    i = int(idx)
    return i + 1 if kind in ("alpha", "a") else i


def _parallel(robot: Robot, i: int, k: int) -> bool:
    """True if joint axes i and k (1-based, i < k) are nominally parallel."""
    turn = np.sum(robot.alpha[i:k])
    return bool(abs(np.sin(turn)) < 1e-9) and all(
        abs(np.sin(robot.alpha[m])) < 1e-9 for m in range(i, k)
    )


def _reason(name: str, partners: tuple[tuple[str, float], ...], robot: Robot) -> str:
    pnames = [p for p, _ in partners]
    if not partners:
        if name == f"theta[{robot.n_joints}]" and np.allclose(robot.tool[:2], 0.0):
            return (
                f"{name} moves nothing that is measured: the tool point lies on axis "
                f"{robot.n_joints}, so turning about it leaves the point where it is"
            )
        return f"{name} has no effect on any measurement at these poses"
    instrument = ("anchor", "base.", "inst.")
    frame_free = all(p.startswith(instrument) or _joint_of(p) == 1 for p in pnames)
    if frame_free and (_joint_of(name) == 1 or name.startswith(instrument)):
        return (
            f"{name} cannot be separated from {', '.join(pnames)}: it moves the whole robot "
            "relative to the instrument, and distances do not see where the base frame is"
        )
    if name.startswith("d[") and len(pnames) == 1 and pnames[0].startswith("d["):
        i, k = sorted((_joint_of(name) or 0, _joint_of(pnames[0]) or 0))
        if _parallel(robot, i, k):
            return (
                f"{name} cannot be separated from {pnames[0]}: axes {i} and {k} are parallel, "
                "so a shift along one is the same as a shift along the other"
            )
    n = robot.n_joints
    if {name, *pnames} == {"tool.z", f"d[{n}]"}:
        return (
            f"{name} cannot be separated from {pnames[0]}: both move the tool point along axis {n}"
        )
    on_last_axis = bool(np.allclose(robot.tool[:2], 0.0))
    wrist = {(f"a[{n - 1}]", f"theta[{n - 1}]"): "moving axis {n} along x{k} looks the same as "
             "turning joint {k} a little",
             (f"d[{n - 1}]", f"alpha[{n - 1}]"): "moving axis {n} along axis {k} looks the same as "
             "tilting axis {n} a little"}  # fmt: skip
    if on_last_axis and len(pnames) == 1 and (name, pnames[0]) in wrist:
        how = wrist[(name, pnames[0])].format(n=n, k=n - 1)
        return (
            f"{name} cannot be separated from {pnames[0]}: the tool point lies on axis {n}, "
            f"so {how}"
        )
    listed = ", ".join(f"{c:+.3g}·{p}" for p, c in partners)
    return (
        f"{name} cannot be separated from {', '.join(pnames)}: at these poses its effect equals "
        f"{listed} (scaled units)"
    )


def analyze(
    problem: Problem,
    candidates: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
    subset: Sequence[str] | None = None,
    method: str = "ordered",
) -> IdentifiabilityReport:
    """Identifiability of ``candidates`` from ``problem``'s poses, at its reference parameters.

    Parameters
    ----------
    problem : Problem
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

    Returns
    -------
    IdentifiabilityReport
    """
    names = list(problem.free if candidates is None else candidates)
    sub = problem.with_free(names)
    Js, _ = scaled(sub.jacobian(np.zeros(len(names))), sub.free_units, sub.characteristic_length)
    s = np.asarray(np.linalg.svd(Js, compute_uv=False), dtype=np.float64)
    rank = numerical_rank(s, rtol)
    if subset is None and method == "ordered":
        kept = _ordered_subset(Js, names, rtol * s[0])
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
            names[j], p := _partners(Js, kept, j, names), _reason(names[j], p, problem.robot)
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
