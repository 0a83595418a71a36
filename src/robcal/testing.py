"""The conformance checks every shipped measurement model and problem passes, for your own.

A new instrument (a :class:`~robcal.problems.protocols.MeasurementModel`) or problem (built on
:class:`~robcal.problems.base.ProblemBase`, with a new joint block or not) is checked the way
robcal's own are (``tests/test_conformance.py`` calls these)::

    from robcal.testing import check_model, check_problem

    check_model(MyModel(...), index, points)   # points (n, 3) mm; index: stations or pairs
    check_problem(my_problem)                  # every parameter free that has an effect

Each check raises ``AssertionError`` naming what failed: the analytic Jacobians against central
differences, batched readings and residuals against a loop of single ones, records against the
vector, units against their kind, the free-set and split round trips, the noise variance against
the weighting.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from robcal.parameters import KIND_UNITS, ParameterSpace
from robcal.problems.protocols import CalibrationProblem, MeasurementModel

#: Central-difference steps by parameter kind (internal units).
STEPS = {"angle": 1e-7, "scale": 1e-7, "compliance": 1e-9, "per_length": 1e-9}
#: The spread of the random errors a problem's Jacobian is checked at, by kind: a compliance of
#: 1e-6 rad/(N m) bends a joint by 1e-4 rad under 100 N m.
SPREAD = {"length": 0.05, "compliance": 1e-6, "per_length": 1e-6}


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise AssertionError(what)


def _pairs(model: Any) -> bool:
    return getattr(model, "instrument", "") == "ballbar"


# --- measurement models ------------------------------------------------------------------------


def model_is_a_measurement_model(model: Any, index: Any, points: Any) -> None:
    """The protocol's members, its words and a positive sigma."""
    _require(isinstance(model, MeasurementModel), f"{model!r} is no MeasurementModel")
    _require(bool(model.instrument and model.frame_note), "instrument and frame_note are words")
    _require(model.sigma > 0, "sigma must be positive")


def model_records_match_its_vector(model: Any, index: Any, points: Any) -> None:
    """Records' nominals are the vector; ``with_vector`` round-trips."""
    v = model.to_vector()
    np.testing.assert_array_equal([r.nominal for r in model.parameters()], v)
    np.testing.assert_array_equal(model.with_vector(v).to_vector(), v)
    np.testing.assert_array_equal(model.with_vector(v + 0.25).to_vector(), v + 0.25)


def model_predict_equals_its_jacobians_readings(model: Any, index: Any, points: Any) -> None:
    """``predict`` and the readings of ``jacobians`` are the same numbers."""
    readings, _, _ = model.jacobians(points, index)
    np.testing.assert_array_equal(model.predict(points, index), readings)


def model_point_jacobian_matches_central_differences(model: Any, index: Any, points: Any) -> None:
    """d reading / d point against central differences (for pairs: by the first point)."""
    _, d_point, _ = model.jacobians(points, index)
    h = 1e-4
    for c in range(3):
        e = np.zeros(3)
        e[c] = h
        if _pairs(model):
            fd = np.empty(len(index))
            for r, (i, _) in enumerate(np.asarray(index)):
                plus, minus = points.copy(), points.copy()
                plus[i] += e
                minus[i] -= e
                fd[r] = (model.predict(plus, index)[r] - model.predict(minus, index)[r]) / (2 * h)
        else:
            fd = (model.predict(points + e, index) - model.predict(points - e, index)) / (2 * h)
        np.testing.assert_allclose(d_point[:, c], fd, rtol=1e-7, atol=1e-9)


def model_own_jacobian_matches_central_differences(model: Any, index: Any, points: Any) -> None:
    """d reading / d own parameters against central differences."""
    _, _, d_own = model.jacobians(points, index)
    v = model.to_vector()
    for k, rec in enumerate(model.parameters()):
        h = 1e-7 if rec.kind in ("angle", "scale") else 1e-4
        e = np.zeros(v.size)
        e[k] = h
        fd = (model.with_vector(v + e).predict(points, index)
              - model.with_vector(v - e).predict(points, index)) / (2 * h)  # fmt: skip
        np.testing.assert_allclose(d_own[:, k], fd, rtol=1e-6, atol=1e-6, err_msg=rec.name)


def predict_many_equals_a_loop_of_predict(model: Any, index: Any, points: Any) -> None:
    """``predict_many`` (many parameter sets and point sets) against a loop (not for pairs:
    their problem batches them)."""
    if _pairs(model):
        return
    rng = np.random.default_rng(5)
    lengths = np.where([r.kind == "length" for r in model.parameters()], 1.0, 1e-3)
    sets = model.to_vector() + rng.normal(0, 1.0, (3, model.to_vector().size)) * lengths
    shifted = points[None] + rng.normal(0, 2.0, (3, *points.shape))
    station = np.zeros(points.shape[0], dtype=np.intp) if index is None else index
    batch = model.predict_many(shifted, sets, station)
    loop = np.stack([model.with_vector(s).predict(p, index)
                     for s, p in zip(sets, shifted, strict=True)])  # fmt: skip
    np.testing.assert_allclose(batch, loop, rtol=1e-12, atol=1e-9)


MODEL_CHECKS: dict[str, Callable[[Any, Any, Any], None]] = {
    f.__name__: f
    for f in (
        model_is_a_measurement_model,
        model_records_match_its_vector,
        model_predict_equals_its_jacobians_readings,
        model_point_jacobian_matches_central_differences,
        model_own_jacobian_matches_central_differences,
        predict_many_equals_a_loop_of_predict,
    )
}


def check_model(model: Any, index: Any, points: Any) -> None:
    """Every model check on ``model`` at tool points ``points`` (n, 3) mm, ``index`` its
    stations (or None) or, for a pair model, its pairs (m, 2)."""
    for check in MODEL_CHECKS.values():
        check(model, index, np.asarray(points, dtype=np.float64))


# --- problems ----------------------------------------------------------------------------------


def problem_is_a_calibration_problem(problem: Any) -> None:
    """The protocol's members, a parameter space and its words."""
    _require(isinstance(problem, CalibrationProblem), f"{problem!r} is no CalibrationProblem")
    _require(isinstance(problem.space, ParameterSpace), "space is a ParameterSpace")
    _require(bool(problem.instrument and problem.frame_note), "instrument and frame_note")


def every_record_has_the_unit_of_its_kind_and_a_known_block(problem: Any) -> None:
    """Each record's unit is its kind's, its display unit the documented one, units and x_ref
    follow the records."""
    for rec in problem.space.records:
        _require(rec.unit == KIND_UNITS[rec.kind], f"{rec.name}: unit {rec.unit}")
        _require(isinstance(rec.preference, int) and bool(rec.block), f"{rec.name}: block")
        shown = {
            "angle": "deg",
            "compliance": "deg/(kN m)",
            "per_length": "1/mm",
            "time": "ms",
            "expansion": "um/(m K)",
        }.get(rec.kind, rec.unit)
        _require(rec.display_unit == shown, f"{rec.name}: display unit {rec.display_unit}")
    _require(list(problem.units) == [r.unit for r in problem.space.records], "units")
    np.testing.assert_array_equal(problem.x_ref, [r.nominal for r in problem.space.records])


def problem_jacobian_matches_central_differences(problem: Any) -> None:
    """The Jacobian of the residuals against central differences at random errors."""
    rng = np.random.default_rng(7)
    kinds = [r.kind for r in problem.space.free_records]
    delta = np.array([rng.normal(0, SPREAD.get(k, 1e-4)) for k in kinds])
    J = problem.jacobian(delta)
    _require(J.shape == (problem.n_measurements, problem.n_free), f"Jacobian shape {J.shape}")
    fd = np.empty_like(J)
    for k, kind in enumerate(kinds):
        e = np.zeros(problem.n_free)
        e[k] = STEPS.get(kind, 1e-4)
        fd[:, k] = (problem.residuals(delta + e) - problem.residuals(delta - e)) / (2 * e[k])
    scale = np.maximum(np.abs(J).max(axis=0), 1e-3 * np.abs(J).max())
    rel = np.abs(J - fd).max(axis=0) / scale
    _require(rel.max() < 1e-5, f"Jacobian column {problem.free[int(np.argmax(rel))]}")


def residuals_and_jacobian_agree_with_the_separate_calls(problem: Any) -> None:
    """``residuals_and_jacobian`` is ``residuals`` and ``jacobian`` to the bit."""
    delta = np.random.default_rng(8).normal(0, 1e-5, problem.n_free)
    r, J = problem.residuals_and_jacobian(delta)
    _require(r.shape == (problem.n_measurements,), f"residual shape {r.shape}")
    np.testing.assert_array_equal(r, problem.residuals(delta))
    np.testing.assert_array_equal(J, problem.jacobian(delta))


def with_free_reordered_maps_the_same_errors(problem: Any) -> None:
    """A reordered free set maps the same errors to the same residuals; the original stays."""
    rng = np.random.default_rng(9)
    delta = rng.normal(0, 1e-5, problem.n_free)
    order = rng.permutation(problem.n_free)
    shuffled = problem.with_free([problem.free[i] for i in order])
    _require(shuffled.free == tuple(problem.free[i] for i in order), "with_free order")
    np.testing.assert_array_equal(shuffled.full(delta[order]), problem.full(delta))
    np.testing.assert_allclose(shuffled.residuals(delta[order]), problem.residuals(delta))
    np.testing.assert_allclose(shuffled.jacobian(delta[order]), problem.jacobian(delta)[:, order])
    _require(problem.with_free(problem.free).free == problem.free, "the original is untouched")


def split_round_trip(problem: Any) -> None:
    """``split`` gives the robot of the vector's robot part and the joint blocks' values."""
    delta = np.random.default_rng(10).normal(0, 1e-5, problem.n_free)
    full = problem.full(delta)
    robot, _ = problem.split(full)
    k = robot.n_parameters
    np.testing.assert_array_equal(robot.to_vector(), full[:k])
    _require(robot.parameter_names() == list(problem.names[:k]), "robot parameter names")
    _, blocks = problem.chain.split(full[: problem.chain.n_parameters])
    values = [v for b in blocks for v in b.to_vector()]
    np.testing.assert_array_equal(values, full[k : problem.chain.n_parameters])


def batched_residuals_equal_a_loop_of_single_ones(problem: Any) -> None:
    """``residuals_many(deltas)(rows)`` against a loop of ``residuals``."""
    rng = np.random.default_rng(11)
    deltas = rng.normal(0, 1e-4, (4, problem.n_free))
    rows = rng.choice(problem.n_measurements, size=min(9, problem.n_measurements), replace=False)
    batch = problem.residuals_many(deltas)(rows)
    _require(batch.shape == (4, rows.size), f"batched shape {batch.shape}")
    loop = np.stack([problem.residuals(d)[rows] for d in deltas])
    np.testing.assert_allclose(batch, loop, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(problem.residuals_many(deltas)(None), np.stack(
        [problem.residuals(d) for d in deltas]), rtol=1e-10, atol=1e-9)  # fmt: skip


def noise_variance_follows_the_weighting(problem: Any) -> None:
    """Weighted: variance 1 and residuals the raw ones over sigma; else the mean sigma^2."""
    sigma = problem.reading_sigma
    _require(sigma.shape == (problem.n_measurements,) and bool(np.all(sigma > 0)), "sigmas")
    if problem.weighted:
        _require(problem.noise_variance == 1.0, "a weighted problem's noise variance is 1")
        raw, _ = problem.raw_residuals(problem.full(), False)
        np.testing.assert_allclose(problem.residuals(np.zeros(problem.n_free)), raw / sigma)
    else:
        np.testing.assert_allclose(problem.noise_variance, float(np.mean(sigma**2)), rtol=1e-6)


PROBLEM_CHECKS: dict[str, Callable[[Any], None]] = {
    f.__name__: f
    for f in (
        problem_is_a_calibration_problem,
        every_record_has_the_unit_of_its_kind_and_a_known_block,
        problem_jacobian_matches_central_differences,
        residuals_and_jacobian_agree_with_the_separate_calls,
        with_free_reordered_maps_the_same_errors,
        split_round_trip,
        batched_residuals_equal_a_loop_of_single_ones,
        noise_variance_follows_the_weighting,
    )
}


def check_problem(problem: Any) -> None:
    """Every problem check on ``problem`` (free what has an effect: ``problem.with_free``)."""
    for check in PROBLEM_CHECKS.values():
        check(problem)
