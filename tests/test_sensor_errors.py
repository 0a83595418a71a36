"""Draw-wire sensor errors beyond the geometry: a quadratic reading term (``sensor.quad``) and a
guide pulley that swivels about a fixed axis (``sensor.radius``, ``axis``).

The pulley's length is checked against a construction of its own (the tangent points from the
tool point to the pulley circle), a zero radius and a zero quadratic term against today's
reading bit for bit, and the seed's scenario (ER20-C10, Table 2 errors, robcal's default anchor,
+-0.02 mm uniform noise, 200 poses) against what the LM and MAP fits recover with and without
``--extras pulley,sensor-poly``, from Python and from the command line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from robcal.calibration import candidates, parse_extras, station_candidates
from robcal.cli import app
from robcal.errors import InputError
from robcal.estimators.lm import levenberg_marquardt
from robcal.estimators.map import maximum_a_posteriori
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.measurements import DistanceStations, PointDistance, fit_anchor
from robcal.measurements.point_distance import pulley_cable
from robcal.problems import Problem
from robcal.robot import Robot
from robcal.simulation import (
    DEFAULT_ANCHOR,
    SEED_ERRORS,
    SEED_JOINT_RANGES_DEG,
    SEED_SUBSET,
    NoiseModel,
    sample_configurations,
    simulate_at_poses,
    simulate_stations,
)

RUN = CliRunner()
RADIUS = 15.0  # mm
QUAD = 1e-5  # 1/mm
NOISE = NoiseModel("uniform", 0.02)
EXTRAS = ("pulley", "sensor-poly")
SENSOR = ("sensor.radius", "sensor.quad")


# --- the model ---------------------------------------------------------------------------------
def _constructed_length(p: np.ndarray, anchor: np.ndarray, axis: np.ndarray, r: float) -> float:
    """The cable over the pulley, built from the tangent points of ``p`` to the pulley circle.

    The pulley plane holds ``axis`` and ``p``; its centre is ``C = A + r w``; a point of the
    circle at wrap angle ``a`` from ``A`` is ``C + r (sin a e - cos a w)`` and the cable runs
    along ``cos a e + sin a w`` there. Of the two tangent points the one whose cable runs
    towards ``p`` is taken, and the length is the arc from ``A`` plus the straight part.
    """
    e = axis / np.linalg.norm(axis)
    d = p - anchor
    w = d - (d @ e) * e
    w /= np.linalg.norm(w)
    c = anchor + r * w
    q = p - c
    D = float(np.linalg.norm(q))
    u = q / D
    n = np.cross(np.cross(e, w), u)  # in the pulley plane, perpendicular to u
    for sign in (1.0, -1.0):
        t_point = c + r * (r / D * u + sign * np.sqrt(1.0 - (r / D) ** 2) * n)
        radial = (t_point - c) / r
        a = np.arctan2(radial @ e, -(radial @ w)) % (2.0 * np.pi)
        travel = np.cos(a) * e + np.sin(a) * w
        if (p - t_point) @ travel > 0.0:
            return float(r * a + np.linalg.norm(p - t_point))
    raise AssertionError("no tangent point runs towards the tool point")


@pytest.mark.parametrize("axis", [(0.0, 0.0, 1.0), (0.3, -0.2, 1.0), (1.0, 0.5, 0.0)])
def test_the_pulley_length_matches_a_tangent_construction(axis: tuple[float, float, float]) -> None:
    rng = np.random.default_rng(0)
    anchor = np.array([1645.0, 950.0, 300.0])
    points = anchor + rng.normal(0.0, 900.0, (40, 3))
    for r in (3.0, 15.0, 40.0):
        sensor = PointDistance(tuple(anchor), radius=r, axis=axis)
        expected = [_constructed_length(p, anchor, np.array(axis), r) for p in points]
        np.testing.assert_allclose(sensor.predict(points), expected, rtol=1e-12)
        # the cable is longer than the straight line, by less than a full turn of the pulley
        straight = np.linalg.norm(points - anchor, axis=1)
        assert np.all(sensor.predict(points) > straight - 1e-9)
        assert np.all(sensor.predict(points) < straight + 2.0 * np.pi * r)


def test_the_derivatives_are_the_cable_direction_and_phi_minus_sin_phi() -> None:
    rng = np.random.default_rng(1)
    anchor = np.array([200.0, -100.0, 50.0])
    points = anchor + rng.normal(0.0, 700.0, (30, 3))
    axis = np.array([0.0, 0.0, 1.0])
    L, t, d_r = pulley_cable(points - anchor, axis, 12.0)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-14)
    # phi is the angle between the axis and the free cable: dL/dr = phi - sin(phi)
    phi = np.arccos(np.clip(t @ axis, -1.0, 1.0))
    np.testing.assert_allclose(d_r, phi - np.sin(phi), atol=1e-12)
    h = 1e-5
    up = pulley_cable(points - anchor, axis, 12.0 + h)[0]
    down = pulley_cable(points - anchor, axis, 12.0 - h)[0]
    np.testing.assert_allclose(d_r, (up - down) / (2 * h), atol=1e-7)
    # the free cable leaves the pulley tangentially: a straight line from the pulley to p
    w = points - anchor - ((points - anchor) @ axis)[:, None] * axis
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    centre = anchor + 12.0 * w
    free = L - 12.0 * phi  # the straight part
    tangent = points - free[:, None] * t
    np.testing.assert_allclose(np.linalg.norm(tangent - centre, axis=1), 12.0, rtol=1e-10)
    np.testing.assert_allclose(np.einsum("ij,ij->i", tangent - centre, t), 0.0, atol=1e-8)


def test_zero_radius_and_quad_read_exactly_as_before() -> None:
    """With the new terms at zero every path gives today's seed eq. 7 bit for bit."""
    rng = np.random.default_rng(2)
    anchor = np.array([1500.0, 800.0, 300.0])
    points = rng.uniform(-1500.0, 1500.0, (25, 3))
    m = PointDistance(tuple(anchor), offset=-37.5, scale=4e-4)
    dist = np.linalg.norm(points - anchor, axis=-1)
    np.testing.assert_array_equal(m.predict(points), (1.0 + 4e-4) * dist - 37.5)
    readings, d_point, d_own = m.jacobians(points)
    np.testing.assert_array_equal(readings, (1.0 + 4e-4) * dist - 37.5)
    np.testing.assert_array_equal(d_point, (1.0 + 4e-4) * ((points - anchor) / dist[:, None]))
    np.testing.assert_array_equal(d_own[:, 3:6], np.column_stack([np.ones(25), dist, dist**2]))
    own = m.to_vector()[None]
    many = m.predict_many(points[None], own, np.zeros(25, dtype=np.intp))
    diff = points[None] - own[:, None, 0:3]  # the batched formula as it was, written out
    before = (1.0 + own[:, 4, None]) * np.sqrt(np.einsum("spc,spc->sp", diff, diff)) + own[
        :, 3, None
    ]
    np.testing.assert_array_equal(many, before)
    # the axis does not matter without a pulley
    tilted = PointDistance(tuple(anchor), -37.5, 4e-4, axis=(1.0, 2.0, 0.5))
    np.testing.assert_array_equal(tilted.predict(points), m.predict(points))


def test_the_quadratic_term_and_the_pulley_add_up_in_the_reading() -> None:
    anchor = np.array([0.0, 0.0, 0.0])
    p = np.array([[300.0, 0.0, 400.0]])  # 500 mm away, 36.87 deg from z
    m = PointDistance((0.0, 0.0, 0.0), offset=2.0, scale=1e-3, quad=2e-6)
    assert m.predict(p)[0] == pytest.approx(2.0 + 1.001 * 500.0 + 2e-6 * 500.0**2, abs=1e-12)
    wrapped = PointDistance((0.0, 0.0, 0.0), offset=2.0, scale=1e-3, quad=2e-6, radius=10.0)
    L = _constructed_length(p[0], anchor, np.array([0.0, 0.0, 1.0]), 10.0)
    assert wrapped.predict(p)[0] == pytest.approx(2.0 + 1.001 * L + 2e-6 * L * L, abs=1e-9)
    assert L > 500.0  # the pulley lengthens a cable that leaves at 37 deg from its axis


def test_the_axis_is_a_station_attribute_and_not_a_parameter() -> None:
    m = PointDistance((1.0, 2.0, 3.0), radius=5.0)
    assert m.axis == (0.0, 0.0, 1.0)
    tilted = PointDistance((1.0, 2.0, 3.0), radius=5.0, axis=(0.0, 3.0, 4.0), sigma=0.03)
    assert tilted.axis == pytest.approx((0.0, 0.6, 0.8))
    assert tilted.with_vector(tilted.to_vector() + 1.0).axis == tilted.axis
    assert tilted.with_vector(tilted.to_vector()).sigma == 0.03
    assert tilted.to_vector().shape == (7,) and len(tilted.parameters()) == 7
    assert "axis" not in " ".join(tilted.parameter_names())
    p = np.array([[900.0, -400.0, 800.0]])
    assert abs(tilted.predict(p)[0] - m.predict(p)[0]) > 0.1  # the axis matters with a pulley
    for bad in ((0.0, 0.0, 0.0), (1.0, np.nan, 0.0), (1.0, 2.0)):
        with pytest.raises(InputError, match="swivel axis must be three finite numbers"):
            PointDistance((1.0, 2.0, 3.0), axis=bad)  # type: ignore[arg-type]
    two = DistanceStations((m, tilted), ("A", "B"))
    assert [s.axis for s in two.with_vector(two.to_vector() * 1.01).sensors] == [
        m.axis,
        tilted.axis,
    ]
    assert two.term_names("radius") == ["sensor[A].radius", "sensor[B].radius"]


def test_a_tool_point_inside_the_pulley_is_refused() -> None:
    m = PointDistance((0.0, 0.0, 0.0), radius=20.0)
    inside = np.array([[1000.0, 0.0, 0.0], [25.0, 0.0, 1.0]])  # 5 mm from the centre (20, 0, 0)
    with pytest.raises(InputError, match="pose 1: the tool point lies within the pulley's radius"):
        m.jacobians(inside)


# --- extras and candidates ---------------------------------------------------------------------
def test_sensor_extras_are_parsed_and_select_their_terms() -> None:
    assert parse_extras("pulley,sensor-poly:2,sensor-poly") == ("pulley", "sensor-poly")
    for bad in ("sensor-poly:3", "sensor-poly:1", "sensor-poly:x"):
        with pytest.raises(InputError, match=r"degree 2 only.*linear term is --extras scale"):
            parse_extras(bad)
    er20 = load_robot("er20_c10")
    two = DistanceStations((PointDistance((1.0, 2.0, 3.0)), PointDistance((4.0, 5.0, 6.0))),
                           ("A", "B"))  # fmt: skip
    names = candidates(er20, two, ["pulley"])
    assert [n for n in names if n.startswith("sensor")] == ["sensor[A].radius", "sensor[B].radius"]
    # offset and radius are both sensor lengths: --extras offset must not free the radius
    names = candidates(er20, two, ["offset", "sensor-poly"])
    assert [n for n in names if n.startswith("sensor")] == [
        "sensor[A].offset", "sensor[A].quad", "sensor[B].offset", "sensor[B].quad"
    ]  # fmt: skip
    tail = station_candidates(er20, ["sensor-poly", "pulley"])[-2:]
    assert tail == ["sensor.quad", "sensor.radius"]


def test_simulated_stations_carry_their_sensor_errors() -> None:
    er20 = load_robot("er20_c10")
    plain = simulate_stations(er20, SEED_ERRORS, 30, np.random.default_rng(3), n_stations=2)
    sim = simulate_stations(er20, SEED_ERRORS, 30, np.random.default_rng(3), n_stations=2,
                            pulley=(15.0, 8.0), quad=1e-5)  # fmt: skip
    assert [(s.radius, s.quad) for s in sim.sensors] == [(15.0, 1e-5), (8.0, 1e-5)]
    np.testing.assert_array_equal(sim.q, plain.q)  # the same draws
    points = tool_points(sim.true_robot, sim.q)
    expected = DistanceStations(sim.sensors, sim.labels).predict(points, sim.station)
    np.testing.assert_allclose(sim.true, expected, rtol=1e-14)
    assert np.min(np.abs(sim.true - plain.true)) > 1.0  # 1e-5/mm at 600 mm or more: 3.6 mm
    at = simulate_at_poses(er20, SEED_ERRORS, sim.q, sim.station, [s.anchor for s in sim.sensors],
                           np.random.default_rng(4), pulley=(15.0, 8.0), quad=1e-5)  # fmt: skip
    np.testing.assert_allclose(at.true, sim.true, rtol=1e-14)
    with pytest.raises(InputError, match="2 station"):
        simulate_stations(er20, {}, 5, np.random.default_rng(0), n_stations=2, pulley=(1, 2, 3))
    with pytest.raises(InputError, match="pulley radius must be 0 or more"):
        simulate_stations(er20, {}, 5, np.random.default_rng(0), pulley=-1.0)


# --- identifiability: when the data cannot see them ------------------------------------------
def _poses_where(er20: Robot, value: Any, target: float, rng: np.random.Generator) -> np.ndarray:
    """40 random configurations, each with joint 3 solved so that ``value(point) == target``."""
    rows: list[np.ndarray] = []
    grid = np.linspace(er20.q_min[2], er20.q_max[2], 60)
    while len(rows) < 40:
        q = rng.uniform(0.9 * er20.q_min, 0.9 * er20.q_max)

        def f(q3: float, q: np.ndarray = q) -> float:
            pose = np.r_[q[:2], q3, q[3:]]
            return float(value(tool_points(er20, pose[None])[0])) - target

        v = [f(g) for g in grid]
        cross = [i for i in range(59) if np.sign(v[i]) != np.sign(v[i + 1])]
        if cross:
            q3 = brentq(f, grid[cross[0]], grid[cross[0] + 1], xtol=1e-15)
            rows.append(np.r_[q[:2], q3, q[3:]])
    return np.array(rows)


def _eliminated(er20: Robot, q: np.ndarray, anchor: tuple[float, float, float],
                extras: list[str]) -> dict[str, tuple[str, ...]]:  # fmt: skip
    m = PointDistance(anchor)
    names = station_candidates(er20, extras)
    report = analyze(Problem(er20, m, q, m.predict(tool_points(er20, q)), tuple(names)))
    return {e.name: tuple(p for p, _ in e.partners) for e in report.eliminated}


def test_a_cable_at_one_angle_from_the_swivel_axis_hides_the_pulley() -> None:
    """Every pose pulls the cable at 60 deg from the swivel axis: the wrapped length is the same
    at every pose, as a shift of the anchor along the axis is."""
    er20 = load_robot("er20_c10")
    anchor = np.array(DEFAULT_ANCHOR)

    def angle(p: np.ndarray) -> float:
        d = p - anchor
        return float(np.arctan2(np.hypot(d[0], d[1]), d[2]))

    q = _poses_where(er20, angle, np.radians(60.0), np.random.default_rng(5))
    out = _eliminated(er20, q, DEFAULT_ANCHOR, ["pulley", "sensor-poly"])
    assert out["sensor.radius"] == ("anchor.z",)
    assert "sensor.quad" not in out  # the cable's length still varies
    # at random poses both are identified
    wide = sample_configurations(
        np.random.default_rng(6), np.stack([er20.q_min, er20.q_max], 1), 40
    )
    assert not {"sensor.radius", "sensor.quad"} & set(
        _eliminated(er20, wide, DEFAULT_ANCHOR, ["pulley", "sensor-poly"])
    )


def test_one_cable_length_hides_the_quadratic_term_behind_the_zero() -> None:
    """Every pose on a sphere about the anchor: a term in L**2 shifts every reading alike."""
    er20 = load_robot("er20_c10")
    anchor = np.array(DEFAULT_ANCHOR)
    q = _poses_where(er20, lambda p: np.linalg.norm(p - anchor), 1800.0, np.random.default_rng(7))
    out = _eliminated(er20, q, DEFAULT_ANCHOR, ["offset", "sensor-poly", "pulley"])
    assert out["sensor.quad"] == ("sensor.offset",)
    assert "sensor.radius" not in out  # the cable's direction still varies
    # without a free zero nothing else shifts every reading alike: the term stays identified
    assert "sensor.quad" not in _eliminated(er20, q, DEFAULT_ANCHOR, ["sensor-poly"])


# --- the seed's scenario -----------------------------------------------------------------------
def _scenario(radius: float, quad: float, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """300 configurations of the seed's ranges and their noisy readings (the first 200 fit)."""
    rng = np.random.default_rng(seed)
    q = sample_configurations(rng, np.radians(np.array(SEED_JOINT_RANGES_DEG)), 300)
    true = PointDistance(DEFAULT_ANCHOR, radius=radius, quad=quad)
    points = tool_points(load_robot("er20_c10").with_errors(SEED_ERRORS), q)
    return q, true.predict(points) + NOISE.sample(rng, 300)


def _fits(q: np.ndarray, measured: np.ndarray, extras: tuple[str, ...]) -> dict[str, Any]:
    """LM and MAP fits on the first 200 poses of the subset the identifiability analysis
    chooses; their errors' z-scores against the truth and the validation RMS on the rest."""
    er20 = load_robot("er20_c10")
    fit, val = slice(0, 200), slice(200, None)
    start = PointDistance(tuple(fit_anchor(tool_points(er20, q[fit]), measured[fit])))
    problem = Problem(er20, start, q[fit], measured[fit], tuple(station_candidates(er20, extras)))
    chosen = problem.with_free(analyze(problem).chosen)
    out: dict[str, Any] = {"free": chosen.free}
    lm = levenberg_marquardt(chosen)
    post, _ = maximum_a_posteriori(chosen, None, np.random.default_rng(0))
    for label, est in (("lm", lm), ("map", post)):
        out[label] = est
        out[f"{label}_rms"] = float(
            np.sqrt(np.mean((chosen.predict(est.full, q[val]) - measured[val]) ** 2))
        )
    return out


def _z(est: Any, truth: dict[str, float], names: tuple[str, ...]) -> np.ndarray:
    """(error - truth) / std of ``names`` (truth 0 where none is given)."""
    i = [est.names.index(n) for n in names]
    want = np.array([truth.get(n, 0.0) for n in names])
    return np.asarray((est.delta[i] - want) / est.std[i])


GEOMETRY = tuple(n for n in SEED_SUBSET if not n.startswith("anchor"))


@pytest.fixture(scope="module")
def pulley_data() -> tuple[np.ndarray, np.ndarray]:
    return _scenario(RADIUS, QUAD)


def test_pulley_and_quadratic_term_are_recovered(
    pulley_data: tuple[np.ndarray, np.ndarray],
) -> None:
    q, measured = pulley_data
    out = _fits(q, measured, EXTRAS)
    assert set(out["free"]) == {*SEED_SUBSET, *SENSOR}  # the seed's eq. 28 and the two terms
    truth = {**SEED_ERRORS, "sensor.radius": RADIUS, "sensor.quad": QUAD}
    for label in ("lm", "map"):
        est = out[label]
        z = _z(est, truth, SENSOR)
        # measured (LM and MAP alike): radius 14.960 +- 0.040 mm, quad 9.9974e-6 +- 4.2e-9 /mm
        assert np.all(np.abs(z) < 3.0), (label, z)
        i = est.names.index("sensor.radius")
        assert est.std[i] < 0.1  # sharp, not merely wide
        assert est.rms_residual < 1.2 * NOISE.std  # the model explains the readings
        # the geometry is unbiased with the extras (measured: max |z| 1.5)
        assert np.max(np.abs(_z(est, truth, GEOMETRY))) < 3.0, label


def test_without_the_extras_the_geometry_is_biased(
    pulley_data: tuple[np.ndarray, np.ndarray],
) -> None:
    q, measured = pulley_data
    out = _fits(q, measured, ())
    for label in ("lm", "map"):
        est = out[label]
        # measured: residual 2.2 mm (LM); max |error - truth| / sigma 29 (LM), 50 (MAP), d[4]
        assert est.rms_residual > 100 * NOISE.std
        assert np.max(np.abs(_z(est, SEED_ERRORS, GEOMETRY))) > 10.0, label


def test_an_ideal_sensor_gives_zero_extras_and_the_same_validation() -> None:
    q, measured = _scenario(0.0, 0.0)
    plain, extra = _fits(q, measured, ()), _fits(q, measured, EXTRAS)
    for label in ("lm", "map"):
        z = _z(extra[label], {}, SENSOR)
        # measured: radius -0.043 +- 0.042 mm, quad -2.5e-9 +- 3.9e-9 /mm
        assert np.all(np.abs(z) < 3.0), (label, z)
        ratio = extra[f"{label}_rms"] / plain[f"{label}_rms"]
        assert abs(ratio - 1.0) < 0.05, (label, ratio)  # measured 0.0118 mm both
        assert np.max(np.abs(_z(extra[label], SEED_ERRORS, GEOMETRY))) < 3.0


# --- the command line --------------------------------------------------------------------------
def _calibrate(tmp: Path, data: Path, name: str, *extra: str) -> dict[str, Any]:
    out = tmp / name
    res = RUN.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(data), "--out",
                           str(out), "--kfold", "5", "--no-curve", "--force", *extra])  # fmt: skip
    assert res.exit_code in (0, 1), res.output
    doc: dict[str, Any] = json.loads((out / "result.json").read_text())
    return doc


def _row(doc: dict[str, Any], name: str) -> tuple[float, float]:
    row = next(p for p in doc["parameters"] if p["name"] == name)
    return float(row["error"]), float(row["std"])


@pytest.mark.slow
def test_simulate_and_calibrate_recover_the_pulley_and_the_quadratic_term(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    res = RUN.invoke(app, ["simulate", "--errors", "paper", "--poses", "200", "--pulley",
                           str(RADIUS), "--sensor-quad", str(QUAD), "--out", str(sim)])  # fmt: skip
    assert res.exit_code == 0, res.output
    truth = json.loads((sim / "truth.json").read_text())["stations"]["A"]
    assert (truth["radius"], truth["quad"], truth["pulley_axis"]) == (RADIUS, QUAD, [0, 0, 1])
    doc = _calibrate(tmp_path, sim / "data.csv", "cal", "--extras", "pulley,sensor-poly")
    assert doc["verdict"]["helps"]
    for name, value in (("sensor.radius", RADIUS), ("sensor.quad", QUAD)):
        est, std = _row(doc, name)
        # measured: radius 15.034 +- 0.052 mm, quad 9.9970e-6 +- 4.8e-9 /mm
        assert abs(est - value) <= 3 * std, (name, est, std)
    assert doc["validation"]["after"]["rms"] < 1.3 * NOISE.std
    plain = _calibrate(tmp_path, sim / "data.csv", "plain")
    assert plain["validation"]["after"]["rms"] > 50 * NOISE.std  # the geometry cannot explain it


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--pulley", "-2"], "--pulley must be a radius of 0 or more mm"),
        (["--pulley", "5", "--path", "trajectory"], "apply to --path random or --poses-file"),
        (["--sensor-quad", "1e-6", "--path", "trajectory"], "apply to --path random"),
    ],
)
def test_simulate_refuses_bad_sensor_errors(tmp_path: Path, args: list[str], message: str) -> None:
    res = RUN.invoke(app, ["simulate", "--out", str(tmp_path / "s"), *args])
    assert res.exit_code == 2
    assert message in " ".join(res.output.split())


def test_calibrate_refuses_another_degree(tmp_path: Path) -> None:
    res = RUN.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(tmp_path / "x.csv"),
                           "--extras", "sensor-poly:3", "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2
    assert "degree 2 only" in " ".join(res.output.split())


@pytest.mark.slow
def test_the_hidden_sensor_terms_are_explained_in_words() -> None:
    """The reasons a user reads for the two cases above."""
    er20 = load_robot("er20_c10")
    anchor = np.array(DEFAULT_ANCHOR)

    def reasons(q: np.ndarray, extras: list[str]) -> dict[str, str]:
        m = PointDistance(DEFAULT_ANCHOR)
        names = station_candidates(er20, extras)
        report = analyze(Problem(er20, m, q, m.predict(tool_points(er20, q)), tuple(names)))
        return {e.name: e.reason for e in report.eliminated}

    def angle(p: np.ndarray) -> float:
        d = p - anchor
        return float(np.arctan2(np.hypot(d[0], d[1]), d[2]))

    cone = _poses_where(er20, angle, np.radians(60.0), np.random.default_rng(5))
    why = reasons(cone, ["pulley", "sensor-poly"])["sensor.radius"]
    assert "same angle from its swivel axis" in why and "other angles" in why
    sphere = _poses_where(er20, lambda p: np.linalg.norm(p - anchor), 1800.0,
                          np.random.default_rng(7))  # fmt: skip
    why = reasons(sphere, ["offset", "sensor-poly", "pulley"])["sensor.quad"]
    assert "same length at every pose" in why and "nearer to and farther from" in why
