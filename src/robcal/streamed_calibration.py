"""The fits of a calibration, streamed: one pass per iteration, no work done twice.

:mod:`robcal.calibration` runs these instead of the dense fits when it identifies with the
default Levenberg-Marquardt (with or without the tolerance prior). What each pass over the
readings gives is used as far as it goes:

- one pass at the reference model, over every candidate and the tool point: its factor
  (:class:`~robcal.problems.streamed.Reduced`) gives the identifiability analysis, the first
  step of the fit, and the analysis and first step of the tool-fitted baseline;
- the fit's passes end at the estimate, whose factor gives the covariance;
- the robust screening fit runs on an evenly spaced subsample (:data:`SCREEN_POSES`), and the
  readings are judged by its prediction at every pose;
- the prior-strength curve's fold fits are iterated streamed LM fits started at the main
  estimate (:func:`robcal.pipeline.curve.fold_curve`; a one-step Gauss-Newton curve was tried
  and rejected, docs/DESIGN.md).

A campaign's :class:`~robcal.problems.CombinedProblem` takes the same fits: its readings are
streamed part by part (:func:`robcal.problems.streamed.chunks`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from robcal.estimators.base import Estimate
from robcal.estimators.lm import robust_lm
from robcal.estimators.streamed import Point, streamed_lm, streamed_map
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.problems import CombinedProblem, Problem
from robcal.problems.base import ProblemBase
from robcal.problems.streamed import Reduced, Stream, one_thread

FloatArray = NDArray[np.float64]

#: Poses the robust screening fit uses at most (evenly spaced over the fit's poses).
SCREEN_POSES = 10_000


@dataclass(frozen=True)
class StreamedFit:
    """What a streamed identification leaves for the rest of the calibration.

    Attributes
    ----------
    stream : Stream
        The fit's poses, with the chosen free set.
    nominal : Reduced
        The factor at the reference model over every candidate and the tool point.
    nominal_residuals : array
        The residuals there (mm).
    report : IdentifiabilityReport
    estimate : Estimate
    noise : float or None
        The prior's whitening level (mm), None without a prior.
    """

    stream: Stream
    nominal: Reduced
    nominal_residuals: FloatArray
    report: IdentifiabilityReport
    estimate: Estimate
    noise: float | None


def _with_tool(problem: ProblemBase) -> list[str]:
    """``problem``'s free set and the tool point (what the baseline needs), once each."""
    names = list(problem.free)
    names += [r.name for r in problem.space.records if r.block == "tool" and r.name not in names]
    return names


def identify(
    problem: ProblemBase, subset: Sequence[str] | None, factor: float | None
) -> StreamedFit:
    """Analyse and identify ``problem`` (its free set: the candidates; one file's readings or a
    campaign's combination), with the tolerance prior scaled by ``factor``, or without a prior
    when ``factor`` is None."""
    wide = Stream.of(problem.with_free(_with_tool(problem)))
    zeros = np.zeros(wide.problem.n_free)
    nominal, residuals = wide.reduce(zeros)
    cand = nominal.columns(problem.free)
    report = analyze(problem, subset=subset, factor=(cand.factor, cand.m))
    stream = wide.with_free(report.chosen)
    start = Point(np.zeros(len(report.chosen)), nominal.columns(report.chosen), residuals)
    if factor is None:
        return StreamedFit(stream, nominal, residuals, report, streamed_lm(stream, start), None)
    estimate, noise = streamed_map(stream, start, factor)
    return StreamedFit(stream, nominal, residuals, report, estimate, noise)


def baseline(fit: StreamedFit, names: Sequence[str]) -> Estimate:
    """LM without a prior on ``names`` (the instruments and the tool point) less what the data
    cannot identify, from the reference model: analysis and first step from the reference
    factor."""
    cand = fit.nominal.columns(names)
    report = analyze(fit.stream.problem.with_free(names), factor=(cand.factor, cand.m))
    stream = fit.stream.with_free(report.chosen)
    start = Point(np.zeros(len(report.chosen)), fit.nominal.columns(report.chosen),
                  fit.nominal_residuals)  # fmt: skip
    return streamed_lm(stream, start)


def combined_screening(problem: CombinedProblem, n: int = SCREEN_POSES) -> Estimate:
    """:func:`screening_fit` of a campaign's combination: its draw-wire and tracker parts cut
    to at most ``n`` evenly spaced poses in all (each its share), the other parts whole; the
    residuals at every row of ``problem``."""
    sizes = [p.n_poses if isinstance(p, Problem) else 0 for p in problem.parts]
    total = sum(sizes)
    with one_thread():
        if total <= n:
            return robust_lm(problem)
        parts: list[ProblemBase] = []
        for part, size in zip(problem.parts, sizes, strict=True):
            if not isinstance(part, Problem):
                parts.append(part)
                continue
            k = max(1, round(n * size / total))
            sub = part.subset(np.unique(np.linspace(0, size - 1, k).round().astype(np.intp)))
            sub.space = part.space
            parts.append(sub)
        cut = CombinedProblem(parts, problem.sigmas, problem.free)
        cut.space = problem.space
        est = robust_lm(cut)
    return replace(est, residuals=problem.residuals(est.delta))


def screening_fit(problem: Problem, n: int = SCREEN_POSES) -> Estimate:
    """The robust fit that judges the readings: on at most ``n`` evenly spaced poses, its
    residuals at every pose of ``problem``."""
    with one_thread():  # tall, narrow SVDs: BLAS threads only contend (4x slower when busy)
        if problem.n_poses <= n:
            return robust_lm(problem)
        idx = np.unique(np.linspace(0, problem.n_poses - 1, n).round().astype(np.intp))
        sub = robust_lm(problem.subset(idx))
    return replace(sub, residuals=problem.residuals(sub.delta))
