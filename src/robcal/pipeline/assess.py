"""What the result can be trusted for: determination, plausibility, joint usage, adequacy,
residual structure, predicted accuracy, and the warnings a user should read."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from robcal import adequacy as adq
from robcal.assessment import (
    Determination,
    Implausible,
    JointUse,
    determination,
    implausible,
    joint_usage,
    summary_sentence,
)
from robcal.checks import (
    MIN_MOVE_MM,
    Suspect,
    steps,
)
from robcal.effective import EffectiveCount, of_problem
from robcal.estimators import Estimate
from robcal.identifiability import IdentifiabilityReport
from robcal.io.dataset import Dataset
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.pipeline.build import (
    per_pose,
)
from robcal.pipeline.curve import (
    PriorSummary,
)
from robcal.pipeline.options import (
    ADEQUACY_LIMIT,
    CORRELATION_LIMIT,
    CURVE_MUCH_BETTER,
    OUTSIDE_SAMPLES,
    CalibrationOptions,
)
from robcal.pipeline.validate import (
    Validation,
)
from robcal.problems import Problem
from robcal.problems.base import ProblemBase
from robcal.robot import Robot
from robcal.splits import SplitSpec

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


@dataclass(frozen=True)
class ParameterRow:
    """One identified parameter: nominal value, identified error, its standard deviation, its
    tolerance (None when free) and how well the data determine it."""

    name: str
    unit: str
    nominal: float
    error: float
    std: float
    tolerance: float | None = None
    status: str = ""


def parameter_rows(
    problem: ProblemBase, estimate: Estimate, found: Sequence[Determination]
) -> list[ParameterRow]:
    """One row per free parameter of ``problem`` (any problem): nominal, error, std,
    tolerance and its ``found`` status (:func:`robcal.assessment.determination`)."""
    status = {d.name: d.status for d in found}
    return [
        ParameterRow(r.name, r.unit, float(x0), float(d), float(sd), r.tolerance, status[r.name])
        for r, x0, d, sd in zip(
            problem.space.free_records, problem.x_ref[problem.free_index], estimate.delta,
            estimate.std, strict=True,
        )
    ]  # fmt: skip


@dataclass(frozen=True)
class Trust:
    """What the result can be trusted for (see :mod:`robcal.assessment`)."""

    determination: list[Determination]
    implausible: list[Implausible]
    joints: list[JointUse]
    sentence: str | None
    adequacy: adq.Adequacy
    structure: list[adq.Structure]
    outside: adq.OutsideAccuracy
    serial: float = 0.0
    effective: EffectiveCount | None = None
    positions: adq.PositionGain | None = None


def assess_trust(
    problem: Problem, estimate: Estimate, data: Dataset, options: CalibrationOptions
) -> Trust:
    """Determination, plausibility, joint usage, adequacy, residual structure and predicted
    accuracy of the main fit (``data``: the poses it used)."""
    records = problem.space.free_records
    found = determination(records, estimate.std)
    usage = joint_usage(data.q, problem.robot)
    beyond = implausible(records, estimate.delta, estimate.std)
    sentence = summary_sentence(usage, found, prior=options.prior != "none",
                                moved=[x.name for x in beyond])  # fmt: skip
    residuals = per_pose(problem, estimate.residuals)
    reading = data.distance if data.positions is None else np.linalg.norm(data.positions, axis=1)
    variables = {
        f"joint {j + 1}": (np.degrees(data.q[:, j]), "deg") for j in range(data.q.shape[1])
    }
    variables["reading"] = (reading, "mm")
    variables["row order"] = (data.rows.astype(np.float64), "row")
    outside = adq.outside_accuracy(
        problem, estimate.delta, estimate.covariance, data.q, problem.robot.q_min,
        problem.robot.q_max, n=OUTSIDE_SAMPLES, seed=options.seed,
    )  # fmt: skip
    return Trust(
        determination=found,
        implausible=beyond,
        joints=usage,
        sentence=sentence,
        adequacy=adq.adequacy(estimate.residuals, float(problem.model.sigma), ADEQUACY_LIMIT),
        structure=adq.residual_structure(residuals, variables),
        outside=outside,
        serial=adq.serial_correlation(residuals[np.argsort(data.rows, kind="stable")]),
        effective=of_problem(problem, estimate.residuals),
        positions=adq.position_gain(
            problem,
            estimate.delta,
            estimate.covariance,
            problem.robot.q_min,
            problem.robot.q_max,
            n=OUTSIDE_SAMPLES,
            seed=options.seed,
        )
        if np.all(np.isfinite(estimate.covariance))
        else None,
    )


def data_warnings(
    dataset: Dataset,
    correlations: list[tuple[str, str, float]],
    report: IdentifiabilityReport,
    suspects: list[Suspect],
    options: CalibrationOptions,
) -> list[str]:
    """Sentences on what the user should know: unused columns, correlated pairs, weak
    directions and kept suspects."""
    warnings: list[str] = []
    used = {options.payload_column: "compliance", "time_s": "latency", "temperature_c": "thermal"}
    heads = {e.partition(":")[0] for e in options.extras}
    unused = [c for c in dataset.ignored if used.get(c) not in heads]
    if unused:
        warnings.append(f"columns not used: {', '.join(unused)}")
    drives = [e for e in options.extras
              if e.partition(":")[0] in ("harmonics", "backlash", "thermal")]  # fmt: skip
    if drives:
        warnings.append(f"--extras {','.join(drives)}: the identified values are in the report "
                        "and result.json, not in the calibrated robot file: compensation does "
                        "not use them yet")  # fmt: skip
    if correlations:
        warnings.append(
            f"{len(correlations)} parameter pair(s) correlated beyond |rho| > "
            f"{CORRELATION_LIMIT}: their individual values are poorly determined"
        )
    if report.weak:
        warnings.append(
            f"{len(report.weak)} direction(s) barely identifiable (see singular values)"
        )
    if suspects and not options.drop_outliers:
        warnings.append(f"{len(suspects)} suspected outlier(s) kept; rerun with --drop-outliers "
                        "to leave them out")  # fmt: skip
    return warnings


#: Extras whose parameters the paper's filter settings (P0 of 0.01 mm and 0.01 deg) do not fit.
_FILTER_SHY_EXTRAS = ("compliance", "pulley", "sensor-poly", "sensor-poly:2")


def filter_warning(options: CalibrationOptions) -> list[str]:
    """A sentence when a filter (EKF, RPF) identifies terms its paper settings do not fit."""
    shy = [e for e in options.extras if e in _FILTER_SHY_EXTRAS]
    if not shy or options.method in ("lm", "lm_robust", "ls"):
        return []
    return [f"--method {options.method} with --extras {','.join(shy)}: the filters start from "
            "the paper's P0 (0.01 mm, 0.01 deg), which holds a pulley radius of 10 mm or a "
            "compliance far from where it lies; use --method lm (the default)"]  # fmt: skip


def trust_warnings(
    trust: Trust,
    prior: PriorSummary,
    validation: Validation,
    data: Dataset,
    robot: Robot,
    spec: SplitSpec,
) -> list[str]:
    """Sentences on what the result cannot be trusted for: implausible changes, what the
    campaign cannot determine, a model that does not explain the data, a fit worse than the
    tool-fitted baseline, a split that lets neighbours validate each other, a prior the data
    fight."""
    out = [f"implausible: {x.sentence}" for x in trust.implausible]
    if trust.sentence:
        out.append(trust.sentence)
    a = trust.adequacy
    if not a.explained:
        follows = adq.dominant(trust.structure)
        where = (
            "; the residual follows "
            + ", ".join(f"{s.name} ({100 * s.trend_share:.0f}% of its variance)" for s in follows)
            if follows
            else "; the residual shows no trend with the joints, the reading or the row order"
        )
        if trust.serial > adq.SERIAL_LIMIT:
            where += (
                f"; it varies smoothly from row to row (lag-1 correlation {trust.serial:.2f}): "
                "a systematic error, not noise"
            )
        structured = bool(follows) or trust.serial > adq.SERIAL_LIMIT
        cause = (
            "Something the model lacks dominates (sensor nonlinearity, cable sag, compliance, "
            "temperature drift, backlash): see the residual-structure plots"
            if structured
            else "It looks like noise, so either the instrument is less accurate than stated "
            "or an error source varies from pose to pose without order: see the "
            "residual-structure plots"
        )
        out.append(
            f"the geometric model does not explain these data: the residual RMS "
            f"{a.residual_rms:.4g} mm is {a.ratio:.0f}x the stated accuracy of one reading "
            f"({a.sigma:g} mm; --sigma){where}. {cause}"
        )
    if validation.stats_after.rms >= validation.stats_tool.rms:
        out.append(
            f"calibration did not beat fitting the tool point alone on the validation poses "
            f"({validation.stats_after.rms:.4g} mm against {validation.stats_tool.rms:.4g} mm)"
        )
    if spec.kind == "random" and data.n_poses > 2:
        step = float(np.median(steps(data, robot)))
        if step < MIN_MOVE_MM:
            out.append(
                f"consecutive poses are close (median step {step:.2f} mm): a random split "
                "validates each pose against its neighbours on the same path; use --split "
                "blocked (or column:NAME) for a validation that means something"
            )
    curve = dict(prior.curve)
    if prior.kind == "tolerance" and None in curve and 1.0 in curve:
        free_rms, default_rms = curve[None], curve[1.0]
        if free_rms < CURVE_MUCH_BETTER * default_rms:
            out.append(
                f"without the prior the blocked validation RMS is {free_rms:.4g} mm, against "
                f"{default_rms:.4g} mm with it: the data want changes beyond any built robot's "
                "tolerance, so either the model misses an error source or the tolerances are "
                "too tight (--tolerance)"
            )
    return out


def with_blocks(calibrated: Robot, problem: ProblemBase, full: FloatArray) -> Robot:
    """The calibrated robot with what its joint blocks identified that a robot file carries:
    the compliance (with the reference robot's masses and payload it was identified under)."""
    from robcal.problems.compliance import Compliance

    _, blocks = problem.chain.split(full[: problem.chain.n_parameters])
    for block in blocks:
        if isinstance(block, Compliance):
            ref = block.reference
            return replace(calibrated, compliance=block.to_vector(), masses=ref.masses,
                           payload=ref.payload, gravity=ref.gravity,
                           mass_source=ref.mass_source)  # fmt: skip
    return calibrated
