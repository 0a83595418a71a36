"""How a campaign's fit explains and validates each part, and all of them pooled.

Part by part: the residual RMS (mm) against the part's stated sigma, the residual's structure
(smoothed trends against each joint, the reading and the file's row order) and its lag-1
correlation in row order. Pooled (the top-level ``adequacy`` and ``residual_structure`` of
``result.json``): every identifying reading at once, each over its part's sigma, so parts of
different instruments weigh as the fit weighs them; a one-part campaign's pooled figures are its
part's (what ``calibrate --data`` states). Each validating part's errors and verdict
(:class:`PartValidation`), the campaign's verdict over them, and the warnings a user should read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal import adequacy as adq
from robcal.assessment import Implausible
from robcal.identifiability import IdentifiabilityReport
from robcal.kinematics import forward, tool_points
from robcal.metrics import ErrorStats
from robcal.pipeline.options import ADEQUACY_LIMIT
from robcal.pipeline.part_errors import pose_errors
from robcal.pipeline.validate import Validation, Verdict
from robcal.problems import PairProblem, PoseProblem, Problem
from robcal.problems.base import ProblemBase
from robcal.problems.contact import ContactProblem

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class PartFit:
    """How one identifying part's readings fit: residual RMS (mm) against its sigma, the
    residual's structure (smoothed trends against the joints, the reading and the row order),
    its lag-1 correlation in row order, and its per-row errors (mm: a distance's own, a
    position's length) under the start model (``before``) and the estimate (``after``); for a
    contact instrument, ``contact``: the identified planes or sockets, the calibrated tool
    points of its rows (n, 3, mm), each row's label index and its flange z axis (n, 3) (the
    report's 3D view)."""

    name: str
    instrument: str
    n_rows: int
    adequacy: adq.Adequacy
    structure: list[adq.Structure] = field(default_factory=list)
    serial: float = 0.0
    before: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    after: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    readings: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    variables: dict[str, tuple[FloatArray, str]] = field(default_factory=dict, repr=False)
    contact: tuple[Any, FloatArray, NDArray[np.intp], FloatArray] | None = field(
        default=None, repr=False
    )


def _row_variables(problem: ProblemBase, rows: IntArray) -> dict[str, tuple[FloatArray, str]]:
    """What a part problem's per-row residual is plotted against: each joint (of a pair's first
    pose), the reading (mm; a position's or a 6D pose's distance from the tracker) and the
    file's row order (``rows``)."""
    q = np.asarray(getattr(problem, "q"))  # noqa: B009
    reading: FloatArray | None
    if isinstance(problem, PairProblem):
        q, reading = q[problem.pairs[:, 0]], np.asarray(problem.measured)
    elif isinstance(problem, PoseProblem):
        reading = np.linalg.norm(problem.positions, axis=1)
    elif isinstance(problem, ContactProblem):  # a contact reads nothing
        reading = None
    else:
        assert isinstance(problem, Problem)
        k = problem.model.n_outputs
        reading = np.linalg.norm(np.asarray(problem.measured).reshape(-1, k), axis=1)
    out = {f"joint {j + 1}": (np.degrees(q[:, j]), "deg") for j in range(q.shape[1])}
    if reading is not None:
        out["reading"] = (reading, "mm")
    out["row order"] = (rows.astype(np.float64), "row")
    return out


def _readings(problem: ProblemBase, raw: FloatArray) -> tuple[FloatArray, int]:
    """The residuals the adequacy judges (a 6D pose's positions only) and readings per row."""
    if isinstance(problem, PoseProblem):
        return raw.reshape(-1, 6)[:, :3].reshape(-1), 3
    if isinstance(problem, Problem | ContactProblem):
        return raw, int(problem.model.n_outputs)
    return raw, 1


def _contact_view(problem: ProblemBase, full: FloatArray) -> tuple[Any, ...] | None:
    """A contact problem's identified planes or sockets, its rows' calibrated tool points, label
    indices and flange z axes under ``full`` (None for other instruments)."""
    if not isinstance(problem, ContactProblem):
        return None
    robot_hat, model_hat = problem.split(full)
    return (model_hat, tool_points(robot_hat, problem.q), problem.station,
            forward(robot_hat, problem.q)[:, :3, 2])  # fmt: skip


def group_fits(
    problem: ProblemBase,
    start: FloatArray,
    full: FloatArray,
    parts: Sequence[tuple[str, str, IntArray]],
) -> list[PartFit]:
    """One :class:`PartFit` per identifying part of one instrument's ``problem`` (its rows are
    the parts' identify rows, part after part), under its full vectors ``start`` and ``full``.

    ``parts``: each part's name, instrument and identify rows (file row numbers)."""
    raw = problem.raw_residuals(full, False)[0]
    before = pose_errors(problem, problem.raw_residuals(start, False)[0])
    after = pose_errors(problem, raw)
    readings, width = _readings(problem, raw)
    rows = np.concatenate([r for _, _, r in parts])
    variables = _row_variables(problem, rows)
    sigma = float(problem.reading_sigma[0])
    seen = _contact_view(problem, full)
    out, a = [], 0
    for name, instrument, mine in parts:
        b = a + mine.size
        contact = None if seen is None else (seen[0], *(v[a:b] for v in seen[1:]))
        per_row = after[a:b]
        r = readings[a * width : b * width]
        var = {k: (v[a:b], unit) for k, (v, unit) in variables.items()}
        order = np.argsort(mine, kind="stable")
        out.append(PartFit(name, instrument, int(r.size), adq.adequacy(r, sigma, ADEQUACY_LIMIT),
                           adq.residual_structure(per_row, var),
                           adq.serial_correlation(per_row[order]), before[a:b], per_row, r / sigma,
                           var, contact))  # fmt: skip
        a = b
    return out


@dataclass(frozen=True)
class Pooled:
    """Every identifying part at once: the adequacy (``residual_rms`` mm over every reading,
    ``sigma`` the RMS of their stated sigmas, ``ratio`` the RMS of each reading over its own
    sigma), the residual structure (each row's error over its part's sigma; row order part
    after part) and the lag-1 correlation, the per-row errors (mm) before and after."""

    adequacy: adq.Adequacy
    structure: list[adq.Structure]
    serial: float
    before: FloatArray
    after: FloatArray


def pooled(fits: Sequence[PartFit]) -> Pooled:
    """:class:`Pooled` of ``fits`` (a single part's own figures when there is one)."""
    before = np.concatenate([f.before for f in fits])
    after = np.concatenate([f.after for f in fits])
    if len(fits) == 1:
        f = fits[0]
        return Pooled(f.adequacy, f.structure, f.serial, before, after)
    whitened = np.concatenate([f.readings for f in fits])
    mm = np.concatenate([f.readings * f.adequacy.sigma for f in fits])
    sigmas = np.concatenate([np.full(f.readings.size, f.adequacy.sigma) for f in fits])
    rms = float(np.sqrt(np.mean(mm**2)))
    ratio = float(np.sqrt(np.mean(whitened**2)))
    adequacy = adq.Adequacy(rms, float(np.sqrt(np.mean(sigmas**2))), ratio,
                            bool(ratio <= ADEQUACY_LIMIT), float(ADEQUACY_LIMIT))  # fmt: skip
    per_row = np.concatenate([f.after / f.adequacy.sigma for f in fits])
    names = [k for k in fits[0].variables if all(k in f.variables for f in fits)]
    variables: dict[str, Any] = {}
    for k in names:
        if k == "row order":
            continue
        variables[k] = (np.concatenate([f.variables[k][0] for f in fits]), fits[0].variables[k][1])
    order, offset = [], 0.0
    for f in fits:
        rows = f.variables["row order"][0]
        order.append(rows + offset)
        offset += float(rows.max()) if rows.size else 0.0
    variables["row order"] = (np.concatenate(order), "row")
    serial = adq.serial_correlation(per_row[np.argsort(variables["row order"][0], kind="stable")])
    return Pooled(adequacy, adq.residual_structure(per_row, variables), serial, before, after)


@dataclass(frozen=True)
class PartValidation:
    """The errors of one part's validation rows (mm: distances, position-error lengths or bar
    lengths), with the verdict of :func:`robcal.calibration.verdict` for that part.

    ``orientation``: for a 6D part, the orientation errors (deg) of the same three models."""

    name: str
    instrument: str
    kind: str
    validation: Validation
    verdict: Verdict
    orientation: tuple[ErrorStats, ErrorStats, ErrorStats] | None = None


def campaign_verdict(validations: list[PartValidation]) -> Verdict:
    """Helps when every part that validates helps (each by the sign test against its better
    baseline); ``p`` the largest, ``better`` the share of every validation row."""
    failed = [v for v in validations if not v.verdict.helps]
    n = sum(v.validation.after.size for v in validations)
    better = sum(v.verdict.better * v.validation.after.size for v in validations) / max(n, 1)
    p = max(v.verdict.p for v in validations)
    if failed:
        reason = "; ".join(f"part {v.name!r}: {v.verdict.reason}" for v in failed)
        return Verdict(False, reason, p, better)
    return Verdict(True, None, p, better)


def campaign_warnings(
    notes: list[str],
    correlations: list[tuple[str, str, float]],
    report: IdentifiabilityReport,
    bad: list[Implausible],
    sentence: str | None,
    fits: list[PartFit],
    validations: list[PartValidation],
) -> list[str]:
    """The sentences a user should read: notes, correlations, weak directions, implausible
    changes, what the data determine, unexplained readings, parts where the tool point alone
    did as well."""
    warnings = list(notes)
    if correlations:
        warnings.append(f"{len(correlations)} parameter pair(s) correlated beyond |rho| > 0.95: "
                        "their individual values are poorly determined")  # fmt: skip
    if report.weak:
        warnings.append(f"{len(report.weak)} direction(s) barely identifiable (see singular "
                        "values)")  # fmt: skip
    warnings += [f"implausible: {x.sentence}" for x in bad]
    if sentence:
        warnings.append(sentence)
    for f in fits:
        a = f.adequacy
        if not a.explained:
            warnings.append(f"the geometric model does not explain the {f.instrument} readings "
                            f"of {f.name}: residual RMS {a.residual_rms:.4g} mm is "
                            f"{a.ratio:.0f}x their stated accuracy ({a.sigma:g} mm)")  # fmt: skip
    for pv in validations:
        if pv.validation.stats_after.rms >= pv.validation.stats_tool.rms:
            warnings.append(f"part {pv.name!r}: calibration did not beat fitting the tool point "
                            f"alone ({pv.validation.stats_after.rms:.4g} mm against "
                            f"{pv.validation.stats_tool.rms:.4g} mm)")  # fmt: skip
    return warnings
