"""Whether a calibrated model may be handed out, and what most likely went wrong when not.

A calibration that validates well can still be a model nobody should load into a controller:
a tool typed in metres makes the fit move d[6] by the tool's length, another robot's data make
the fit turn one robot into the other, readings logged a sample late make it bend the links to
follow the joints' motion. Each of these fits the data, so the validation RMS alone says
"helps". This module judges what the output itself can see:

- **refusals**: changes beyond 3 tolerances (:mod:`robcal.assessment`), and a validation tail
  (95th percentile or maximum) that grew beyond :data:`TAIL_FACTOR` times the baseline's;
- **causes**, in words with the fix: a stated tool that looks like metres, link lengths that
  moved like another robot's (naming the built-in robot the model is closest to), readings that
  follow the joints' motion (a latency), a residual that steps between runs (a re-zeroed or
  moved instrument, :mod:`robcal.segments`), a model that does not explain the data.

Pure functions of arrays and records; nothing here prints or writes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.assessment import Implausible
from robcal.robot import Robot
from robcal.segments import steps_sentence

FloatArray = NDArray[np.float64]

#: The validation tail fails when its 95th percentile or maximum grows beyond this factor of the
#: better baseline's (and by more than :data:`TAIL_SIGMAS` stated sigmas).
TAIL_FACTOR = 1.5
#: ... and by more than this many stated sigmas of one reading (noise alone moves a maximum).
TAIL_SIGMAS = 3.0
#: A stated tool whose every non-zero component is below this (mm) looks like metres.
METRES_BELOW_MM = 1.0
#: A link length that moved by more than this share of its nominal length (or of
#: :data:`LINK_SCALE_MM` for a short one) moved like another robot's.
LINK_SHARE = 0.1
#: The length a short link's change is judged against (mm).
LINK_SCALE_MM = 100.0
#: |correlation| of the residual with the reading's row-to-row change above which the readings
#: are said to follow the joints' motion (a latency).
LATENCY_CORRELATION = 0.5


@dataclass(frozen=True)
class Tail:
    """The validation tail against the better baseline: 95th percentile and maximum of the
    absolute validation errors (mm), and whether either grew beyond the factor."""

    p95_after: float
    p95_baseline: float
    max_after: float
    max_baseline: float
    factor: float
    fails: bool


def tail(after: ArrayLike, baseline: ArrayLike, sigma: float) -> Tail:
    """Judge the tail of the validation errors ``after`` against ``baseline`` (same poses).

    The tail fails when the 95th percentile or the maximum of ``|after|`` exceeds
    :data:`TAIL_FACTOR` times the baseline's and the baseline's by more than
    :data:`TAIL_SIGMAS` times ``sigma``.
    """
    a = np.abs(np.asarray(after, dtype=np.float64).reshape(-1))
    b = np.abs(np.asarray(baseline, dtype=np.float64).reshape(-1))
    if a.size == 0 or b.size == 0:
        return Tail(0.0, 0.0, 0.0, 0.0, TAIL_FACTOR, False)
    pa, pb = float(np.percentile(a, 95)), float(np.percentile(b, 95))
    ma, mb = float(a.max()), float(b.max())
    margin = TAIL_SIGMAS * sigma

    def grew(x: float, y: float) -> bool:
        return x > TAIL_FACTOR * y and x - y > margin

    return Tail(pa, pb, ma, mb, TAIL_FACTOR, grew(pa, pb) or grew(ma, mb))


@dataclass(frozen=True)
class Cause:
    """A likely cause of a refused or doubtful model: ``kind`` (``unit``, ``robot``,
    ``latency``, ``segments``, ``unmodelled``, ``thermal``) and a sentence that ends with the
    fix."""

    kind: str
    sentence: str


def metres_tool(stated: Sequence[float], option: str = "--tool") -> Cause | None:
    """A stated tool point whose non-zero components are all below 1 mm: metres typed for mm."""
    v = np.asarray(stated, dtype=np.float64)
    nz = v[np.abs(v) > 0]
    if nz.size == 0 or np.any(np.abs(nz) >= METRES_BELOW_MM):
        return None
    typed = ",".join(f"{x:g}" for x in v)
    fixed = ",".join(f"{x * 1000:g}" for x in v)
    return Cause("unit", f"the stated tool point ({typed} mm) looks like metres typed for mm: "
                         f"rerun with {option} {fixed}")  # fmt: skip


def _links(robot: Robot) -> dict[str, float]:
    return {
        **{f"a[{i}]": float(v) for i, v in enumerate(robot.a)},
        **{f"d[{i + 1}]": float(v) for i, v in enumerate(robot.d)},
    }


def moved_links(nominal: Robot, implausible: Sequence[Implausible]) -> list[str]:
    """The implausible link lengths (``a``, ``d``) that moved by more than :data:`LINK_SHARE`
    of their length (of :data:`LINK_SCALE_MM` for a short link)."""
    links = _links(nominal)
    out = []
    for x in implausible:
        if x.name in links:
            scale = max(abs(links[x.name]), LINK_SCALE_MM)
            if abs(x.error) > LINK_SHARE * scale:
                out.append(x.name)
    return out


def closest_robot(calibrated: Robot, robots: Mapping[str, Robot]) -> tuple[str, float] | None:
    """The robot of ``robots`` (same number of joints) whose link lengths are closest to
    ``calibrated``'s (RMS of the absolute values' differences, mm), with that RMS."""
    mine = np.abs(np.concatenate([calibrated.a, calibrated.d]))
    best: tuple[str, float] | None = None
    for name, robot in robots.items():
        if robot.n_joints != calibrated.n_joints:
            continue
        theirs = np.abs(np.concatenate([robot.a, robot.d]))
        gap = float(np.sqrt(np.mean((mine - theirs) ** 2)))
        if best is None or gap < best[1]:
            best = (name, gap)
    return best


def another_robot(
    nominal: Robot,
    calibrated: Robot,
    implausible: Sequence[Implausible],
    robots: Mapping[str, Robot],
) -> Cause | None:
    """Two or more link lengths that moved like another robot's: "is this the right
    --robot?", naming the robot of ``robots`` the calibrated model is closest to when that is
    not the nominal one."""
    moved = moved_links(nominal, implausible)
    if len(moved) < 2:
        return None
    near = closest_robot(calibrated, robots)
    own = closest_robot(calibrated, {nominal.name: nominal})
    hint = ""
    if near is not None and own is not None and near[0] != nominal.name and near[1] < own[1]:
        hint = (f"; its link lengths are within {near[1]:.3g} mm RMS of the built-in "
                f"{near[0]}'s ({own[1]:.3g} mm of {nominal.name}'s)")  # fmt: skip
    return Cause("robot", f"{len(moved)} link lengths moved by more than "
                          f"{100 * LINK_SHARE:.0f}% ({', '.join(moved)}){hint}: is this the "
                          f"right --robot? These data look like another robot's")  # fmt: skip


def latency(residual: ArrayLike, reading: ArrayLike) -> tuple[float, float]:
    """``(correlation, lag)`` of the residual (``predicted - measured``, in row order) with
    the reading's central row-to-row change: a reading logged ``L`` rows after its joints has a
    residual of about ``L`` times that change (``lag`` in rows: positive when the readings are
    late). ``(0, 0)`` with fewer than 5 rows."""
    r = np.asarray(residual, dtype=np.float64).reshape(-1)
    y = np.asarray(reading, dtype=np.float64).reshape(-1)
    if r.size < 5 or r.size != y.size:
        return 0.0, 0.0
    v = np.gradient(y)
    rc, vc = r - r.mean(), v - v.mean()
    denom = float(np.sqrt(np.sum(rc**2) * np.sum(vc**2)))
    if denom <= 0:
        return 0.0, 0.0
    corr = float(np.sum(rc * vc) / denom)
    lag = float(np.sum(rc * vc) / np.sum(vc**2))
    return corr, lag


def latency_cause(residual: ArrayLike, reading: ArrayLike) -> Cause | None:
    """The latency sentence when the residual follows the reading's motion."""
    corr, lag = latency(residual, reading)
    if abs(corr) < LATENCY_CORRELATION:
        return None
    late = "after" if lag > 0 else "before"
    return Cause("latency", f"the residual follows the readings' row-to-row change "
                            f"(correlation {corr:.2f}): the readings look about {abs(lag):.2g} "
                            f"row(s) {late} their joints, a latency between the two streams; "
                            "--extras latency fits it (in samples, or in seconds with a "
                            "time_s column), or shift one column against the other, or "
                            "record both on one clock")  # fmt: skip


@dataclass(frozen=True)
class Handout:
    """Whether the model may be written without ``--force``: ``allowed``, the ``refusals``
    (sentences) and the likely ``causes``."""

    allowed: bool
    refusals: list[str] = field(default_factory=list)
    causes: list[Cause] = field(default_factory=list)
    tail: Tail | None = None


def judge(
    implausible: Sequence[Implausible],
    tail_check: Tail | None,
    causes: Sequence[Cause | None],
    positions: tuple[float, float] | None = None,
) -> Handout:
    """The hand-out decision: refused when any change is implausible, the validation tail
    grew, or (``positions``: the predicted position error over the limits with the tolerances
    alone and after the campaign, mm) the campaign did not bring the position error below
    :data:`POSITION_RATIO` of the prior's; ``causes`` (``None`` entries dropped) explain it."""
    refusals = []
    if positions is not None and positions[0] > 0 and positions[1] > POSITION_RATIO * positions[0]:
        refusals.append(f"this campaign improves distance predictions, not positions: the "
                        f"predicted position error over the joint limits is {positions[1]:.3g} "
                        f"mm after it against {positions[0]:.3g} mm from the tolerances alone "
                        f"(limit {POSITION_RATIO:g}x); do not compensate with this "
                        "model")  # fmt: skip
    if implausible:
        names = ", ".join(x.name for x in implausible[:5])
        more = f" and {len(implausible) - 5} more" if len(implausible) > 5 else ""
        refusals.append(f"{len(implausible)} change(s) beyond 3 tolerances ({names}{more}): "
                        "no built robot is that far from its drawing")  # fmt: skip
    if tail_check is not None and tail_check.fails:
        t = tail_check
        refusals.append(f"the validation tail grew: 95th percentile {t.p95_after:.4g} mm "
                        f"against {t.p95_baseline:.4g} mm, maximum {t.max_after:.4g} mm "
                        f"against {t.max_baseline:.4g} mm for the baseline (limit "
                        f"{t.factor:g}x)")  # fmt: skip
    found = [c for c in causes if c is not None]
    return Handout(not refusals, refusals, found, tail_check)


#: The campaign must bring the predicted position error over the joint limits below this share
#: of what the tolerances alone give, or it improves distance predictions, not positions.
POSITION_RATIO = 0.8

#: A fitted tool point farther than this (mm) from the stated one makes the stated tool suspect.
TOOL_MOVED_MM = 5.0


def tool_moved(stated: Sequence[float], changes: Mapping[str, float]) -> Cause | None:
    """The identified tool point's change (``tool.x/y/z`` in ``changes``, mm) beyond
    :data:`TOOL_MOVED_MM`: the stated tool is probably wrong."""
    dv = np.array([changes.get(f"tool.{a}", 0.0) for a in "xyz"])
    if float(np.linalg.norm(dv)) <= TOOL_MOVED_MM:
        return None
    fitted = np.asarray(stated, dtype=np.float64) + dv
    return Cause("tool", "the stated tool point is probably wrong: fitted "
                         f"{','.join(f'{x:.1f}' for x in fitted)} mm against the stated "
                         f"{','.join(f'{x:g}' for x in stated)} mm; measure it, or pass the "
                         "fitted one with --tool")  # fmt: skip


def warming_cause(result: Any) -> Cause | None:
    """The thermal sentence: the file has a ``temperature_c`` column that changes enough for
    ``--extras thermal``, and the calibration did not fit an expansion."""
    from robcal.errors import DataError
    from robcal.problems.thermal import TEMPERATURE, read_temperatures

    data, options = result.dataset, getattr(result, "options", None)
    extras = {e.partition(":")[0] for e in getattr(options, "extras", ())}
    if "thermal" in extras or TEMPERATURE not in getattr(data, "others", {}):
        return None
    try:
        t = read_temperatures(data.others, data.rows, data.path, data.columns.decimal)
    except DataError:
        return None
    return Cause("thermal", f"the arm's temperature changed by {np.ptp(t):.1f} deg C over the "
                            f"campaign ({TEMPERATURE}): --extras thermal fits its expansion "
                            "(--explain ranks it against the other candidates)")  # fmt: skip


def _in_row_order(result: Any) -> tuple[FloatArray, FloatArray] | None:
    """The main fit's per-reading residual and reading, in the file's row order (a draw-wire
    or tracker file; None when the readings cannot be matched to rows)."""
    data = result.dataset
    rows = np.asarray(result.calibration_rows)
    where = {int(r): i for i, r in enumerate(np.asarray(data.rows))}
    if rows.size < 5 or any(int(r) not in where for r in rows):
        return None
    idx = np.array([where[int(r)] for r in rows])
    order = np.argsort(idx, kind="stable")
    r = np.asarray(result.estimate.residuals, dtype=np.float64)
    if data.positions is None:
        reading = np.asarray(data.distance, dtype=np.float64)[idx]
        return (r[order], reading[order]) if r.size == idx.size else None
    if r.size != 3 * idx.size:
        return None
    pos = np.asarray(data.positions, dtype=np.float64)[idx][order]
    res = r.reshape(-1, 3)[order]
    k = int(np.argmax(np.ptp(pos, axis=0)))  # the component that moves most
    return res[:, k], pos[:, k]


def of_calibration(result: Any, robots: Callable[[], Mapping[str, Robot]]) -> Handout:
    """The hand-out decision for a :class:`robcal.calibration.CalibrationResult` (read through
    its public attributes: ``nominal``, ``calibrated``, ``trust``, ``validation``,
    ``parameters``, ``dataset``, ``calibration_rows``, ``estimate``). ``robots`` gives the
    robots to compare with; it is called only when two or more link lengths moved."""
    v = result.validation
    base = min((v.before, v.tool), key=lambda e: float(np.mean(np.square(e))))
    sigma = float(result.trust.adequacy.sigma)
    changes = {p.name: float(p.error) for p in result.parameters}
    moved = moved_links(result.nominal, result.trust.implausible)
    others = robots() if len(moved) >= 2 else {}
    causes: list[Cause | None] = [
        metres_tool(result.nominal.tool),
        tool_moved(result.nominal.tool, changes),
        another_robot(result.nominal, result.calibrated, result.trust.implausible, others),
    ]
    ordered = _in_row_order(result)
    if ordered is not None:
        causes.append(latency_cause(*ordered))
    runs = getattr(result, "segments", None)
    steps = None if runs is None else steps_sentence(runs)
    if steps is not None:
        causes.append(Cause("segments", steps))
    a = result.trust.adequacy
    if not a.explained:
        causes.append(Cause("unmodelled", f"the geometric model does not explain these data "
                                          f"(residual {a.ratio:.0f}x the stated accuracy): "
                                          "something it lacks moved the parameters"))  # fmt: skip
        causes.append(warming_cause(result))
    gain = getattr(result.trust, "positions", None)
    positions = None if gain is None else (gain.prior, gain.posterior)
    return judge(result.trust.implausible, tail(v.after, base, sigma), causes, positions)
