"""What the model lacks, ranked: the base calibration, then each candidate added alone.

:func:`explain` calibrates the base model with the user's options (:func:`robcal.calibration.
calibrate`, as ``robcal calibrate`` does), then judges the base and each candidate the data can
support (:data:`CANDIDATES`: a latency on a continuous row order, compliance where masses or a
payload are known, joint transmission errors, backlash where a joint reverses, thermal
expansion where a ``temperature_c`` column changes, the draw-wire
sensor's quadratic term and its pulley), each added *alone* to the base extras, by

- blocked validation: :data:`FOLDS` contiguous folds of the row order
  (:func:`robcal.splits.blocked_folds`, the same folds for every candidate), each predicted by a
  fit on the others; the RMS over every pose (mm);
- an information criterion: the BIC of the fit on every pose, ``n ln(RSS / n) + p ln(n)`` with
  ``RSS`` the sum of the squared whitened readings' residuals (residual / stated sigma), ``n``
  the readings and ``p`` the parameters the fit identifies; reported as the change against the
  base (negative is better).

A candidate *helps* only when its blocked validation RMS is at least :data:`MATERIAL` (10%)
below the base's, it is closer on more validation poses than chance would give (a one-sided sign
test at :data:`robcal.calibration.HELPS_P`: beyond noise), and its BIC is at least
:data:`BIC_MARGIN` below the base's. Every fit goes through the calibration pipeline's own
stages (:mod:`robcal.pipeline`): the checks once (the shared first pass, with every candidate's
row data derived from the whole file before any fold is cut), then one fit on every pose and one
per fold for each candidate; with the streamed solver the fold fits start from the fit on every
pose (iterated to convergence, on its free set, prior and noise level, as the prior-strength
curve's folds). Prints nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.calibration import HELPS_P, CalibrationOptions, CalibrationResult, calibrate
from robcal.errors import RobcalError
from robcal.io.dataset import Dataset
from robcal.pipeline.build import predict_other
from robcal.pipeline.fit import Fit, fit_data
from robcal.pipeline.options import PAYLOAD_COLUMN
from robcal.pipeline.prepare import prepare, with_row_data
from robcal.robot import Robot
from robcal.segments import with_segments
from robcal.splits import blocked_folds

FloatArray = NDArray[np.float64]

#: Blocked folds of the row order every candidate is validated on (``--kfold`` when given).
FOLDS = 5

#: A candidate helps only when its blocked validation RMS is this share below the base's.
MATERIAL = 0.10

#: ... and its BIC this much below the base's ("very strong" evidence on Kass and Raftery's scale).
BIC_MARGIN = 10.0

#: A continuous path: the median over neighbouring rows of the largest joint step, each joint's
#: step over the span that joint covers, below this (uniformly random poses give about 0.6).
CONTINUOUS_STEP = 0.1

#: A check of whether a candidate applies: None when it does, else why not (words).
Offer = Callable[[Robot, Dataset, CalibrationOptions], str | None]


@dataclass(frozen=True)
class Candidate:
    """One thing the model may lack: ``name`` (the table's label), the ``extras`` it adds,
    ``offered`` (None when the data can support it, else why not) and ``apply`` (the options
    with it added; by default the extras appended to the base's)."""

    name: str
    extras: tuple[str, ...]
    offered: Offer
    apply: Callable[[CalibrationOptions], CalibrationOptions] | None = None
    option: str | None = None  # the command-line words that add it; default --extras ...
    #: What the candidate does to the data before the fits (e.g. each pose's run), if anything.
    data_of: Callable[[Robot, Dataset, CalibrationOptions], Dataset] | None = None

    def options(self, base: CalibrationOptions) -> CalibrationOptions:
        """``base`` with this candidate added."""
        if self.apply is not None:
            return self.apply(base)
        return replace(base, extras=base.extras + self.extras)


def continuous(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    """A latency needs a continuous row order: small steps between neighbouring rows."""
    q = data.q
    if q.shape[0] < 10:
        return "too few rows for a velocity"
    span = np.ptp(q, axis=0)
    moving = span > 0
    step = np.abs(np.diff(q[:, moving], axis=0)) / span[moving]
    median = float(np.median(step.max(axis=1)))
    if median >= CONTINUOUS_STEP:
        return (f"the rows are not a continuous path (median step {100 * median:.0f}% of the "
                "joints' spans)")  # fmt: skip
    return None


def loads_known(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    """Compliance needs torques: link masses, a payload (``--payload``) or a payload column."""
    if robot.masses or robot.payload is not None or options.payload_column in data.others:
        return None
    return f"no link masses, no --payload and no {PAYLOAD_COLUMN} column: no torques known"


def reverses(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    """Backlash needs a joint that reverses its direction in row order."""
    from robcal.problems.backlash import directions

    d = directions(data.q)
    if np.any((d[1:] * d[:-1]) < 0):
        return None
    return "no joint reverses its direction in row order"


def warms(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    """Thermal expansion needs a ``temperature_c`` column that changes by at least
    :data:`robcal.problems.thermal.MIN_SPAN_C` over the file."""
    from robcal.errors import DataError
    from robcal.problems.thermal import TEMPERATURE, read_temperatures

    if TEMPERATURE not in data.others:
        return f"no {TEMPERATURE} column"
    try:
        read_temperatures(data.others, data.rows, data.path, data.columns.decimal)
    except DataError as exc:
        return str(exc).split(": ", 1)[-1].split("; --extras")[0]
    return None


def draw_wire(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    """The sensor's terms need draw-wire readings."""
    return None if data.positions is None else "positions, not draw-wire readings"


def always(robot: Robot, data: Dataset, options: CalibrationOptions) -> str | None:
    return None


def segmented(robot: Robot, data: Dataset, options: CalibrationOptions) -> Dataset:
    """``data`` with each pose's run as ``--segments auto`` finds them on a fit of every pose
    (:func:`robcal.pipeline.segment.segment`); unchanged when no step is found. Where a run
    starts is a fact of how the data were taken, so every pose takes part, as in calibrate."""
    from robcal.pipeline.segment import segment

    fit = fit_data(robot, data, options)
    runs, _, _ = segment(robot, data, np.arange(data.n_poses), fit, options, lambda s: None)
    return runs


#: Every candidate :func:`explain` considers, in the order the table lists ties.
CANDIDATES: tuple[Candidate, ...] = (
    Candidate("latency", ("latency",), continuous),
    Candidate("compliance", ("compliance",), loads_known),
    Candidate("harmonics", ("harmonics",), always),
    Candidate("backlash", ("backlash",), reverses),
    Candidate("thermal", ("thermal",), warms),
    Candidate("sensor-poly", ("sensor-poly",), draw_wire),
    Candidate("pulley", ("pulley",), draw_wire),
    Candidate(
        "segments",
        (),
        always,
        lambda o: replace(o, segments="auto"),
        "--segments auto",
        lambda r, d, o: segmented(r, d, o),
    ),
)


@dataclass(frozen=True)
class Entry:
    """One candidate's figures.

    ``blocked_validation_rms`` (mm), ``change`` (its relative change against the base's:
    -0.8 is 80% lower), ``criterion`` (the BIC's change against the base's), ``sign_p`` (the
    sign test's p over the validation poses) and ``n_parameters`` (parameters the fit
    identifies beyond the base's) are None when it was not offered or its fits failed;
    ``verdict``: ``helps``, ``no material gain``, ``not offered: ...`` or ``failed: ...``.
    """

    name: str
    extras: tuple[str, ...]
    option: str
    n_parameters: int | None
    blocked_validation_rms: float | None
    change: float | None
    criterion: float | None
    sign_p: float | None
    verdict: str

    @property
    def helps(self) -> bool:
        return self.verdict == "helps"


@dataclass(frozen=True)
class Explanation:
    """The base calibration (``base``, what ``robcal calibrate`` writes), the base's blocked
    validation RMS (mm) and BIC, the folds, and the candidates best first (lowest blocked
    validation RMS; those not offered or failed last)."""

    base: CalibrationResult
    base_rms: float
    base_bic: float
    base_parameters: int
    folds: int
    entries: tuple[Entry, ...]

    @property
    def winners(self) -> tuple[Entry, ...]:
        """The candidates that help, best first."""
        return tuple(e for e in self.entries if e.helps)

    @property
    def found(self) -> bool:
        return bool(self.winners)

    def command(self) -> str | None:
        """The options that add the best candidate to the base's (None when nothing helps)."""
        return self.winners[0].option if self.winners else None

    def as_list(self) -> list[dict[str, Any]]:
        """``result.json``'s ``"explain"``: the entries, best first."""
        keys = ("name", "extras", "option", "n_parameters", "blocked_validation_rms", "change",
                "criterion", "sign_p", "verdict")  # fmt: skip
        return [{k: (list(v) if isinstance(v, tuple) else v)
                 for k, v in ((k, getattr(e, k)) for k in keys)} for e in self.entries]  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """``result.json``'s ``"explain_base"``: the base's figures and what the list means."""
        return {
            "blocked_validation_rms": self.base_rms,
            "bic": self.base_bic,
            "n_parameters": self.base_parameters,
            "folds": self.folds,
            "criterion": "BIC change against the base: n ln(RSS/n) + p ln(n), RSS of the "
            "whitened residuals (residual / stated sigma); negative is better",
            "helps_when": f"blocked validation RMS at least {MATERIAL:.0%} lower, sign test "
            f"p < {HELPS_P:g}, and BIC at least {BIC_MARGIN:g} lower",
            "found": self.found,
            "command": self.command(),
        }


@dataclass(frozen=True)
class _Score:
    rms: float
    errors: FloatArray  # per validation pose, in row order
    bic: float
    n_parameters: int


def explain(
    robot: Robot,
    dataset: Dataset,
    options: CalibrationOptions | None = None,
    progress: Callable[[str], None] | None = None,
    candidates: tuple[Candidate, ...] = CANDIDATES,
) -> Explanation:
    """Calibrate with ``options``, then rank ``candidates``, each added alone, against it.

    Parameters
    ----------
    robot, dataset, options, progress
        As :func:`robcal.calibration.calibrate` takes them.
    candidates : tuple of Candidate
        Default :data:`CANDIDATES`; those already in ``options`` are left out.

    Returns
    -------
    Explanation
    """
    opts = options or CalibrationOptions()
    say = progress or (lambda stage: None)
    base = calibrate(robot, dataset, opts, progress)
    offered: list[tuple[Candidate, str | None]] = []
    for c in candidates:
        if c.extras and set(c.extras) <= {e.partition(":")[0] for e in opts.extras}:
            continue
        if c.name == "segments" and opts.segments:
            continue
        offered.append((c, c.offered(robot, dataset, opts)))
    data = _shared_data(robot, dataset, opts, base, [c for c, why in offered if why is None])
    if base.segments is not None and base.segments.applied:  # the base's own runs (--segments)
        data = with_segments(data, base.segments.rows)
    n_folds = opts.kfold if opts.kfold > 1 else FOLDS
    folds = blocked_folds(data.n_poses, n_folds)
    say("explaining: the base model")
    ref = _score(robot, data, _plain(opts), folds)
    fitted = sum(why is None for _, why in offered)
    count = iter(range(1, fitted + 1))

    def counted(stage: str) -> None:  # _entry tells one stage per candidate it fits
        say(f"{stage}, {next(count, fitted)} of {fitted} candidates")

    entries = [_entry(robot, data, opts, c, why, ref, folds, counted) for c, why in offered]
    ranked = sorted((e for e in entries if e.blocked_validation_rms is not None),
                    key=lambda e: e.blocked_validation_rms or 0.0)  # fmt: skip
    rest = [e for e in entries if e.blocked_validation_rms is None]
    return Explanation(base, ref.rms, ref.bic, ref.n_parameters, n_folds, (*ranked, *rest))


def _plain(options: CalibrationOptions) -> CalibrationOptions:
    """The options of the explanation's fits: no prior curve, no outlier dropping (the rows the
    base left out are left out of the shared data instead)."""
    return replace(options, curve=False, drop_outliers=False)


def _shared_data(
    robot: Robot,
    dataset: Dataset,
    options: CalibrationOptions,
    base: CalibrationResult,
    offered: list[Candidate],
) -> Dataset:
    """The checked poses every candidate is fitted on: every offered candidate's row data from
    the whole file (before any pose is left out), the base's checks, the rows it left out."""
    every = replace(options, extras=tuple(dict.fromkeys(
        options.extras + tuple(e for c in offered for e in c.extras))))  # fmt: skip
    notes: list[str] = []
    derived = with_row_data(dataset, robot, every, notes)
    data, _, _ = prepare(derived, robot, options, notes)
    return data.select(~np.isin(data.rows, base.dropped_rows))


def _score(
    robot: Robot, data: Dataset, options: CalibrationOptions, folds: list[NDArray[np.intp]]
) -> _Score:
    """Blocked validation (each fold predicted by a fit on the others) and the BIC of the fit on
    every pose."""
    whole = fit_data(robot, data, options)
    n = whole.problem.n_measurements
    white = whole.estimate.residuals / float(whole.problem.model.sigma)
    p = len(whole.report.chosen)
    bic = n * float(np.log(np.mean(white**2))) + p * float(np.log(n))
    errors = []
    for fold in folds:
        train = np.setdiff1d(np.arange(data.n_poses), fold)
        if whole.streamed is None:
            fit = fit_data(robot, data.select(train), options)
            full = fit.estimate.full
        else:
            full = _warm_fold(whole, train, options)
        errors.append(predict_other(whole.problem, full, data.select(fold), options))
    e = np.concatenate(errors)
    return _Score(float(np.sqrt(np.mean(e**2))), e, bic, p)


def _warm_fold(whole: Fit, train: NDArray[np.intp], options: CalibrationOptions) -> FloatArray:
    """The full parameter vector fitted to the poses ``train`` of a streamed fit's problem:
    streamed LM iterated to convergence from the fit on every pose (a warm start, as the
    prior-strength curve's folds), on the same free set. With the prior, the fold finds its
    own noise level and its own evidence scale of the tolerances
    (:func:`~robcal.estimators.streamed.streamed_map_fit`), as a cold fit of the fold does."""
    from robcal.estimators.streamed import fit as fit_streamed
    from robcal.estimators.streamed import start_at, streamed_map_fit
    from robcal.problems.streamed import Stream

    problem = whole.problem
    stream = Stream.of(problem.subset(train))
    start = start_at(stream, whole.estimate.delta)
    if whole.noise is None or options.prior == "none":
        delta = fit_streamed(stream, start)[0].delta
    else:
        delta = streamed_map_fit(stream, start).estimate.delta
    return np.asarray(problem.full(delta), dtype=np.float64)


def _entry(
    robot: Robot,
    data: Dataset,
    options: CalibrationOptions,
    candidate: Candidate,
    why_not: str | None,
    ref: _Score,
    folds: list[NDArray[np.intp]],
    say: Callable[[str], None],
) -> Entry:
    """One candidate's figures and verdict against the base's (``ref``)."""
    opts = candidate.options(options)
    option = candidate.option or f"--extras {','.join(opts.extras)}"

    def blank(verdict: str) -> Entry:
        return Entry(candidate.name, candidate.extras, option, None, None, None, None, None,
                     verdict)  # fmt: skip

    if why_not is not None:
        return blank(f"not offered: {why_not}")
    say(f"explaining: {candidate.name}")
    try:
        own = data if candidate.data_of is None else candidate.data_of(robot, data, _plain(opts))
        got = _score(robot, own, _plain(opts), folds)
    except RobcalError as exc:
        return blank(f"failed: {exc}")
    from scipy.stats import binom

    n = int(got.errors.size)
    wins = int(np.sum(np.abs(got.errors) < np.abs(ref.errors)))
    p = float(binom.sf(wins - 1, n, 0.5)) if n else 1.0
    change = got.rms / ref.rms - 1.0 if ref.rms > 0 else 0.0
    d_bic = got.bic - ref.bic
    helps = change <= -MATERIAL and p < HELPS_P and d_bic <= -BIC_MARGIN
    return Entry(candidate.name, candidate.extras, option, got.n_parameters - ref.n_parameters,
                 got.rms, change, d_bic, p,
                 "helps" if helps else "no material gain")  # fmt: skip
