"""Runs of a campaign that each need their own reading offset or instrument pose: where the
residual steps in row order (or in time), found by change-point detection.

A draw-wire sensor re-zeroed between runs, or a tracker bumped, leaves a residual that is flat
within each run and jumps between them: a staircase against the row order. This module finds
the steps (:func:`change_points`), reads and checks a given list of rows
(:func:`parse_segments`, :func:`check_starts`), assigns each pose its run
(:func:`assign`, :func:`with_segments`) and says what was found (:class:`Segmentation`,
:func:`steps_sentence`). Fitting each run its own offset or pose is the pipeline's
(:mod:`robcal.pipeline.segment`); the model is :mod:`robcal.measurements.segmented`.

**The method.** Binary segmentation with the Gaussian (L2) cost on the residual standardized by
its noise scale, each change point's position then re-optimized between its neighbours, then
pruned: a change point stays only while it clears the penalty ``beta = (d + 2) ln n`` (``n``
poses, ``d`` readings per pose) on four tests, each in units of the noise variance:

* the L2 gain: splitting its run there lowers the sum of squares by more than ``beta``;
* a step, not a trend: over the ``2 m`` rows either side of it (``m`` the fewest rows of a
  run; no farther than its neighbours), a quadratic trend plus a step there beats the
  quadratic trend alone by more than ``beta`` (a smooth drift is fitted by the local trend and
  does not count as a staircase);
* a step, not a drift of the whole campaign: with a quadratic trend over every row and the
  other steps, it still lowers the sum of squares by more than ``beta`` (a thermal drift
  along the campaign that the geometric model lacks leaves a ramp whose scatter, the drift
  times each pose's own sensitivity, can favour a step in some window near its end);
* robust: the medians on either side differ by more than ``beta`` in the median's own
  variance (``pi / 2`` times the mean's), so one wild reading does not make a run of its own;

and, when what the runs leave still varies smoothly from row to row (lag-1 correlation above
:data:`SMOOTH_LIMIT`: an error the model lacks that varies with the pose along a recorded path,
which a change-point method would cut into a staircase), it must be sharp: its row-to-row
jump stands :data:`SHARP_Z` robust standard deviations off the ``m`` differences either side.

The noise scale is the MAD of the row-to-row differences over ``sqrt 2`` per reading
component: a step changes one difference only, so the scale is the noise's whatever the steps
(the MAD of the residual itself would be the steps' size). Why this penalty: a change point
costs ``d + 1`` parameters (the new means and its position); BIC charges ``ln n`` each. The
largest gain noise alone gives for one change point grows like ``2 ln ln n`` plus a few, with a
heavy tail, which BIC's ``2 ln n`` (``d = 1``) clears only narrowly; one ``ln n`` more (Zhang
and Siegmund's modified BIC is ``3 ln n`` for a mean in one dimension) makes a false step rare:
none in 2,000 series of 200 Gaussian or uniform noise readings, nor of 200 three-component
ones, and 2 in 2,000 series of 50 (tests/test_segments.py checks 1,500 series of 200).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.io.dataset import Dataset

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Fewest poses a run may have: its own offset (or a tracker pose's six parameters) and enough
#: readings to tell a step from noise.
MIN_SEGMENT_ROWS = 10
#: The column whose values order the readings in time, when a file has it (a bag import's).
TIME_COLUMN = "time_s"
#: The method's words, in result.json.
METHOD = "binary segmentation of the residual (L2 cost), penalty (d + 2) ln n noise variances"
#: What the runs leave varies smoothly from row to row above this lag-1 correlation (noise: 0).
SMOOTH_LIMIT = 0.5
#: ... and then a step's row-to-row jump must stand this many robust standard deviations off
#: the differences around it.
SHARP_Z = 5.0
#: Rounds of detect and refit at most (a first fit absorbs part of each step).
MAX_ROUNDS = 4
#: A residual scale (mm) below this is an exact fit: nothing to detect.
_TINY = 1e-12


def penalty(n: int, d: int = 1) -> float:
    """The penalty of one change point (in noise variances): ``(d + 2) ln n``, for ``n`` poses
    of ``d`` readings each (see the module notes)."""
    return float((d + 2) * np.log(max(n, 2)))


def noise_scale(signal: ArrayLike) -> FloatArray:
    """Per component, the MAD of the row-to-row differences over ``sqrt 2`` times 1.4826 (the
    noise's standard deviation, whatever steps the signal has), shape (d,)."""
    x = _matrix(signal)
    if x.shape[0] < 3:
        return np.zeros(x.shape[1])
    dx = np.diff(x, axis=0)
    mad = np.median(np.abs(dx - np.median(dx, axis=0)), axis=0)
    return np.asarray(1.4826 * mad / np.sqrt(2.0))


def _matrix(signal: ArrayLike) -> FloatArray:
    x = np.asarray(signal, dtype=np.float64)
    x = x.reshape(-1, 1) if x.ndim == 1 else x
    if x.ndim != 2 or not np.all(np.isfinite(x)):
        raise InputError("the residual to segment must be a finite (n,) or (n, d) array")
    return x


class _Sums:
    """Cumulative sums of a standardized signal: the sum of squares about the mean of any run
    ``[a, b)`` in O(1)."""

    def __init__(self, z: FloatArray) -> None:
        self.s1 = np.vstack([np.zeros((1, z.shape[1])), np.cumsum(z, axis=0)])
        self.s2 = np.concatenate([[0.0], np.cumsum(np.sum(z * z, axis=1))])

    def sse(self, a: ArrayLike, b: ArrayLike) -> FloatArray:
        a, b = np.asarray(a), np.asarray(b)
        m = self.s1[b] - self.s1[a]
        return np.asarray(self.s2[b] - self.s2[a] - np.sum(m * m, axis=-1) / (b - a))


def _best_split(sums: _Sums, a: int, b: int, m: int) -> tuple[int, float]:
    """The split ``t`` of ``[a, b)`` (runs of at least ``m``) that lowers the sum of squares
    most, and by how much; ``(-1, 0)`` when the run is too short to split."""
    t = np.arange(a + m, b - m + 1)
    if t.size == 0:
        return -1, 0.0
    gain = sums.sse(a, b) - sums.sse(np.full(t.size, a), t) - sums.sse(t, np.full(t.size, b))
    k = int(np.argmax(gain))
    return int(t[k]), float(gain[k])


def _binary(sums: _Sums, n: int, m: int, beta: float) -> list[int]:
    found: list[int] = []
    todo = [(0, n)]
    while todo:
        a, b = todo.pop()
        t, gain = _best_split(sums, a, b, m)
        if t >= 0 and gain > beta:
            found.append(t)
            todo += [(a, t), (t, b)]
    return sorted(found)


def _refine(sums: _Sums, cps: list[int], n: int, m: int) -> list[int]:
    """Each change point moved to its best position between its neighbours (two sweeps)."""
    out = list(cps)
    for _ in range(2):
        for i in range(len(out)):
            a = out[i - 1] if i > 0 else 0
            b = out[i + 1] if i + 1 < len(out) else n
            t, _ = _best_split(sums, a, b, m)
            if t >= 0:
                out[i] = t
    return out


def _trend_gain(z: FloatArray, a: int, t: int, b: int) -> float:
    """How much a step at ``t`` lowers the sum of squares of ``z[a:b]`` beyond a quadratic
    trend over those rows (summed over components)."""
    u = np.linspace(-1.0, 1.0, b - a)
    smooth = np.column_stack([np.ones(b - a), u, u * u])
    stepped = np.column_stack([smooth, (np.arange(a, b) >= t).astype(np.float64)])
    y = z[a:b]
    out = 0.0
    for X in (smooth, stepped):
        r = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
        out += float(np.sum(r * r)) * (1.0 if X is smooth else -1.0)
    return out


def _trend_gains(z: FloatArray, cps: Sequence[int]) -> FloatArray:
    """How much each step of ``cps`` lowers the sum of squares of all of ``z`` beyond a
    quadratic trend over every row and the other steps, one per change point (summed over
    components): the drop of column ``j`` of a least-squares fit raises its sum of squares
    by ``b_j^2 / [(X^T X)^-1]_jj``."""
    n = z.shape[0]
    u = np.linspace(-1.0, 1.0, n)
    rows = np.arange(n)
    X = np.column_stack([np.ones(n), u, u * u, *((rows >= t).astype(np.float64) for t in cps)])
    inverse = np.linalg.pinv(X.T @ X)
    b = inverse @ (X.T @ z)
    diag = np.maximum(np.diag(inverse)[3:], _TINY)
    return np.asarray(np.sum(b[3:] ** 2, axis=1) / diag)


def _robust_gain(z: FloatArray, a: int, t: int, b: int) -> float:
    """The squared difference of the medians either side of ``t``, in the medians' own
    variance (``pi / 2`` times a mean's), summed over components."""
    left, right = np.median(z[a:t], axis=0), np.median(z[t:b], axis=0)
    weight = (t - a) * (b - t) / (b - a)
    return float(weight * np.sum((right - left) ** 2) / (np.pi / 2))


def _prune(
    z: FloatArray, sums: _Sums, cps: list[int], n: int, beta: float, min_size: int
) -> list[int]:
    """Drop, weakest first, every change point that fails one of the four tests."""
    out = list(cps)
    while out:
        weakest, worst = -1, np.inf
        overall = _trend_gains(z, out)
        for i, t in enumerate(out):
            a = out[i - 1] if i > 0 else 0
            b = out[i + 1] if i + 1 < len(out) else n
            l2 = float(sums.sse(a, b) - sums.sse(a, t) - sums.sse(t, b))
            w = 2 * min_size  # the trend test looks near the step: a drift is smooth there
            near = _trend_gain(z, max(a, t - w), t, min(b, t + w))
            score = min(l2, near, float(overall[i]), _robust_gain(z, a, t, b))
            if score < worst:
                weakest, worst = i, score
        if worst > beta:
            break
        out.pop(weakest)
    return out


def _lag1(r: FloatArray) -> float:
    """Lag-1 correlation of ``r`` (n, d) along its rows, pooled over the components."""
    c = r - r.mean(axis=0)
    denom = float(np.sqrt(np.sum(c[:-1] ** 2) * np.sum(c[1:] ** 2)))
    return float(np.sum(c[:-1] * c[1:]) / denom) if denom > 0 else 0.0


def _sharp(z: FloatArray, cps: list[int], w: int) -> list[int]:
    """The change points that are a jump from one row to the next: the largest row-to-row
    difference at or next to each stands :data:`SHARP_Z` robust standard deviations off the
    ``w`` differences either side of it. A residual that varies smoothly along a recorded path
    changes from row to row about as much there as around it."""
    dz = np.diff(z, axis=0)
    out = []
    for t in cps:
        at = [i for i in (t - 2, t - 1, t) if 0 <= i < dz.shape[0]]
        near = np.r_[max(0, t - 1 - w) : max(0, t - 2), t + 1 : min(dz.shape[0], t + 1 + w)]
        if near.size < 4:
            out.append(t)
            continue
        centre = np.median(dz[near], axis=0)
        scale = 1.4826 * np.median(np.abs(dz[near] - centre), axis=0)
        score = np.linalg.norm((dz[at] - centre) / np.maximum(scale, _TINY), axis=1)
        if float(score.max()) > SHARP_Z:
            out.append(t)
    return out


def change_points(signal: ArrayLike, min_size: int = MIN_SEGMENT_ROWS) -> list[int]:
    """Where the mean of ``signal`` steps: the index of the first sample of each new run.

    Parameters
    ----------
    signal : array of shape (n,) or (n, d)
        The residual in the order the readings were taken (mm; ``d`` readings per pose).
    min_size : int
        Fewest samples of a run.

    Returns
    -------
    list of int
        Increasing indices in ``1 .. n - 1``; empty when noise explains the signal (see the
        module notes for the method and its penalty).
    """
    x = _matrix(signal)
    n = x.shape[0]
    scale = noise_scale(x)
    if n < 2 * min_size or not np.any(scale > _TINY):
        return []
    z = (x - np.median(x, axis=0)) / np.where(scale > _TINY, scale, np.inf)
    beta = penalty(n, x.shape[1])
    sums = _Sums(z)
    cps = _refine(sums, _binary(sums, n, min_size, beta), n, min_size)
    cps = _prune(z, sums, cps, n, beta, min_size)
    runs = np.repeat(np.arange(len(cps) + 1), np.diff([0, *cps, n]))
    left = z - run_means(z, cps)[runs]
    if not cps or _lag1(left) <= SMOOTH_LIMIT:
        return cps
    sharp = _sharp(z, cps, min_size)  # a smooth residual: steps must be sharp too
    return cps if sharp == cps else _prune(z, sums, sharp, n, beta, min_size)


def run_means(signal: ArrayLike, cps: Sequence[int]) -> FloatArray:
    """The mean of ``signal`` over each run the change points ``cps`` make, (k + 1, d)."""
    x = _matrix(signal)
    edges = [0, *cps, x.shape[0]]
    return np.array([x[a:b].mean(axis=0) for a, b in itertools.pairwise(edges)])


# --- rows, order, assignment ---------------------------------------------------------------
def parse_segments(text: str) -> str | tuple[int, ...]:
    """``--segments`` text: ``""`` (none), ``"auto"``, or a comma list of file rows (header =
    row 1) where a new run starts, increasing.

    Raises
    ------
    InputError
        Anything else, in one line saying what is expected.
    """
    t = text.strip()
    if t in ("", "auto"):
        return t
    expected = ("expected 'auto' or a comma list of file rows (header = row 1) where a new "
                "run starts, e.g. 71,141")  # fmt: skip
    rows = []
    for cell in t.split(","):
        c = cell.strip()
        if not c.isdigit():
            raise InputError(f"--segments: {c!r} is not a row number; {expected}")
        rows.append(int(c))
    if any(b <= a for a, b in itertools.pairwise(rows)):
        raise InputError(f"--segments: rows {t} do not increase; {expected}")
    return tuple(rows)


def order_key(data: Dataset) -> FloatArray:
    """The order the readings were taken in: the ``time_s`` column (s) when the file has one
    and it holds numbers, else the file row."""
    cells = data.others.get(TIME_COLUMN)
    if cells is not None:
        try:
            t = np.array([float(c) for c in cells], dtype=np.float64)
        except ValueError:
            t = np.array([])
        if t.size == data.n_poses and np.all(np.isfinite(t)):
            return t
    return data.rows.astype(np.float64)


def ordered(data: Dataset) -> IntArray:
    """Pose indices in the order the readings were taken (:func:`order_key`)."""
    return np.argsort(order_key(data), kind="stable")


def check_starts(data: Dataset, starts: Sequence[int], option: str = "--segments") -> None:
    """Refuse rows outside the data or runs of fewer than :data:`MIN_SEGMENT_ROWS` poses.

    Raises
    ------
    InputError
        One line naming the row and what is expected.
    """
    rows = np.sort(data.rows)
    first, last = int(rows[0]), int(rows[-1])
    for r in starts:
        if not first < r <= last:
            raise InputError(f"{option}: row {r} is outside the data (rows {first}..{last}); a "
                             f"new run starts at a row after the first one")  # fmt: skip
    index = assign(data, starts)
    counts = np.bincount(index, minlength=len(starts) + 1)
    for k, c in enumerate(counts):
        if c < MIN_SEGMENT_ROWS:
            begin = first if k == 0 else starts[k - 1]
            raise InputError(f"{option}: the run from row {begin} has {int(c)} pose(s); each "
                             f"needs at least {MIN_SEGMENT_ROWS}: give fewer rows")  # fmt: skip


def assign(data: Dataset, starts: Sequence[int]) -> IntArray:
    """Each pose's run (0 .. len(starts)): how many of the runs' first poses, given as file
    rows ``starts``, it comes at or after, in the order of :func:`order_key`."""
    key = order_key(data)
    rows = data.rows
    thresholds = []
    for r in starts:
        at = np.flatnonzero(rows >= r)
        if at.size == 0:
            thresholds.append(np.inf)
            continue
        thresholds.append(float(key[at[np.argmin(rows[at])]]))
    return np.asarray(np.searchsorted(np.array(thresholds), key, side="right"), dtype=np.intp)


def with_segments(data: Dataset, starts: Sequence[int]) -> Dataset:
    """``data`` with each pose's run (:attr:`Dataset.segment`); ``starts`` empty clears it."""
    if not starts:
        return replace(data, segment=None, segment_labels=())
    labels = ("", *(str(int(r)) for r in starts))
    return replace(data, segment=assign(data, starts), segment_labels=labels)


# --- what was found ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Segmentation:
    """The runs of a calibration.

    Attributes
    ----------
    applied : bool
        Whether each run got its own offset or instrument pose (``--segments``), or the steps
        were only found (the diagnosis).
    method : str
        ``"auto"`` (found: :data:`METHOD`), ``"rows"`` (given) or ``"none"``.
    rows : tuple of int
        File rows (header = 1) where a new run starts.
    steps_mm : tuple of float
        The change of the reading at each of them (mm): fitted when applied (the mean over the
        stations of each run's offset against the run before; for a tracker, the mean
        distance the readings moved), else from the residual.
    rounds : int
        Rounds of detection and refit.
    instrument : str
        The instrument's words, for the sentences.
    """

    applied: bool
    method: str
    rows: tuple[int, ...] = ()
    steps_mm: tuple[float, ...] = ()
    rounds: int = 0
    instrument: str = "sensor"

    def as_dict(self) -> dict[str, object]:
        """What result.json holds."""
        return {"applied": self.applied, "method": self.method,
                "detection": METHOD if self.method == "auto" or not self.applied else None,
                "rows": list(self.rows), "steps_mm": list(self.steps_mm),
                "rounds": self.rounds,
                "rows_numbering": "file rows, header = 1"}  # fmt: skip


def _and(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def steps_sentence(found: Segmentation) -> str | None:
    """The diagnosis: "the residual steps at rows 72 and 142 ...", or None without steps."""
    if found.applied or not found.rows:
        return None
    rows = _and([str(r) for r in found.rows])
    by = _and([f"{s:+.3g}" for s in found.steps_mm])
    return (f"the residual steps at row{'s' if len(found.rows) > 1 else ''} {rows} (the "
            f"readings by {by} mm): if the {found.instrument} was re-zeroed or moved there, "
            "--segments auto fits each run on its own")  # fmt: skip
