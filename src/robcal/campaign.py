"""Campaigns: several measurement files of one robot, each with its instrument, in one fit.

The campaign file's format and the reading of its parts are in :mod:`robcal.pipeline.parts`
(``load_campaign``, ``parse_rows``, ``Campaign`` and ``Part`` are offered here too).

:func:`calibrate_campaign` builds one problem per instrument (:class:`~robcal.problems.Problem`
for draw-wire stations and tracker positions, :class:`~robcal.problems.PoseProblem`,
:class:`~robcal.problems.PairProblem`), combines them weighted by each one's stated sigma
(:class:`~robcal.problems.CombinedProblem`), analyses identifiability, fits (MAP by default, as
:func:`robcal.calibration.calibrate`) and validates every part with validation rows against the
same two baselines and by the same sign test. No printing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from robcal import adequacy as adq
from robcal import instruments, streamed_calibration
from robcal.assessment import (
    Determination,
    Implausible,
    JointUse,
    determination,
    implausible,
    joint_usage,
    summary_sentence,
)
from robcal.checks import Suspect, check_pose_count, robust_outliers
from robcal.effective import EffectiveCount, of_problem
from robcal.errors import DataError, InputError
from robcal.estimators import Estimate
from robcal.estimators.lm import robust_lm
from robcal.estimators.map import residual_noise
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.io.contact_file import ContactDataset
from robcal.io.dataset import (
    Dataset,
)
from robcal.io.pair_file import PairDataset
from robcal.io.pose_file import PoseDataset
from robcal.kinematics import forward, tool_points
from robcal.measurements.pair_distance import PairDistance
from robcal.measurements.position import Position, fit_instrument
from robcal.metrics import error_stats, robust_scale
from robcal.pipeline.assess import ParameterRow, parameter_rows, with_blocks
from robcal.pipeline.build import candidates, pose_loads, start_model, station_index
from robcal.pipeline.contact import CONTACT, concat, contact_problem, held_length, refit_errors
from robcal.pipeline.curve import PriorSummary, fold_curve
from robcal.pipeline.fit import (
    baseline_names,
    correlations_of,
    identify,
    is_streamed,
    tool_baseline,
)
from robcal.pipeline.options import (
    CURVE_FOLDS,
    CURVE_POSES,
    GROSS_Z,
    OUTSIDE_SAMPLES,
    CalibrationOptions,
    block_names,
    joint_blocks,
)
from robcal.pipeline.part_errors import pose_errors, validation_errors
from robcal.pipeline.part_fits import (
    PartFit,
    PartValidation,
    Pooled,
    campaign_verdict,
    campaign_warnings,
    group_fits,
    pooled,
)
from robcal.pipeline.part_runs import check_asked, concat_datasets, part_runs
from robcal.pipeline.parts import (
    INSTRUMENTS,
    Campaign,
    Data,
    Part,
    check_temperatures,
    load_campaign,
    n_rows,
    pair_temperatures,
    parse_rows,
    read_part,
    roles,
    select_rows,
)
from robcal.pipeline.validate import Validation, Verdict, verdict
from robcal.problems import CombinedProblem, PairProblem, PoseProblem, Problem
from robcal.problems.base import ProblemBase
from robcal.problems.chain import JointBlock
from robcal.problems.poses import POSE_NAMES
from robcal.robot import Robot, parallel_betas
from robcal.rotations import rpy_from_matrix, rpy_matrix
from robcal.segments import Segmentation
from robcal.splits import blocked_folds

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


__all__ = [
    "INSTRUMENTS",
    "Campaign",
    "CampaignResult",
    "Part",
    "PartFit",
    "PartRows",
    "PartValidation",
    "calibrate_campaign",
    "load_campaign",
    "parse_rows",
]

#: What each instrument's validation error is.
ERROR_KIND = {name: instruments.get(name).error for name in INSTRUMENTS}


# --- the problems -----------------------------------------------------------------------------


@dataclass
class _Group:
    """The parts of one instrument, their data and roles, and its problem (if it identifies)."""

    instrument: str
    parts: list[Part] = field(default_factory=list)
    data: list[Data] = field(default_factory=list)
    ident: list[IntArray] = field(default_factory=list)
    val: list[IntArray] = field(default_factory=list)
    problem: ProblemBase | None = None
    own: list[str] = field(default_factory=list)
    folds: list[list[IntArray] | None] = field(default_factory=list)


def _one_sigma(group: _Group) -> float:
    """The stated sigma of the group's identifying parts (one instrument, one accuracy)."""
    stated = {p.sigma for p, i in zip(group.parts, group.ident, strict=True) if i.size}
    if len(stated) > 1:
        names = [p.name for p, i in zip(group.parts, group.ident, strict=True) if i.size]
        raise DataError(f"parts {', '.join(names)} are one {group.instrument} instrument but "
                        f"state different sigmas ({', '.join(f'{s:g}' for s in sorted(stated))} "
                        "mm); give them one")  # fmt: skip
    return stated.pop()


def _probe_start(robot: Robot, inst: Position, data: PoseDataset) -> tuple[float, float, float]:
    """The probe's orientation on the flange that best maps the nominal flange orientations
    onto the measured ones (the mean rotation, projected onto SO(3))."""
    R_inst = rpy_matrix(*inst.inst[3:])
    flange = forward(robot, data.q)[:, :3, :3]
    M = np.einsum("nji,njk->ik", R_inst @ flange, data.rotations)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return rpy_from_matrix(U @ D @ Vt)


def _loads(items: Sequence[Data], options: CalibrationOptions) -> dict[str, FloatArray]:
    """The per-pose loads of draw-wire or tracker datasets (:func:`pose_loads`), concatenated:
    empty unless every one of them has the payload column."""
    each = [pose_loads(d, options) if isinstance(d, Dataset) else {} for d in items]
    if not each or any(not e for e in each):
        return {}
    return {k: np.concatenate([e[k] for e in each]) for k in each[0]}


def _build(
    group: _Group,
    robot: Robot,
    names: list[str],
    options: CalibrationOptions,
    blocks: Sequence[JointBlock] = (),
) -> None:
    """The group's identify problem (on its identify rows, with the joint ``blocks``) and its
    own candidate names."""
    chosen = [select_rows(d, i) for d, i in zip(group.data, group.ident, strict=True) if i.size]
    if not chosen:
        if group.instrument not in ("ballbar", *CONTACT):  # those validate on their own
            what = {
                "drawwire": "its stations' anchors",
                "tracker-position": "the tracker's pose",
                "tracker-pose": "the tracker's pose and the probe",
            }[group.instrument]
            which = ", ".join(p.name for p in group.parts)
            raise DataError(f"the {group.instrument} part(s) {which} "
                            f"only validate, but {what} must be fitted from rows that identify; "
                            "give one of them 'use: identify' or 'use: both'")  # fmt: skip
        return
    sigma = _one_sigma(group)
    extras = options.extras
    if group.instrument in ("drawwire", "tracker-position"):
        data = concat_datasets([d for d in chosen if isinstance(d, Dataset)])
        model = start_model(robot, data, "offset" in extras, sigma)
        own = [n for n in candidates(robot, model, extras) if n not in names]
        readings = data.distance if data.positions is None else data.positions.reshape(-1)
        group.problem = Problem(robot, model, data.q, readings, (*names, *own), station_index(data),
                                blocks=blocks, pose_data=_loads(chosen, options))  # fmt: skip
    elif group.instrument in CONTACT:
        data_c = concat([d for d in chosen if isinstance(d, ContactDataset)])
        where = f"{data_c.path} (its {data_c.n_poses} rows that identify)"
        group.problem, own = contact_problem(robot, data_c, names, sigma, blocks, where)
    elif group.instrument == "ballbar":
        pairs = [d for d in chosen if isinstance(d, PairDataset)]
        offset = np.cumsum([0] + [d.q.shape[0] for d in pairs])
        own = [n for e, n in (("offset", "pair.offset"), ("scale", "pair.scale")) if e in extras]
        group.problem = PairProblem(
            robot, PairDistance(sigma=sigma), np.concatenate([d.q for d in pairs]),
            np.concatenate([d.pairs + o for d, o in zip(pairs, offset, strict=False)]),
            np.concatenate([d.length for d in pairs]), (*names, *own), blocks=blocks,
            pose_data=pair_temperatures(pairs),
        )  # fmt: skip
    else:
        poses = [d for d in chosen if isinstance(d, PoseDataset)]
        q = np.concatenate([d.q for d in poses])
        positions = np.concatenate([d.positions for d in poses])
        rotations = np.concatenate([d.rotations for d in poses])
        pd = replace(poses[0], q=q, positions=positions, rotations=rotations)
        flange = forward(robot, q)[:, :3, :3]
        inst = fit_instrument(tool_points(robot, q), positions, (flange, rotations))
        start = np.concatenate([inst.to_vector(), _probe_start(robot, inst, pd)])
        own = list(POSE_NAMES)
        group.problem = PoseProblem(robot, start, q, positions, rotations, poses[0].sigma_mm,
                                    poses[0].sigma_rad, (*names, *own), blocks=blocks,
                                    pose_data=pair_temperatures(poses))  # fmt: skip
    group.own = own


def _robot_names(robot: Robot, groups: Sequence[_Group], extras: Sequence[str]) -> list[str]:
    """The robot's candidates: MDH, the tool point when a tracker or an identifying contact
    part sees it or ``tool`` is asked for (as :func:`robcal.calibration.candidates`), the betas
    with ``beta``."""
    names = [r.name for r in robot.parameters() if r.block in ("alpha", "a", "theta", "d")]
    sees_tool = any(g.instrument.startswith("tracker")
                    or (g.instrument in CONTACT and any(i.size for i in g.ident))
                    for g in groups)  # fmt: skip
    if sees_tool or "tool" in extras:
        names += [r.name for r in robot.parameters() if r.block == "tool"]
    if "beta" in extras:
        names += parallel_betas(robot)
    return names + block_names(robot, joint_blocks(robot, extras))


# --- validation -------------------------------------------------------------------------------


def _own_vector(group: _Group, combined: CombinedProblem, index: dict[int, int],
                full: FloatArray) -> FloatArray:  # fmt: skip
    """The group's problem's full vector from a combined one (a ballbar that only validates:
    the robot's part and a perfect bar)."""
    k = id(group)
    if k in index:
        return combined.split_part(full, index[k])
    return np.concatenate([full[: combined.chain.n_parameters], PairDistance().to_vector()])


# --- fitting ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Combination:
    """Every group built on its identify rows, the combined problem over the candidates, the
    column index of each identifying instrument in it, and the joint blocks."""

    built: dict[str, _Group]
    fitting: list[_Group]
    combined: CombinedProblem
    index: dict[str, int]
    blocks: tuple[JointBlock, ...]
    held: tuple[str, str] | None = None


def _combine(robot: Robot, groups: Sequence[_Group], opts: CalibrationOptions,
             where: str) -> _Combination:  # fmt: skip
    """The groups' problems (each on its identify rows, a copy per call) combined, each
    weighted by its sigma, with the ``--tolerance`` overrides applied as they are built."""
    blocks = joint_blocks(robot, opts.extras)
    names = _robot_names(robot, groups, opts.extras)
    built = {g.instrument: replace(g, problem=None, own=[]) for g in groups}
    for g in built.values():
        _build(g, robot, names, opts, blocks)
    fitting = [g for g in built.values() if g.problem is not None]
    if not fitting:
        raise DataError(f"{where}: no part identifies; give a part 'use: identify' or "
                        "'use: both'")  # fmt: skip
    parts = [g.problem for g in fitting if g.problem is not None]
    held = held_length(parts, names)
    free = (*(n for n in names if held is None or n != held[0]),
            *(n for g in fitting for n in g.own))  # fmt: skip
    combined = CombinedProblem(parts, [None] * len(parts), free).with_tolerances(opts.tolerance)
    index = {g.instrument: k for k, g in enumerate(fitting)}
    return _Combination(built, fitting, combined, index, blocks, held)


@dataclass(frozen=True)
class _CampaignFit:
    """A fit of a combination: the free set chosen, the report, the estimate, the noise level
    the prior whitened by (None without prior)."""

    combination: _Combination
    problem: CombinedProblem
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None
    streamed: streamed_calibration.StreamedFit | None = None

    @cached_property
    def baseline(self) -> Estimate:
        """The tool-fitted baseline on the same rows (computed once; streamed, from the
        reference factor of the main fit's first pass)."""
        if self.streamed is None:
            return tool_baseline(self.problem)
        return streamed_calibration.baseline(self.streamed, baseline_names(self.problem))


def _fit_groups(robot: Robot, groups: Sequence[_Group], opts: CalibrationOptions,
                where: str) -> _CampaignFit:  # fmt: skip
    """Identify on the groups' identify rows: analysis, then the MAP (or plain) fit; streamed
    (:mod:`robcal.streamed_calibration`, the parts' readings a run of poses at a time) with the
    default LM and ``--solver streamed``, as one file is."""
    c = _combine(robot, groups, opts, where)
    if is_streamed(opts):
        s = streamed_calibration.identify(c.combined, opts.subset,
                                          None if opts.prior == "none" else 1.0)  # fmt: skip
        check_pose_count(c.combined.n_measurements, len(s.report.chosen), where)
        free = c.combined.with_free(s.report.chosen)
        return _CampaignFit(c, free, s.report, s.estimate, s.noise, s)
    report = analyze(c.combined, subset=opts.subset)
    check_pose_count(c.combined.n_measurements, len(report.chosen), where)
    problem = c.combined.with_free(report.chosen)
    estimate, noise = identify(problem, opts, None if opts.prior == "none" else 1.0)
    return _CampaignFit(c, problem, report, estimate, noise)


def _errors(
    c: _Combination, problem: CombinedProblem, instrument: str, held: Data,
    fulls: Sequence[FloatArray], robot: Robot, opts: CalibrationOptions, refit: bool = False,
) -> list[tuple[FloatArray, FloatArray | None]]:  # fmt: skip
    """The errors of ``held`` rows of ``instrument`` under each of ``fulls`` (full vectors of
    ``problem``, the combination ``c``'s problem with some free set); with ``refit`` (a contact
    part that only validates: a placement of its own), its planes or sockets re-identified
    under each model's robot."""
    g = c.built[instrument]
    k = c.index.get(instrument)
    out: list[tuple[FloatArray, FloatArray | None]] = []
    for full in fulls:
        if refit:
            assert isinstance(held, ContactDataset)
            x = full[: problem.chain.n_parameters]
            out.append((refit_errors(problem.chain, x, held), None))
            continue
        if k is not None:
            own = problem.split_part(full, k)
        else:  # a ballbar that only validates: the robot's part and a perfect bar
            own = np.concatenate([full[: problem.chain.n_parameters], PairDistance().to_vector()])
        out.append(validation_errors(g.problem, held, own, robot, opts, c.blocks))
    return out


# --- the result -------------------------------------------------------------------------------


@dataclass(frozen=True)
class PartRows:
    """One part's rows: how many its file holds (after the checks), the file rows it
    identified from, those left out as suspected outliers, and its draw-wire stations."""

    n: int
    identify: IntArray
    dropped: tuple[int, ...] = ()
    stations: tuple[str, ...] = ()


@dataclass(frozen=True)
class CampaignResult:
    """Everything :func:`calibrate_campaign` found (``prior``: the prior and the
    prior-strength curve; ``outside``: the predicted position error inside the campaign's
    joint ranges and over the limits)."""

    campaign: Campaign
    nominal: Robot
    calibrated: Robot
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None
    parameters: list[ParameterRow]
    correlations: list[tuple[str, str, float]]
    determination: list[Determination]
    implausible: list[Implausible]
    joints: list[JointUse]
    sentence: str | None
    fits: list[PartFit]
    validations: list[PartValidation]
    counts: dict[str, tuple[int, int]]
    options: CalibrationOptions
    verdict: Verdict
    warnings: list[str] = field(default_factory=list)
    prior: PriorSummary | None = None
    outside: adq.OutsideAccuracy | None = None
    outliers: list[PartSuspect] = field(default_factory=list)
    segments: dict[str, Segmentation] = field(default_factory=dict)
    rows: dict[str, PartRows] = field(default_factory=dict)
    pooled: Pooled | None = None
    effective: EffectiveCount | None = None
    positions: adq.PositionGain | None = None


def calibrate_campaign(
    robot: Robot,
    campaign: Campaign,
    options: CalibrationOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> CampaignResult:
    """Identify ``robot`` on every part's identify rows at once and validate on every part's
    validation rows.

    Parameters
    ----------
    robot : Robot
        The nominal model.
    campaign : Campaign
        From :func:`load_campaign`.
    options : CalibrationOptions, optional
        As for :func:`robcal.calibration.calibrate`: ``method``, ``prior``, ``tolerance``,
        ``extras`` (joint blocks such as ``compliance`` included; a draw-wire or tracker part's
        ``payload_kg`` column gives each pose's load), ``subset``, ``seed``, ``holdout``,
        ``kfold`` and ``split`` (``random``, ``blocked`` or, for draw-wire and tracker-position
        parts, ``column:NAME``) for parts split without row lists, ``curve`` (the
        prior-strength curve), ``drop_outliers`` and ``min_move_mm`` (the checks of each file).

    Raises
    ------
    DataError, InputError
        One line naming the campaign file, the part, the file, the row or the column.
    """
    opts = options or CalibrationOptions()
    say = progress or (lambda stage: None)
    notes: list[str] = []
    check_asked(campaign.parts, opts, notes)
    say("reading the campaign's files")
    groups = _read_groups(robot, campaign, opts, notes)
    check_temperatures([(p.name, d) for g in groups for p, d in zip(g.parts, g.data, strict=True)],
                       opts, campaign.path, notes)  # fmt: skip
    say("identifying")
    fit = _fit_groups(robot, groups, opts, campaign.path)
    groups, fit, runs = part_runs(
        groups, fit, opts, lambda gs: _fit_groups(robot, gs, opts, campaign.path), say, notes
    )
    outliers = _screen(robot, groups, fit, opts)
    if outliers and opts.drop_outliers:
        groups = _without_outliers(groups, outliers, notes)
        say("identifying without the outliers")
        fit = _fit_groups(robot, groups, opts, campaign.path)
    if fit.combination.held is not None:
        notes.append(fit.combination.held[1])
    say("validating")
    validations = _validate_parts(robot, groups, fit, opts, campaign.path, say)
    curve = None
    if opts.curve:
        curve = _campaign_curve(robot, groups, fit, opts, campaign.path, say)
    say("assessing the result")
    result = _assess(robot, campaign, groups, fit, validations, curve, opts, notes)
    if outliers and not opts.drop_outliers:
        result.warnings.append(f"{len(outliers)} suspected outlier(s) kept; rerun with "
                               "--drop-outliers to leave them out")  # fmt: skip
    if outliers and opts.drop_outliers:
        rows = {name: replace(r, dropped=tuple(sorted(o.suspect.row for o in outliers
                                                      if o.part == name)))
                for name, r in result.rows.items()}  # fmt: skip
        result = replace(result, rows=rows)
    return replace(result, outliers=outliers, segments=runs)


# --- screening: suspects and gross errors, by part and file row ------------------------------


@dataclass(frozen=True)
class PartSuspect:
    """A reading of part ``part`` (file row ``suspect.row``) that a robust fit puts far off."""

    part: str
    suspect: Suspect


def _screen(
    robot: Robot, groups: list[_Group], fit: _CampaignFit, opts: CalibrationOptions
) -> list[PartSuspect]:
    """Suspects among every part's identify rows under a robust fit of the combination (the
    estimate itself for ``lm_robust``), each part judged by its own robust scale; a reading
    :data:`GROSS_Z` robust sigma and 20 stated sigma off, identify or validation row, stops
    the run unless ``--drop-outliers`` or ``--method lm_robust`` (as for one file)."""
    if opts.method == "lm_robust":
        screening = fit.estimate
    elif fit.streamed is not None:  # on at most SCREEN_POSES poses, as one file's
        screening = streamed_calibration.combined_screening(fit.problem)
    else:
        screening = robust_lm(fit.problem)
    full = screening.full
    c, out = fit.combination, []
    for g in groups:
        k = c.index.get(g.instrument)
        if k is None:
            continue
        own = fit.problem.split_part(full, k)
        part_problem = c.built[g.instrument].problem
        assert part_problem is not None
        errors = pose_errors(part_problem, part_problem.raw_residuals(own, False)[0])
        start = 0
        for part, data, ident, val in zip(g.parts, g.data, g.ident, g.val, strict=True):
            mine = errors[start : start + ident.size]
            start += ident.size
            rows = np.asarray(data.rows)[ident]
            if mine.size:
                out += [PartSuspect(part.name, s) for s in robust_outliers(mine, rows)]
            if opts.drop_outliers or opts.method == "lm_robust":
                continue
            held = select_rows(data, val)
            other = _errors(
                c,
                fit.problem,
                g.instrument,
                held,
                [full],
                robot,
                opts,
                part.use == "validate" and part.instrument in CONTACT,
            )[0][0]
            # judged by the scale of every identify row of this instrument (a part that only
            # validates has none of its own)
            _refuse_gross(part, errors, np.concatenate([mine, other]),
                          np.concatenate([rows, held.rows]))  # fmt: skip
    return out


def _refuse_gross(part: Part, fitted: FloatArray, every: FloatArray, rows: IntArray) -> None:
    """Stop on a row of ``part`` whose error ``every`` is :data:`GROSS_Z` robust sigma (of the
    ``fitted`` rows) and 20 stated sigma off (``rows``: the file rows of ``every``)."""
    scale = robust_scale(fitted)
    if scale <= 0:
        return
    score = np.abs(every - np.median(fitted)) / scale
    gross = np.flatnonzero((score > GROSS_Z) & (np.abs(every) > 20 * part.sigma))
    if gross.size:
        i = int(gross[0])
        shown = ", ".join(str(int(r)) for r in rows[gross][:10]) + (", ..." if gross.size > 10
                                                                     else "")  # fmt: skip
        raise DataError(
            f"{part.file} row {int(rows[i])} (part {part.name!r}): a gross error: a robust fit "
            f"misses this reading by {every[i]:+.4g} mm, {score[i]:.0f} robust sigma (scale "
            f"{scale:.4g} mm); a least-squares fit would spread it over the robot "
            f"({gross.size} such row(s): {shown}); correct it, leave it out with "
            "--drop-outliers, or fit with --method lm_robust"
        )


def _without_outliers(
    groups: list[_Group], outliers: list[PartSuspect], notes: list[str]
) -> list[_Group]:
    """The groups with each suspect's row taken out of its part's identify, validation and
    fold rows (counted in a note)."""
    bad: dict[str, set[int]] = {}
    for o in outliers:
        bad.setdefault(o.part, set()).add(o.suspect.row)
    out = []
    for g in groups:
        h = replace(g, ident=list(g.ident), val=list(g.val), folds=list(g.folds))
        for k, (part, data) in enumerate(zip(g.parts, g.data, strict=True)):
            rows = bad.get(part.name)
            if not rows:
                continue
            keep = ~np.isin(np.asarray(data.rows), sorted(rows))
            h.ident[k] = g.ident[k][keep[g.ident[k]]]
            h.val[k] = g.val[k][keep[g.val[k]]]
            folds = g.folds[k]
            h.folds[k] = None if folds is None else [f[keep[f]] for f in folds]
            notes.append(f"part {part.name!r}: {len(rows)} suspected outlier(s) left out "
                         f"(rows {', '.join(str(r) for r in sorted(rows))})")  # fmt: skip
        out.append(h)
    return out


def _assess(
    robot: Robot, campaign: Campaign, groups: list[_Group], fit: _CampaignFit,
    validations: list[PartValidation], prior: PriorSummary | None, opts: CalibrationOptions,
    notes: list[str],
) -> CampaignResult:  # fmt: skip
    """What the campaign's result can be trusted for, and the result."""
    problem, estimate = fit.problem, fit.estimate
    records = problem.space.free_records
    found = determination(records, estimate.std)
    q_all = np.concatenate([getattr(g.problem, "q") for g in fit.combination.fitting])  # noqa: B009
    usage = joint_usage(q_all, robot)
    bad = implausible(records, estimate.delta, estimate.std)
    sentence = summary_sentence(usage, found, prior=opts.prior != "none",
                                moved=[x.name for x in bad])  # fmt: skip
    fits = _part_fits(fit)
    rows = {p.name: PartRows(n_rows(d), np.asarray(d.rows)[i],
                             stations=tuple(getattr(d, "station_labels", ())))
            for g in groups for p, d, i in zip(g.parts, g.data, g.ident, strict=True)}  # fmt: skip
    correlations = correlations_of(estimate)
    calibrated = with_blocks(problem.split(estimate.full)[0], problem, estimate.full)
    calibrated = replace(calibrated, name=f"{robot.name}_calibrated",
                         source=f"robcal calibrate ({opts.method}) of {robot.name} from campaign "
                         f"{campaign.path}")  # fmt: skip
    outside = adq.outside_accuracy(problem, estimate.delta, estimate.covariance, q_all,
                                   robot.q_min, robot.q_max, n=OUTSIDE_SAMPLES,
                                   seed=opts.seed)  # fmt: skip
    warnings = campaign_warnings(notes, correlations, fit.report, bad, sentence, fits,
                                  validations)  # fmt: skip
    counts = {p.name: (int(i.size), int(v.size)) for g in groups
              for p, i, v in zip(g.parts, g.ident, g.val, strict=True)}  # fmt: skip
    return CampaignResult(
        campaign=campaign, nominal=robot, calibrated=calibrated, report=fit.report,
        estimate=estimate, noise=fit.noise, parameters=parameter_rows(problem, estimate, found),
        correlations=correlations, determination=found, implausible=bad, joints=usage,
        sentence=sentence, fits=fits, validations=validations, counts=counts, options=opts,
        verdict=campaign_verdict(validations), warnings=warnings, prior=prior, outside=outside,
        rows=rows, pooled=pooled(fits), effective=of_problem(problem, estimate.residuals),
        positions=adq.position_gain(problem, estimate.delta, estimate.covariance, robot.q_min,
                                    robot.q_max, n=OUTSIDE_SAMPLES, seed=opts.seed)
        if np.all(np.isfinite(estimate.covariance)) else None,
    )  # fmt: skip


def _part_fits(fit: _CampaignFit) -> list[PartFit]:
    """How well the fit explains each identifying part's readings (:mod:`part_fits`)."""
    out = []
    for k, g in enumerate(fit.combination.fitting):
        assert g.problem is not None
        start = fit.problem.split_part(fit.problem.full(), k)
        full = fit.problem.split_part(fit.estimate.full, k)
        parts = [(p.name, g.instrument, np.asarray(d.rows)[i])
                 for p, d, i in zip(g.parts, g.data, g.ident, strict=True) if i.size]  # fmt: skip
        out += group_fits(g.problem, start, full, parts)
    return out


def _read_groups(
    robot: Robot, campaign: Campaign, opts: CalibrationOptions, notes: list[str]
) -> list[_Group]:
    """Every part read, checked and split, grouped by instrument in the order first met."""
    groups: dict[str, _Group] = {}
    seen: list[tuple[Part, set[int], set[int]]] = []
    for part in campaign.parts:
        data = read_part(part, robot, opts, notes)
        ident, val, folds = roles(part, data, opts, notes)
        rows = np.asarray(data.rows)
        mine = (set(rows[ident].tolist()), set(rows[val].tolist()))
        for other, o_ident, o_val in seen:
            _refuse_overlap(part, mine, other, (o_ident, o_val))
        seen.append((part, *mine))
        g = groups.setdefault(part.instrument, _Group(part.instrument))
        g.parts.append(part)
        g.data.append(data)
        g.ident.append(ident)
        g.val.append(val)
        g.folds.append(folds)
    return list(groups.values())


def _refuse_overlap(
    part: Part, rows: tuple[set[int], set[int]], other: Part, other_rows: tuple[set[int], set[int]]
) -> None:
    """Refuse two parts of one file where one validates on rows the other identifies from: the
    fit would be validated on its own training rows."""
    if part.file.resolve() != other.file.resolve():
        return
    for (a, ident), (b, val) in (((other, other_rows[0]), (part, rows[1])),
                                 ((part, rows[0]), (other, other_rows[1]))):  # fmt: skip
        both = ident & val
        if both:
            raise InputError(
                f"part {b.name!r} validates on {len(both)} row(s) of {part.file.name} that part "
                f"{a.name!r} identifies from (e.g. row {min(both)}): the fit would be judged on "
                "its own training rows; give the parts disjoint rows (identify_rows / "
                "validate_rows, or rows:), or one part with use: both for a hold-out"
            )


def _without(g: _Group, folds: Sequence[Sequence[IntArray] | None], j: int) -> _Group:
    """The group with fold ``j`` of each of its parts (that has ``folds``) left out of the
    identify rows."""
    ident = [i if f is None else np.setdiff1d(i, f[j]) for i, f in zip(g.ident, folds,
                                                                        strict=True)]  # fmt: skip
    return replace(g, ident=ident)


def _validate_parts(
    robot: Robot, groups: list[_Group], fit: _CampaignFit, opts: CalibrationOptions, where: str,
    say: Callable[[str], None],
) -> list[PartValidation]:  # fmt: skip
    """Every part's validation rows under the nominal robot with the instruments fitted, with
    the tool point too, and the calibrated model, judged by the sign test. A cross-validated
    part's rows are each predicted by the fit on the other folds (of every such part at once);
    every other part's validation rows by the main fit."""
    k = max([len(f) for g in groups for f in g.folds if f is not None], default=0)
    fold_fits = []
    for j in range(k):
        say(f"validating fold {j + 1} of {k}")
        trains = [_without(g, g.folds, j) for g in groups]
        fold_fits.append(_fit_groups(robot, trains, opts, where))
    out = []
    for g in groups:
        for part, data, val, folds in zip(g.parts, g.data, g.val, g.folds, strict=True):
            if not val.size:
                continue
            runs = [(fit, val)] if folds is None else list(zip(fold_fits, folds, strict=True))
            out.append(_part_validation(robot, part, data, runs, fit.estimate, opts))
    return out


def _part_validation(
    robot: Robot, part: Part, data: Data, runs: list[tuple[_CampaignFit, IntArray]],
    estimate: Estimate, opts: CalibrationOptions,
) -> PartValidation:  # fmt: skip
    """One part's validation from (fit, rows it did not see) runs."""
    rows, errs = [], []
    for f, idx in runs:
        held = select_rows(data, np.sort(idx))
        fulls = (f.problem.full(), f.baseline.full, f.estimate.full)
        errs.append(_errors(f.combination, f.problem, part.instrument, held, fulls, robot, opts,
                            part.use == "validate" and part.instrument in CONTACT))  # fmt: skip
        rows.append(held.rows)
    cat = [np.concatenate([e[m][0] for e in errs]) for m in range(3)]
    n = int(sum(r.size for r in rows))
    kind = f"{n} validation rows of part {part.name!r}"
    if len(runs) > 1:
        kind = f"{len(runs)}-fold cross-validation over the {n} rows of part {part.name!r}"
    v = Validation(kind, np.concatenate(rows), cat[0], cat[2], cat[1])
    orient = None
    if errs[0][0][1] is not None:
        o = [np.concatenate([e[m][1] for e in errs]) for m in range(3)]
        orient = (error_stats(o[0]), error_stats(o[1]), error_stats(o[2]))
    return PartValidation(part.name, part.instrument, ERROR_KIND[part.instrument], v,
                          verdict(v, estimate), orient)  # fmt: skip


def _campaign_curve(
    robot: Robot, groups: list[_Group], fit: _CampaignFit, opts: CalibrationOptions, where: str,
    say: Callable[[str], None],
) -> PriorSummary:  # fmt: skip
    """The prior-strength curve of a campaign: :data:`CURVE_FOLDS` blocked folds of every
    part's rows (in row order), the main fit's free set refitted by LM with the tolerances
    scaled by each of :data:`CURVE_FACTORS`, then without a prior, each fold from its last
    fit; the RMS (mm) of every held-out row of every part, and the tool-fitted baseline's on
    the same folds (:func:`robcal.pipeline.curve.fold_curve`, as one file's curve). Streamed,
    each fold has the main fit's reference and starts at its estimate (at most
    :data:`CURVE_POSES` rows, every k-th of each part), as one file's streamed curve."""
    noise = fit.noise
    if noise is None:
        stated = float(np.sqrt(fit.problem.noise_variance))
        noise = max(stated, residual_noise(fit.problem, fit.estimate.delta))
    streamed = fit.streamed is not None
    if streamed:
        groups = _thinned(groups)
    folds = [[_curve_folds(d, i) for d, i in zip(g.data, g.ident, strict=True)] for g in groups]
    trains, held, names = [], [], [r.name for r in fit.problem.space.records]
    for j in range(CURVE_FOLDS):
        pairs = list(zip(groups, folds, strict=True))
        c = _combine(robot, [_curve_train(g, fs, j) for g, fs in pairs], opts, where)
        train = c.combined.with_free(fit.problem.free)
        rows = [(g.instrument, select_rows(g.data[m], f[j])) for g, fs in pairs
                for m, f in enumerate(fs) if f is not None]  # fmt: skip
        trains.append(train)
        held.append(_Held(c, train, rows, robot, opts))
        streamed = streamed and [r.name for r in train.space.records] == names
    if streamed:  # the main fit's reference: each fold starts at the main estimate
        for train in trains:
            train.space = fit.problem.space
    points, base, unconverged = fold_curve(trains, held, fit.estimate.delta, noise,
                                           fit.baseline if streamed else None, say)  # fmt: skip
    n = sum(h.rows.size for f in held for _, h in f.rows)
    return PriorSummary(opts.prior, fit.noise, points, base, n, unconverged)


@dataclass(frozen=True)
class _Held:
    """A curve fold's held-out rows (instrument, rows) and their errors (mm) under a full
    vector of the fold's problem."""

    c: _Combination
    train: CombinedProblem
    rows: list[tuple[str, Data]]
    robot: Robot
    opts: CalibrationOptions

    def __call__(self, full: FloatArray) -> list[FloatArray]:
        return [_errors(self.c, self.train, name, h, [full], self.robot, self.opts)[0][0]
                for name, h in self.rows]  # fmt: skip


def _thinned(groups: list[_Group]) -> list[_Group]:
    """The groups with every part the curve folds cut to every ``k``-th row, so that they hold
    at most :data:`CURVE_POSES` rows in all (``k`` one for most campaigns)."""
    folded = [n_rows(d) for g in groups for d, i in zip(g.data, g.ident, strict=True)
              if _curve_folds(d, i) is not None]  # fmt: skip
    step = -(-sum(folded) // CURVE_POSES)
    if step <= 1:
        return groups
    out = []
    for g in groups:
        data, ident = list(g.data), list(g.ident)
        for m, (d, i) in enumerate(zip(g.data, g.ident, strict=True)):
            if _curve_folds(d, i) is not None:
                data[m] = select_rows(d, np.arange(0, n_rows(d), step))
                ident[m] = np.arange(n_rows(data[m]))
        out.append(replace(g, data=data, ident=ident))
    return out


def _curve_folds(data: Data, ident: IntArray) -> list[IntArray] | None:
    """The curve's blocked folds of a part that identifies: runs of all its rows (validation
    rows included, as a single file's curve folds every pose); None for a part too short to
    fold or that only validates."""
    n = n_rows(data)
    if not ident.size or n < 2 * CURVE_FOLDS:
        return None
    return blocked_folds(n, CURVE_FOLDS)


def _curve_train(g: _Group, folds: Sequence[Sequence[IntArray] | None], j: int) -> _Group:
    """The group identifying on every row of its folded parts but their fold ``j`` (its
    other parts as they are)."""
    ident = [i if f is None else np.setdiff1d(np.arange(n_rows(d)), f[j])
             for d, i, f in zip(g.data, g.ident, folds, strict=True)]  # fmt: skip
    return replace(g, ident=ident)
