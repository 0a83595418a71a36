"""The seed's simulated study, end to end: simulate, analyse, identify, validate.

This module runs the numbers; it prints nothing. :func:`run_seed_study` returns a
:class:`StudyResult` that the CLI turns into tables or JSON.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from robcal import fanout
from robcal.errors import InputError, TaskError
from robcal.estimators import LABELS, METHODS, Estimate
from robcal.estimators.warm import warm_up
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import PointDistance, fit_anchor
from robcal.metrics import ErrorStats, Recovery, error_stats, recovery
from robcal.problems import Problem
from robcal.robot import Robot, mdh_names
from robcal.simulation import (
    DEFAULT_ANCHOR,
    NOISE_KINDS,
    SEED_SUBSET,
    NoiseModel,
    Scenario,
    SimulatedData,
    matched_noise,
    sample_configurations,
    seed_scenario,
    simulate,
    true_distances,
)
from robcal.sizes import jacobian_bytes, pose_bytes, require

#: The seed's Table 3 (mm): validation distance error before and after compensation.
SEED_TABLE3: dict[str, dict[str, float]] = {
    "before": {"max": 1.2612, "mean": 0.4827, "rms": 0.5791},
    "ls": {"max": 0.3236, "mean": 0.1120, "rms": 0.1376},
    "ekf": {"max": 0.3255, "mean": 0.1352, "rms": 0.1653},
    "ekf+rpf": {"max": 0.2404, "mean": 0.0780, "rms": 0.0936},
}

ANCHOR_NAMES = ("anchor.x", "anchor.y", "anchor.z")

#: Standard deviation of the seed's uniform +-0.02 mm distance noise (mm).
SEED_NOISE_STD = 0.02 / np.sqrt(3.0)

#: Every estimator, in the order the reports list them.
ALL_METHODS: tuple[str, ...] = ("ls", "lm", "lm_robust", "ekf", "rpf", "ekf+rpf")


@dataclass(frozen=True)
class MethodResult:
    """Validation of one identified model."""

    method: str
    validation_measured: ErrorStats
    validation_true: ErrorStats
    fresh_true: ErrorStats
    wall_s: float
    estimate: Estimate | None


@dataclass(frozen=True)
class StudyResult:
    """Everything :func:`run_seed_study` found.

    Attributes
    ----------
    seed : int
    scenario : Scenario
    data : SimulatedData
    report : IdentifiabilityReport
        Over the candidate parameters (24 MDH + anchor) at the identification poses.
    subset : tuple of str
        The parameters identified.
    subset_source : str
        ``"seed"`` (eq. 28), ``"auto"`` (robcal's choice) or ``"user"``.
    methods : dict of str to MethodResult
        ``"before"`` and one entry per estimator.
    parameters : list of Recovery
        The LM estimate against the true errors.
    """

    seed: int
    scenario: Scenario
    data: SimulatedData
    report: IdentifiabilityReport
    subset: tuple[str, ...]
    subset_source: str
    methods: dict[str, MethodResult]
    parameters: list[Recovery]


def candidate_parameters(robot: Robot) -> list[str]:
    """The seed's candidates: every MDH parameter and the anchor (no tool or sensor extras)."""
    return mdh_names(robot.n_joints) + list(ANCHOR_NAMES)


def _validate(
    problem: Problem,
    full: np.ndarray,
    data: SimulatedData,
    q_fresh: np.ndarray,
    true_fresh: np.ndarray,
) -> tuple[ErrorStats, ErrorStats, ErrorStats]:
    qv = data.q[data.validate]
    pred = problem.predict(full, qv)
    return (
        error_stats(pred - data.measured[data.validate]),
        error_stats(pred - data.true[data.validate]),
        error_stats(problem.predict(full, q_fresh) - true_fresh),
    )


def _estimates(
    problem: Problem,
    data: SimulatedData,
    methods: Sequence[str],
    seed: int,
    q_fresh: np.ndarray,
    true_fresh: np.ndarray,
    say: Callable[[str], None],
) -> dict[str, MethodResult]:
    """The "before" row and each estimator's validated estimate, timed after
    :func:`~robcal.estimators.warm.warm_up` (estimator ``i`` draws from
    ``default_rng([seed, i])``)."""
    results: dict[str, MethodResult] = {}
    vm, vt, vf = _validate(problem, problem.full(), data, q_fresh, true_fresh)
    results["before"] = MethodResult("before", vm, vt, vf, 0.0, None)
    unknown = [name for name in methods if name not in METHODS]
    if unknown:
        raise InputError(f"unknown method {unknown[0]!r}; known: {', '.join(METHODS)}")
    say("warming the estimators' kernels")
    warm_up(problem)
    for i, name in enumerate(methods):
        say(f"estimating: {LABELS[name]}, {i + 1} of {len(methods)}")
        est = METHODS[name](problem, np.random.default_rng([seed, i]))
        vm, vt, vf = _validate(problem, est.full, data, q_fresh, true_fresh)
        results[name] = MethodResult(name, vm, vt, vf, est.wall_s, est)
    return results


def run_seed_study(
    nominal: Robot,
    seed: int = 0,
    subset: str | Sequence[str] = "seed",
    methods: Sequence[str] = ALL_METHODS,
    noise: NoiseModel | None = None,
    anchor: tuple[float, float, float] = DEFAULT_ANCHOR,
    n_identify: int = 50,
    n_validate: int = 50,
    n_fresh: int = 1000,
    progress: Callable[[str], None] | None = None,
) -> StudyResult:
    """Run the seed's Section 4 study once.

    Parameters
    ----------
    nominal : Robot
        The controller's model (the seed's ER20-C10).
    seed : int
        Seed of the ``numpy.random.Generator`` that draws poses and noise; estimator ``i`` of
        ``methods`` draws from ``default_rng([seed, i])``.
    subset : "seed", "auto" or a sequence of names
        Parameters to identify: the seed's eq. 28, robcal's own choice from the SVD, or a list.
    methods : sequence of str
        Estimator names (see :data:`robcal.estimators.METHODS`).
    noise : NoiseModel, optional
        Default: uniform +-0.02 mm.
    anchor : tuple of 3 floats
        True anchor (mm).
    n_identify, n_validate : int
        Poses for identification and validation.
    n_fresh : int
        Further random poses, noise-free, on which each model's prediction of the true robot is
        checked.
    progress : callable ``(stage) -> None``, optional
        Told each stage: "simulating the data", "warming the estimators' kernels", then
        "estimating: LM (iterated), 2 of 6" and so on.

    Notes
    -----
    Each ``wall_s`` is the estimator's own work: the compiled kernels are compiled (first run
    of an installation) or loaded (later runs) by :func:`robcal.estimators.warm.warm_up`
    before the first estimator is timed.

    The estimators do not know the anchor: they start from the anchor that best fits the
    identification distances with the nominal robot (:func:`fit_anchor`), as on real data. The
    "before" row is that starting model.
    """
    say = progress or (lambda stage: None)
    say("simulating the data")
    rng = np.random.default_rng(seed)
    scenario: Scenario = seed_scenario(nominal, anchor, noise, n_identify, n_validate)
    data = simulate(scenario, rng)
    q_fresh = sample_configurations(rng, scenario.joint_ranges, n_fresh)
    true_fresh = true_distances(scenario, q_fresh)

    qi, mi = data.q[data.identify], data.measured[data.identify]
    start = PointDistance(tuple(fit_anchor(tool_points(nominal, qi), mi)))
    candidates = candidate_parameters(nominal)
    base_problem = Problem(nominal, start, qi, mi, tuple(candidates))
    if isinstance(subset, str) and subset == "seed":
        report = analyze(base_problem, subset=SEED_SUBSET)
        source = "seed"
    elif isinstance(subset, str) and subset == "auto":
        report = analyze(base_problem)
        source = "auto"
    else:
        report = analyze(base_problem, subset=list(subset))
        source = "user"
    problem = base_problem.with_free(report.chosen)

    results = _estimates(problem, data, methods, seed, q_fresh, true_fresh, say)
    truth = dict(scenario.errors)
    for k, axis in enumerate(ANCHOR_NAMES):
        truth[axis] = scenario.anchor[k] - start.anchor[k]
    ref = results.get("lm") or next(r for r in results.values() if r.estimate is not None)
    assert ref.estimate is not None
    params = recovery(problem.free, problem.free_units, ref.estimate.delta, ref.estimate.std, truth)
    return StudyResult(seed, scenario, data, report, report.chosen, source, results, params)


@dataclass(frozen=True)
class StudyRow:
    """One method on one simulated data set of :func:`noise_study` (mm, s)."""

    noise: str
    seed: int
    n_identify: int
    method: str
    rms_true: float
    rms_measured: float
    mean_measured: float
    max_measured: float
    wall_s: float


def _study_job(args: tuple[Robot, str, int, int, tuple[str, ...]]) -> list[StudyRow]:
    nominal, kind, seed, n_identify, methods = args
    noise = matched_noise(kind, SEED_NOISE_STD)
    res = run_seed_study(
        nominal, seed=seed, methods=methods, noise=noise, n_identify=n_identify, n_fresh=0
    )
    return [
        StudyRow(
            kind,
            seed,
            n_identify,
            name,
            m.validation_true.rms,
            m.validation_measured.rms,
            m.validation_measured.mean,
            m.validation_measured.max,
            m.wall_s,
        )
        for name, m in res.methods.items()
    ]


def check_size(nominal: Robot, n_identify: int, workers: int = 1) -> None:
    """Refuse (:class:`robcal.sizes.SizeError`) a study whose data sets will not fit in memory:
    each worker holds one, its identification poses, as many to validate and their Jacobian."""
    per_pose = pose_bytes(nominal.n_joints) + jacobian_bytes(1, 4 * nominal.n_joints + 3)
    require(n_identify, 2 * per_pose * max(workers, 1), "--poses", "poses")


def noise_study(
    nominal: Robot,
    seeds: Sequence[int],
    noise_kinds: Sequence[str] = NOISE_KINDS,
    methods: Sequence[str] = ALL_METHODS,
    n_identify: int = 50,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    scheduler: str | None = None,
) -> list[StudyRow]:
    """Every method on every (noise model, seed) pair of the paper's scenario.

    Parameters
    ----------
    nominal : Robot
    seeds : sequence of int
    noise_kinds : sequence of str
        Noise models of :func:`robcal.simulation.matched_noise`, all with the standard deviation
        of the paper's uniform +-0.02 mm noise (0.0115 mm); ``gaussian_outliers`` adds +-0.5 mm
        to 5% of the readings.
    methods : sequence of str
    n_identify : int
        Identification poses (50 in the paper); 50 more validate.
    workers : int
        Worker processes of the embedded dask cluster (1: in this process, no cluster).
    progress : callable ``(done, total)``, optional
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` of a running dask scheduler to run the data sets on instead.

    Returns
    -------
    list of StudyRow
        In (noise, seed, method) order, ``"before"`` included. Each data set draws from its
        own seed only, so the rows (wall times apart) do not depend on ``workers`` or on the
        cluster.

    Raises
    ------
    robcal.errors.TaskError
        A data set's study raised (the message names its noise model and seed).
    robcal.errors.ClusterLostError
        The cluster went away before every data set was done.
    """
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise InputError(f"unknown method(s) {unknown}; known: {', '.join(METHODS)}")
    check_size(nominal, n_identify, workers)
    jobs = [(nominal, k, s, n_identify, tuple(methods)) for k in noise_kinds for s in seeds]
    outcomes = fanout.run(_study_job, jobs, scheduler=scheduler, workers=workers,
                          progress=progress)  # fmt: skip
    failed = [(jobs[o.index], o.error) for o in outcomes if o.error is not None]
    if failed:
        (_, kind, seed, _, _), error = failed[0]
        raise TaskError(f"{len(failed)} of {len(jobs)} data sets failed; the first, noise "
                        f"{kind} seed {seed}: {error}")  # fmt: skip
    return [row for o in outcomes if o.value is not None for row in o.value]


@dataclass(frozen=True)
class SummaryRow:
    """Percentiles of the validation RMS against true distances for one method and noise (mm)."""

    method: str
    noise: str
    median: float
    p10: float
    p90: float
    median_wall_s: float
    n: int


def summarize(rows: Sequence[StudyRow]) -> list[SummaryRow]:
    """Median, 10th and 90th percentile of ``rms_true`` and median wall time per method/noise."""
    keys = sorted({(r.method, r.noise) for r in rows}, key=lambda k: (_order(k[0]), k[1]))
    out = []
    for method, noise in keys:
        vals = np.array([r.rms_true for r in rows if r.method == method and r.noise == noise])
        walls = np.array([r.wall_s for r in rows if r.method == method and r.noise == noise])
        p10, med, p90 = np.percentile(vals, [10, 50, 90])
        out.append(
            SummaryRow(
                method,
                noise,
                float(med),
                float(p10),
                float(p90),
                float(np.median(walls)),
                int(vals.size),
            )
        )
    return out


def _order(method: str) -> int:
    names = ("before", *ALL_METHODS)
    return names.index(method) if method in names else len(names)


def paired_wins(rows: Sequence[StudyRow], a: str, b: str, noise: str) -> tuple[int, int]:
    """On how many data sets of ``noise`` ``a`` had a lower ``rms_true`` than ``b``; of how many."""
    by = {(r.method, r.seed): r.rms_true for r in rows if r.noise == noise}
    seeds = sorted({s for m, s in by if m == a} & {s for m, s in by if m == b})
    return sum(by[(a, s)] < by[(b, s)] for s in seeds), len(seeds)
