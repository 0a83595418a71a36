"""A simulated contact calibration end to end: simulate, analyse, identify, validate.

The contact counterpart of :mod:`robcal.study`: the true ER20-C10 (the paper's Table 2 errors)
touches three planes or seats a ball in two sockets 300 mm apart; the first half of the poses
identify, the second half validate. Prints nothing; returns a :class:`ContactStudy`.

The identified parameters are compared with the truth *as the chosen subset can express it*:
the fit of the same subset to the same poses' exact misfits (noise-free), which is what the
estimator is consistent for when parameters left out (the whole-robot frame, the scale held by
:func:`~robcal.problems.contact.scale_held`) have moved the truth onto the others.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.contact_simulation import ContactData, simulate_planes, simulate_sockets
from robcal.estimators import levenberg_marquardt
from robcal.estimators.map import maximum_a_posteriori
from robcal.identifiability import IdentifiabilityReport, analyze
from robcal.kinematics import tool_points
from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import RADIUS_NAME, Planes, fit_planes
from robcal.problems.contact import (
    ContactProblem,
    fixed_point_problem,
    label_indices,
    plane_problem,
    scale_held,
)
from robcal.robot import Robot, mdh_names
from robcal.simulation import SEED_ERRORS, NoiseModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactStudy:
    """One simulated contact calibration.

    Attributes
    ----------
    kind : {"planes", "sockets"}
    seed : int
    report : IdentifiabilityReport
    held : tuple of (str, str) or None
        The length held to fix the scale and why (planes always; sockets have a known distance).
    names : tuple of str
        The identified parameters.
    z : array (n_free,)
        ``(identified - truth in the subset) / std`` of each.
    fit_rms, validation_rms : float
        RMS reading on the identification and the validation poses (mm).
    before_rms : float
        RMS validation reading of the nominal robot with the start planes or points (mm).
    wall_s : float
        The fit's wall time (s).
    """

    kind: str
    seed: int
    report: IdentifiabilityReport
    held: tuple[str, str] | None
    names: tuple[str, ...]
    z: FloatArray
    fit_rms: float
    validation_rms: float
    before_rms: float
    wall_s: float


def _problem(nominal: Robot, data: ContactData, sigma: float) -> ContactProblem:
    if isinstance(data.truth, Planes):
        towards = np.asarray(data.truth.points) + 1000.0 * data.truth.unit_normals()
        start = fit_planes(tool_points(nominal, data.q), data.label, data.truth.labels,
                           data.truth.radius, sigma, towards)  # fmt: skip
        return plane_problem(nominal, data.q, data.labels, (), planes=start)
    assert isinstance(data.truth, FixedPoints)
    known = {(a, b): d for a, b, d in data.truth.distances}
    return fixed_point_problem(nominal, data.q, data.labels, (), distances=known, sigma=sigma)


def contact_candidates(problem: ContactProblem) -> list[str]:
    """Every MDH parameter, the tool point and the instrument's own (not the probe radius)."""
    own = problem.names[problem.chain.n_parameters :]
    tool = ["tool.x", "tool.y", "tool.z"]
    return mdh_names(problem.robot.n_joints) + tool + [n for n in own if n != RADIUS_NAME]


def run_contact_study(
    nominal: Robot,
    kind: str = "planes",
    seed: int = 0,
    n_poses: int = 300,
    noise: NoiseModel | None = None,
) -> ContactStudy:
    """Simulate ``n_poses`` contacts (the first half identify, the rest validate; the labels
    alternate) and calibrate.

    ``kind`` is ``"planes"`` (:func:`~robcal.contact_simulation.simulate_planes`, three planes)
    or ``"sockets"`` (:func:`~robcal.contact_simulation.simulate_sockets`, two sockets and
    their known distance); ``noise`` defaults to uniform +-0.02 mm.
    """
    noise = noise or NoiseModel("uniform", 0.02)
    rng = np.random.default_rng(seed)
    simulate = simulate_planes if kind == "planes" else simulate_sockets
    data = simulate(nominal, SEED_ERRORS, n_poses, rng, noise=noise)
    problem = _problem(nominal, data, noise.std)
    ident = np.arange(n_poses // 2)
    valid = np.arange(n_poses // 2, n_poses)
    sub = problem.subset(ident)
    candidates = contact_candidates(sub)
    held = scale_held(sub, candidates)
    if held is not None:
        candidates = [c for c in candidates if c != held[0]]
    report = analyze(sub, candidates)
    fit = sub.with_free(report.chosen)
    est = levenberg_marquardt(fit)
    signs = _signs(problem, data)
    exact = ContactProblem(nominal, sub.model, sub.q, sub.station, report.chosen,
                           (data.noise * signs)[ident].reshape(-1))  # fmt: skip
    truth = levenberg_marquardt(exact, x0=est.delta, with_covariance=False)
    z = (est.delta - truth.delta) / np.sqrt(np.diag(est.covariance))
    every = problem.with_free(report.chosen)
    k = problem.model.n_outputs
    val_rows = (valid[:, None] * k + np.arange(k)).reshape(-1)
    rms = float(np.sqrt(np.mean(every.residuals(est.delta)[val_rows] ** 2)))
    before = float(np.sqrt(np.mean(every.residuals(np.zeros(every.n_free))[val_rows] ** 2)))
    fit_rms = float(np.sqrt(np.mean(est.residuals**2)))
    return ContactStudy(kind, seed, report, held, report.chosen, np.asarray(z), fit_rms, rms,
                        before, est.wall_s)  # fmt: skip


def _signs(problem: ContactProblem, data: ContactData) -> FloatArray:
    """Each pose's true misfit as the start model reads it: a plane's normal may point the
    other way (shape of ``data.noise``)."""
    if not isinstance(data.truth, Planes):
        return np.ones_like(data.noise)
    assert isinstance(problem.model, Planes)
    agree = np.sign(np.sum(problem.model.unit_normals() * data.truth.unit_normals(), axis=1))
    return np.asarray(agree[data.label])


@dataclass(frozen=True)
class ContactFit:
    """A contact calibration of measured data (:func:`calibrate_contact`).

    Attributes
    ----------
    robot : Robot
        The calibrated robot.
    problem : ContactProblem
        The problem over the identified subset.
    report : IdentifiabilityReport
    held : tuple of (str, str) or None
        The length held to fix the scale, and why.
    delta, std : arrays (n_free,)
        The identified errors and their standard deviations (rad, mm).
    rms : float
        RMS reading at the estimate (mm).
    wall_s : float
        Analysis and fit (s).
    """

    robot: Robot
    problem: ContactProblem
    report: IdentifiabilityReport
    held: tuple[str, str] | None
    delta: FloatArray
    std: FloatArray
    rms: float
    wall_s: float


def calibrate_contact(problem: ContactProblem, prior: float | None = None) -> ContactFit:
    """Analyse :func:`contact_candidates` (the scale held when nothing fixes it) and fit the
    identifiable subset: Levenberg-Marquardt, or with ``prior`` the maximum a posteriori fit
    with every tolerance times ``prior`` (:func:`robcal.estimators.map.maximum_a_posteriori`,
    what ``robcal calibrate`` does by default)."""
    start = time.perf_counter()
    candidates = contact_candidates(problem)
    held = scale_held(problem, candidates)
    if held is not None:
        candidates = [c for c in candidates if c != held[0]]
    report = analyze(problem, candidates)
    fit = problem.with_free(report.chosen)
    if prior is None:
        est = levenberg_marquardt(fit)
    else:
        est = maximum_a_posteriori(fit, None, np.random.default_rng(0), factor=prior)[0]
    robot = fit.split(est.full)[0]
    rms = float(np.sqrt(np.mean(fit.residuals(est.delta) ** 2)))
    return ContactFit(robot, fit, report, held, est.delta, np.sqrt(np.diag(est.covariance)), rms,
                      time.perf_counter() - start)  # fmt: skip


def socket_spread(robot: Robot, q: FloatArray, labels: NDArray[np.str_] | list[str]) -> float:
    """Mean distance (mm) of the ball centres from their socket's mean: each socket's point
    re-identified as the mean of its poses (the figure the MUKCa tool reports)."""
    p = tool_points(robot, q)
    lab = np.asarray(labels)
    d = [np.linalg.norm(p[lab == g] - p[lab == g].mean(axis=0), axis=1) for g in np.unique(lab)]
    return float(np.mean(np.concatenate(d)))


@dataclass(frozen=True)
class PlanCheck:
    """A contact plan measured in simulation and calibrated (:func:`check_contact_plan`).

    Attributes
    ----------
    validation_rms : float
        RMS (mm) of what ``robcal calibrate``'s validation reports, at fresh noise-free contacts
        of the true robot: a touch's distance from its identified plane, or a seated ball
        centre's distance from its identified socket (the length of the 3-vector).
    position_rms : float
        RMS length (mm) of the calibrated tool point's error against the true robot's at those
        poses (no frame aligned: the paper's errors leave the base exact, but a length held to
        fix the size keeps its error).
    before_rms : float
        The validation RMS of the start: the nominal robot with the planes or sockets that
        best fit its planned contacts.
    """

    validation_rms: float
    position_rms: float
    before_rms: float


def check_contact_plan(
    nominal: Robot,
    errors: dict[str, float],
    instrument: str,
    fixture: Any,
    q: FloatArray,
    label: NDArray[np.intp],
    free: tuple[str, ...],
    constraints: Any,
    rng: np.random.Generator,
    noise: NoiseModel,
    n_validation: int = 500,
) -> PlanCheck:
    """Make a plan's contacts with the true robot (:func:`~robcal.contact_simulation.
    contacts_at`), build the problem ``robcal calibrate --instrument plane|fixed-point`` builds
    on them (:func:`robcal.pipeline.contact.contact_problem`: planes or sockets started from
    the nominal robot's), fit the plan's subset ``free`` by maximum a posteriori (its default),
    and validate at ``n_validation`` fresh contacts of the true robot drawn as the planner draws
    its candidates (:func:`robcal.planning.contact.contact_pool`)."""
    from robcal.contact_simulation import contacts_at
    from robcal.io.contact_file import ContactColumns, ContactDataset
    from robcal.pipeline.contact import contact_problem
    from robcal.planning.contact import contact_pool

    truth = fixture.model
    data = contacts_at(nominal, errors, q, label, truth, rng, noise)
    radius = truth.radius if isinstance(truth, Planes) else 0.0
    known = () if isinstance(truth, Planes) else truth.distances
    cols = ContactColumns(instrument, radius=radius, distances=known)
    labels = tuple(truth.labels[i] for i in label)
    ds = ContactDataset("plan", data.q, labels, np.arange(q.shape[0]) + 2, cols)
    problem = contact_problem(nominal, ds, (), truth.sigma)[0].with_free(free)
    est, _ = maximum_a_posteriori(problem, None, rng)
    fresh = contact_pool(data.true_robot, instrument, fixture, constraints, n_validation, rng)
    assert fresh.label is not None
    _, index = label_indices([truth.labels[i] for i in fresh.label], problem.model.labels)
    held = ContactProblem(nominal, problem.model, fresh.q, index, free)
    k = problem.model.n_outputs

    def rms(x: FloatArray) -> float:
        r = held.raw_residuals(problem.full(x), False)[0].reshape(-1, k)
        return float(np.sqrt(np.mean(np.sum(r**2, axis=1))))

    robot_hat = problem.split(problem.full(est.delta))[0]
    err = tool_points(robot_hat, fresh.q) - tool_points(data.true_robot, fresh.q)
    pos = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    return PlanCheck(rms(est.delta), pos, rms(np.zeros(problem.n_free)))
