"""Plan a mixed campaign: several instruments' poses chosen in one design.

``robcal plan --mix drawwire:30,ballbar:20`` plans each instrument's count of measurement units
(poses, pose-station pairs, ballbar pairs or contacts) from its own candidate pool, with rows
from the same problems a single-instrument plan builds (:func:`robcal.planning.plan.problem_at`),
but over one parameter set: what the instruments identify together (:func:`joint_subset`), so
that a robot parameter is one column whichever instrument reads it, and each instrument's own
parameters (anchors, tracker pose, planes) are columns of their own. The rows of every
instrument are stacked in one information matrix; the design starts from each instrument
planned alone (its own rows only) and then, instrument by instrument, re-chooses one
instrument's units by :func:`robcal.planning.design.select` with the other instruments' chosen
rows fixed, keeping a new choice only if it improves the joint criterion (and, for a contact
instrument, gives every plane or socket its poses and turn). So the joint design is never worse
by the criterion than the instruments planned separately and stacked, and each instrument's
rows are chosen knowing what the others already determine.

Nothing here prints or writes: :func:`robcal.report.mix_report.write_mix` writes a
:class:`MixPlan`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal import instruments
from robcal.assessment import determination, joint_usage, summary_sentence
from robcal.errors import InputError
from robcal.kinematics import tool_point_jacobian
from robcal.parameters import Parameter
from robcal.planning.candidates import Constraints, Pool, sample_pool
from robcal.planning.contact import check_design, check_poses, contact_pool
from robcal.planning.design import (
    WEAK_PRIOR,
    Design,
    check_criterion,
    criterion_value,
    information,
    select,
)
from robcal.planning.pairs import pair_pool
from robcal.planning.plan import (
    EVALUATION_POSES,
    HOLDOUT,
    INSTRUMENTS,
    RANDOM_DRAWS,
    Evaluation,
    Plan,
    Prediction,
    Rows,
    Setup,
    configurations,
    identifiable_subset,
    make_setup,
    measurable,
    problem_at,
)
from robcal.planning.request import MIN_CANDIDATES, PlanRequest
from robcal.robot import Robot

FloatArray = NDArray[np.float64]

#: Candidates of each instrument on which the mix's identifiable subset is analysed.
JOINT_PROBE = 600
#: Validation units below which a one-sided sign test cannot reach p < 0.05 (0.5^5 = 0.031).
SIGN_TEST_UNITS = 5
#: Rounds of instrument-by-instrument re-selection (a round that improves nothing stops early).
MIX_ROUNDS = 4


@dataclass(frozen=True)
class MixItem:
    """One instrument of a mix, the measurement units to plan for it, and the accuracy of one
    of its readings (mm; None: the instrument's documented sigma)."""

    instrument: str
    count: int
    sigma: float | None = None


def parse_mix(text: str) -> tuple[MixItem, ...]:
    """``--mix`` as items: ``NAME:COUNT`` or ``NAME:COUNT:SIGMA`` (mm) separated by commas,
    two or more instruments of :data:`~robcal.planning.plan.INSTRUMENTS` (aliases read as their
    names), each once."""
    form = "give --mix as NAME:COUNT[:SIGMA_MM],..., e.g. drawwire:30,ballbar:20:0.005"
    items: list[MixItem] = []
    for raw in text.split(","):
        name, sep, rest = raw.strip().partition(":")
        count, _, sigma_text = rest.partition(":")
        if not sep or not name.strip() or not count.strip() or ":" in sigma_text:
            raise InputError(f"--mix item {raw.strip()!r} is not NAME:COUNT[:SIGMA_MM]; {form}")
        try:
            rec = instruments.get(name.strip(), "--mix")
        except InputError as exc:
            hint = str(exc).partition("; ")[2].partition(" (known")[0]
            raise InputError(f"--mix: unknown instrument {name.strip()!r}"
                             + (f"; {hint}" if hint else "")
                             + f" (plannable: {', '.join(INSTRUMENTS)})") from None  # fmt: skip
        if rec.name not in INSTRUMENTS:
            raise InputError(f"--mix: {rec.name} is not planned yet; plan a mix of "
                             f"{', '.join(INSTRUMENTS)}")  # fmt: skip
        try:
            n = int(count.strip())
        except ValueError:
            n = 0
        if n < 1:
            raise InputError(f"--mix {rec.name}:{count.strip()}: the count must be a whole "
                             "number of at least 1")  # fmt: skip
        if any(i.instrument == rec.name for i in items):
            raise InputError(f"--mix names {rec.name} twice; give each instrument once")
        items.append(MixItem(rec.name, n, _sigma(rec.name, sigma_text)))
    if len(items) < 2:
        raise InputError(f"--mix plans two or more instruments; for one, use --instrument "
                         f"{items[0].instrument} --poses {items[0].count}")  # fmt: skip
    return tuple(items)


def _sigma(name: str, text: str) -> float | None:
    """A ``--mix`` item's sigma (mm), or None when not given."""
    if not text.strip():
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or not np.isfinite(value):
        raise InputError(f"--mix {name}: the sigma must be a positive number of mm, got "
                         f"{text.strip()!r}")  # fmt: skip
    return value


class _Part:
    """One instrument of the mix: its pool, its own identifiable subset and rows, and its rows
    over the mix's shared parameters (:meth:`join`)."""

    def __init__(
        self,
        robot: Robot,
        setup: Setup,
        count: int,
        constraints: Constraints,
        n_candidates: int,
        extras: Sequence[str],
        tolerance: str,
        rng: np.random.Generator,
    ) -> None:
        self.robot, self.setup, self.count, self.tolerance = robot, setup, count, tolerance
        self.constraints = constraints
        self.pool = _pool(robot, setup, count, constraints, n_candidates, rng)
        probe = min(self.pool.q.shape[0], 2000)
        idx = rng.choice(self.pool.q.shape[0], probe, replace=False)
        st = (np.arange(probe, dtype=np.intp) % len(setup.labels) if self.pool.label is None
              else self.pool.label[idx])  # fmt: skip
        self.own_free, self.own_eliminated = identifiable_subset(robot, setup, self.pool.q[idx],
                                                                 st, extras)  # fmt: skip
        self.probe_q, self.probe_station = self.pool.q[idx[:JOINT_PROBE]], st[:JOINT_PROBE]
        self.units = measurable(self.pool, setup, constraints)
        if self.units.pose.size < count:
            raise InputError(f"--mix {setup.instrument}:{count}: only {self.units.pose.size} "
                             "candidates are measurable within the constraints; widen them "
                             "or raise --candidates")  # fmt: skip
        n_eval = min(EVALUATION_POSES, self.pool.q.shape[0])
        pick = rng.choice(self.pool.q.shape[0], n_eval, replace=False)
        self.eval_q = self.pool.q[pick]
        self.eval_label = None if self.pool.label is None else self.pool.label[pick]
        own = Rows(robot, setup, self.own_free, tolerance)
        self.own_rows = own
        self.own_blocks = own.blocks(self.pool.q[self.units.pose], self.units.station)
        self.own_evaluation = Evaluation(own, self.eval_q, len(setup.labels), self.eval_label)

    def valid(self, chosen: NDArray[np.intp]) -> bool:
        """A contact design gives every plane or socket its poses and turn
        (:func:`~robcal.planning.contact.check_design`); any other design is valid."""
        if self.setup.fixture is None:
            return True
        try:
            check_design(self.robot, self.setup.fixture, self.pool.q[self.units.pose[chosen]],
                         self.units.station[chosen])  # fmt: skip
        except InputError:
            return False
        return True

    def names(self) -> set[str]:
        """Every parameter this instrument's problem has (robot, joint blocks, its own)."""
        width = 2 * self.robot.n_joints if self.setup.pairs else self.robot.n_joints
        probe = problem_at(self.robot, self.setup, np.zeros((1, width)),
                           np.zeros(1, dtype=np.intp), ("alpha[0]",))  # fmt: skip
        return {r.name for r in probe.space.records}

    def join(self, union: Sequence[str]) -> None:
        """Rows over the mix's parameters ``union`` that this instrument's problem has."""
        have = self.names()
        self.free = tuple(n for n in union if n in have)
        self.cols = np.array([union.index(n) for n in self.free], dtype=np.intp)
        self.rows = Rows(self.robot, self.setup, self.free, self.tolerance)
        self.blocks = self.rows.blocks(self.pool.q[self.units.pose], self.units.station)
        self.evaluation = Evaluation(self.rows, self.eval_q, len(self.setup.labels),
                                     self.eval_label)  # fmt: skip


def _pool(
    robot: Robot,
    setup: Setup,
    count: int,
    constraints: Constraints,
    n_candidates: int,
    rng: np.random.Generator,
) -> Pool:
    """An instrument's candidate pool, as :func:`~robcal.planning.plan.plan_campaign` draws it."""
    if setup.fixture is not None:
        check_poses(setup.instrument, setup.fixture, count)
        return contact_pool(robot, setup.instrument, setup.fixture, constraints, n_candidates, rng)
    pool = sample_pool(robot, constraints, n_candidates, rng)
    if setup.pairs:
        assert setup.bar_length is not None
        pool = pair_pool(robot, constraints, pool, setup.bar_length, rng)
    return pool


def _embed(blocks: FloatArray, cols: NDArray[np.intp], p: int, k: int) -> FloatArray:
    """Blocks (n, k_i, p_i) as (n, k, p): their columns at ``cols``, zero rows below."""
    out = np.zeros((blocks.shape[0], k, p))
    out[:, : blocks.shape[1], cols] = blocks
    return out


@dataclass(frozen=True)
class MixPlan:
    """A planned mixed campaign.

    Attributes
    ----------
    robot : Robot
    criterion : str
    free : tuple of str
        The mix's parameters (what the instruments identify together, :func:`joint_subset`).
    records : tuple of Parameter
        Their records, in that order.
    parts : tuple of Plan
        One single-instrument :class:`~robcal.planning.plan.Plan` per instrument, in the order
        of ``--mix``: its units, and its prediction (``planned``, ``random``) under the joint
        design (every instrument's rows in one information matrix).
    alone : tuple of Prediction
        Each instrument planned alone with the same count (its own parameters and rows only),
        as ``robcal plan --instrument`` predicts it.
    joint, separate, random : dict of str to Prediction
        Per instrument, the prediction of the joint design, of the separately planned designs
        stacked into one fit, and of random units (median of
        :data:`~robcal.planning.plan.RANDOM_DRAWS` draws).
    joint_value, separate_value : float
        The criterion of the joint design and of the stacked separate designs.
    rounds : int
        Re-selection rounds run.
    """

    robot: Robot
    criterion: str
    free: tuple[str, ...]
    records: tuple[Parameter, ...]
    parts: tuple[Plan, ...]
    alone: tuple[Prediction, ...]
    joint: dict[str, Prediction]
    separate: dict[str, Prediction]
    random: dict[str, Prediction]
    joint_value: float
    separate_value: float
    rounds: int


def joint_subset(
    robot: Robot, parts: Sequence[_Part]
) -> tuple[tuple[str, ...], list[tuple[str, str]]]:
    """What the instruments identify together, as ``robcal calibrate --campaign`` analyses
    it: every parameter any instrument's own analysis considered (its subset and what it
    eliminated), analysed on one :class:`~robcal.problems.CombinedProblem` of every
    instrument's probe poses, each weighted by its sigma; the eliminated with the reason."""
    from robcal.identifiability import analyze
    from robcal.problems import CombinedProblem

    considered: list[str] = []
    for part in parts:
        for name in (*part.own_free, *(n for n, _ in part.own_eliminated)):
            if name not in considered:
                considered.append(name)
    problems = []
    for part in parts:
        have = part.names()
        names = tuple(n for n in considered if n in have)
        problems.append(problem_at(robot, part.setup, part.probe_q, part.probe_station, names))
    combined = CombinedProblem(problems, [p.setup.sigma for p in parts], considered)
    report = analyze(combined)
    return report.chosen, [(e.name, e.reason) for e in report.eliminated]


class _Mix:
    """The parts over their shared parameters: the joint blocks, prior and evaluation."""

    def __init__(self, robot: Robot, parts: list[_Part], criterion: str) -> None:
        self.robot, self.parts, self.criterion = robot, parts, criterion
        chosen, self.eliminated = joint_subset(robot, parts)
        union = list(chosen)
        for part in parts:
            part.join(union)
        self.free = tuple(union)
        by_name: dict[str, Parameter] = {}
        for part in parts:
            for name, rec in zip(part.free, part.rows.records, strict=True):
                by_name.setdefault(name, rec)
        self.records = tuple(by_name[n] for n in union)
        self.scale = np.array([r.scale for r in self.records])
        self.prior = np.diag([1.0 if r.tolerance is not None else WEAK_PRIOR
                              for r in self.records])  # fmt: skip
        p, k = len(union), max(part.blocks.shape[1] for part in parts)
        self.G = [_embed(part.blocks, part.cols, p, k) for part in parts]
        self.reads = [_embed(part.evaluation.readings, part.cols, p,
                             part.evaluation.readings.shape[1]) for part in parts]  # fmt: skip
        names = [r.name for r in robot.parameters()]
        robot_cols = [(j, names.index(n)) for j, n in enumerate(union) if n in names]
        self.positions = []
        for part in parts:
            _, J = tool_point_jacobian(robot, part.eval_q[:, : robot.n_joints])
            pos = np.zeros((J.shape[0], 3, p))
            for j, i in robot_cols:
                pos[:, :, j] = J[:, :, i] * self.scale[j]
            self.positions.append(pos)

    def targets(self) -> FloatArray | None:
        """The I criterion's rows: every part's evaluation tool points."""
        return np.concatenate(self.positions) if self.criterion == "I" else None

    def stacked(self, chosen: Sequence[NDArray[np.intp]], skip: int | None = None) -> FloatArray:
        """The chosen blocks of every part (but ``skip``), stacked."""
        return np.concatenate([G[c] for i, (G, c) in enumerate(zip(self.G, chosen, strict=True))
                               if i != skip])  # fmt: skip

    def value(self, chosen: Sequence[NDArray[np.intp]]) -> float:
        """The joint criterion of a design."""
        B = self.stacked(chosen)
        return criterion_value(self.criterion, information(B, self.prior), self.targets(), B)

    def design(self, start: list[NDArray[np.intp]]) -> tuple[list[NDArray[np.intp]], float, int]:
        """Re-choose each part's units given the others', while the joint criterion improves."""
        chosen = list(start)
        value = self.value(chosen)
        rounds = 0
        while rounds < MIX_ROUNDS:
            rounds += 1
            improved = False
            for i, part in enumerate(self.parts):
                d = select(self.G[i], part.count, self.criterion, prior=self.prior,
                           fixed=self.stacked(chosen, skip=i), targets=self.targets())  # fmt: skip
                better = d.value < value if self.criterion == "I" else d.value > value
                if (
                    better
                    and abs(d.value - value) > 1e-9 * (1.0 + abs(value))
                    and part.valid(d.chosen)
                ):
                    chosen[i], value, improved = d.chosen, d.value, True
            if not improved:
                break
        return chosen, value, rounds

    def predict(self, chosen: Sequence[NDArray[np.intp]]) -> dict[str, Prediction]:
        """Each part's prediction under the joint fit of ``chosen``: its readings' validation
        RMS, the tool point's error RMS at its evaluation poses, its parameters' std."""
        B = self.stacked(chosen)
        M = information(B, self.prior)
        C = np.linalg.solve(M, np.eye(M.shape[0]))
        C = 0.5 * (C + C.T)
        std = np.sqrt(np.maximum(np.diag(C), 0.0)) * self.scale
        crit = {c: criterion_value(c, M, blocks=B) for c in ("D", "E", "O1")}
        out = {}
        for part, reads, pos, c in zip(self.parts, self.reads, self.positions, chosen,
                                       strict=True):  # fmt: skip
            v = np.einsum("nkp,pq,nkq->nk", reads, C, reads)
            if part.evaluation.per_pose:  # a socket's error is the length of its 3-vector
                v = np.sum(v, axis=1, keepdims=True)
            e = np.einsum("nkp,pq,nkq->n", pos, C, pos)
            s = std[part.cols]
            out[part.setup.instrument] = Prediction(
                int(c.size), {**crit, "I": float(np.mean(e))}, float(np.sqrt(np.mean(v))),
                float(np.sqrt(np.mean(e))), s, determination(list(part.rows.records), s),
            )  # fmt: skip
        return out

    def random(self, rng: np.random.Generator) -> dict[str, Prediction]:
        """Median (by the first part's validation RMS) of random designs of the same counts."""
        draws = []
        for _ in range(RANDOM_DRAWS):
            chosen = [rng.choice(G.shape[0], part.count, replace=False)
                      for G, part in zip(self.G, self.parts, strict=True)]  # fmt: skip
            draws.append(self.predict(chosen))
        first = self.parts[0].setup.instrument
        draws.sort(key=lambda d: d[first].validation_rms)
        return draws[len(draws) // 2]


def plan_mix(
    robot: Robot,
    items: Sequence[MixItem],
    constraints: Constraints,
    rng: np.random.Generator,
    criterion: str = "D",
    n_candidates: int | None = None,
    extras: Sequence[str] = (),
    tolerance: str = "",
    setups: dict[str, Setup] | None = None,
) -> MixPlan:
    """Plan ``items`` (each instrument's count) for ``robot`` in one joint design.

    Parameters
    ----------
    robot : Robot
        The nominal robot (tolerances from its file).
    items : sequence of MixItem
        :func:`parse_mix`'s.
    constraints : Constraints
    rng : numpy.random.Generator
        Every pool, the evaluation poses and the random baseline draw from it.
    criterion : {"D", "E", "O1", "I"}
    n_candidates : int, optional
        Candidates per instrument (default 20,000, contacts 3,000).
    extras, tolerance
        As for ``robcal calibrate``.
    setups : dict of str to Setup, optional
        An instrument's set-up (:func:`~robcal.planning.plan.make_setup`), by name; default
        its :func:`make_setup` defaults.
    """
    from robcal.planning.contact import CONTACT_CANDIDATES

    c = check_criterion(criterion)
    parts = []
    for item in items:
        setup = (setups or {}).get(item.instrument) or make_setup(
            robot, item.instrument, item.sigma
        )
        pool_n = n_candidates or (CONTACT_CANDIDATES if setup.fixture is not None else 20000)
        parts.append(_Part(robot, setup, item.count, constraints, pool_n, extras, tolerance, rng))
    mix = _Mix(robot, parts, c)
    start = []  # each instrument planned alone: its own rows and parameters only
    for part in parts:
        targets = part.own_evaluation.positions if c == "I" else None
        start.append(select(part.own_blocks, part.count, c, prior=part.own_rows.prior,
                            targets=targets).chosen)  # fmt: skip
    alone = tuple(part.own_evaluation.predict(part.own_blocks[s])
                  for part, s in zip(parts, start, strict=True))  # fmt: skip
    chosen, value, rounds = mix.design(start)
    joint = mix.predict(chosen)
    random = mix.random(rng)
    plans = tuple(_part_plan(robot, mix, part, ch, joint, random, value)
                  for part, ch in zip(parts, chosen, strict=True))  # fmt: skip
    return MixPlan(robot, c, mix.free, mix.records, plans, alone, joint, mix.predict(start),
                   random, value, mix.value(start), rounds)  # fmt: skip


def _part_plan(
    robot: Robot,
    mix: _Mix,
    part: _Part,
    chosen: NDArray[np.intp],
    joint: dict[str, Prediction],
    random: dict[str, Prediction],
    value: float,
) -> Plan:
    """One instrument's :class:`Plan` in the joint design (written as a single plan is)."""
    name = part.setup.instrument
    pose = part.units.pose[chosen]
    q = part.pool.q[pose]
    if part.setup.fixture is not None:
        check_design(robot, part.setup.fixture, q, part.units.station[chosen])
    planned = joint[name]
    have = part.names()
    eliminated = [(n, why) for n, why in mix.eliminated if n in have]
    sentence = summary_sentence(joint_usage(configurations(robot, q), robot), planned.found,
                                what="plan")  # fmt: skip
    k = max(1, part.blocks.shape[1])
    design = Design(chosen, mix.criterion, value, 0, np.zeros((0, 0)))
    warnings = []
    if part.count * k < len(part.own_free):
        warnings.append(f"{part.count} {name} units give {part.count * k} readings for the "
                        f"{len(part.own_free)} parameters it identifies alone: calibrate the "
                        "parts together (robcal calibrate --campaign), not this part "
                        "alone")  # fmt: skip
    held = int(np.ceil(HOLDOUT * part.count))
    if held < SIGN_TEST_UNITS:
        warnings.append(f"robcal calibrate --campaign's default {HOLDOUT:.0%} hold-out validates "
                        f"on {held} of the {part.count} {name} units, too few for its sign test "
                        "to show a gain: plan more, or validate with --kfold 5")  # fmt: skip
    return Plan(
        robot, part.setup, mix.criterion, q, part.units.station[chosen], part.pool.points[pose],
        part.free, eliminated, design, planned, random[name], [], part.constraints, part.pool,
        int(part.units.pose.size), sentence, None, warnings, None, tuple(part.rows.records),
    )  # fmt: skip


def run_mix(robot: Robot, request: PlanRequest, mix: str) -> MixPlan:
    """The mixed plan ``--mix`` (``mix``) and ``request``'s other options ask for: the
    constraints, criterion, candidates, extras, tolerance and seed as for one instrument; the
    draw-wire options (``--anchor``, ``--stations``) for the draw-wire part, ``--bar-length``
    for the ballbar's, ``--planes``/``--probe-radius`` and ``--points`` for the contact parts;
    each instrument's documented sigma."""
    items = parse_mix(mix)
    names = [i.instrument for i in items]
    r = request
    refused = [opt for opt, on in (("--audit", r.audit is not None),
                                   ("--anchor-region", r.anchor_region is not None),
                                   ("--sigma", r.sigma is not None)) if on]  # fmt: skip
    if refused:
        raise InputError(f"{', '.join(refused)}: not with --mix (a mix is planned anew, with "
                         "fixed anchors; give a sigma per instrument as NAME:COUNT:SIGMA_MM); "
                         "drop it")  # fmt: skip
    if r.candidates is not None and r.candidates < MIN_CANDIDATES:
        raise InputError(f"--candidates must be at least {MIN_CANDIDATES}, got {r.candidates}")
    for opt, given, wanted in (("--anchor", r.anchors is not None, "drawwire"),
                               ("--stations", r.stations != 1, "drawwire"),
                               ("--cable", r.constraints.cable is not None, "drawwire"),
                               ("--bar-length", r.bar_length is not None, "ballbar"),
                               ("--planes", r.planes is not None, "plane"),
                               ("--probe-radius", r.probe_radius is not None, "plane"),
                               ("--points", r.points is not None, "fixed-point")):  # fmt: skip
        if given and wanted not in names:
            raise InputError(f"{opt} applies to the {wanted} part; --mix has none")
    n_st = len(r.anchors) if r.anchors is not None else r.stations
    if r.anchors is not None and r.stations not in (1, n_st):
        raise InputError(f"--stations {r.stations} but {n_st} anchor(s) in --anchor")
    setups = {}
    for item in items:
        name, sig = item.instrument, item.sigma
        if name == "drawwire":
            setups[name] = make_setup(robot, name, sig, anchors=r.anchors, stations=n_st)
        elif name == "ballbar":
            setups[name] = make_setup(robot, name, sig, bar_length=r.bar_length)
        elif name in ("plane", "fixed-point"):
            count = r.planes if name == "plane" else r.points
            setups[name] = make_setup(robot, name, sig, count=count, radius=r.probe_radius)
        else:
            setups[name] = make_setup(robot, name, sig)
    return plan_mix(robot, items, r.constraints, np.random.default_rng(r.seed), r.criterion,
                    r.candidates, r.extras, r.tolerance, setups)  # fmt: skip
