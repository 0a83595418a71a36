"""Start-value fits (anchor, anchor and offset, instrument pose) on exact data, and the input
checks of every measurement model with their messages."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robcal.errors import InputError
from robcal.measurements import (
    DistanceStations,
    PointDistance,
    Position,
    fit_anchor,
    fit_instrument,
)
from robcal.measurements.pair_distance import PairDistance, consecutive_pairs
from robcal.measurements.point_distance import fit_anchor_and_offset

ANCHOR = np.array([1645.0, 950.0, 300.0])


def _points(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform([-900.0, -900.0, 0.0], [900.0, 900.0, 1500.0], (n, 3))


def test_fit_anchor_is_exact_on_exact_distances(rng: np.random.Generator) -> None:
    p = _points(rng, 12)
    L = np.linalg.norm(p - ANCHOR, axis=1)
    np.testing.assert_allclose(fit_anchor(p, L), ANCHOR, atol=1e-8)
    # Gauss-Newton refines the linear start: with noisy distances the result is the
    # least-squares anchor, whose gradient vanishes.
    Ln = L + rng.normal(0, 0.5, 12)
    c = fit_anchor(p, Ln)
    r = np.linalg.norm(p - c, axis=1) - Ln
    grad = ((p - c) / np.linalg.norm(p - c, axis=1)[:, None]).T @ r
    assert np.abs(grad).max() < 1e-8
    linear_only = np.linalg.lstsq(
        np.hstack([2 * p, -np.ones((12, 1))]), np.sum(p * p, axis=1) - Ln**2, rcond=None
    )[0][:3]
    assert np.linalg.norm(linear_only - c) > 1e-6  # the refinement did something


def test_fit_anchor_needs_four_points_off_a_plane(rng: np.random.Generator) -> None:
    p = _points(rng, 4)
    fit_anchor(p, np.linalg.norm(p - ANCHOR, axis=1))  # four suffice
    with pytest.raises(InputError, match="fitting an anchor needs at least 4 poses, got 3"):
        fit_anchor(p[:3], np.ones(3))
    flat = p.copy()
    flat[:, 2] = 100.0
    with pytest.raises(InputError, match="lie in one plane or on one line"):
        fit_anchor(flat, np.linalg.norm(flat - ANCHOR, axis=1))


def test_fit_anchor_and_offset_is_exact(rng: np.random.Generator) -> None:
    p = _points(rng, 15)
    L = np.linalg.norm(p - ANCHOR, axis=1) + 37.5
    anchor, offset = fit_anchor_and_offset(p, L)
    np.testing.assert_allclose(anchor, ANCHOR, atol=1e-6)
    assert offset == pytest.approx(37.5, abs=1e-6)
    anchor, offset = fit_anchor_and_offset(p, L - 50.0)
    assert offset == pytest.approx(-12.5, abs=1e-6)
    with pytest.raises(InputError, match="an anchor and an offset needs at least 5 poses, got 4"):
        fit_anchor_and_offset(p[:4], L[:4])


def test_fit_instrument_recovers_the_transform(rng: np.random.Generator) -> None:
    p = _points(rng, 10)
    inst = (250.0, -1800.0, 40.0, 0.05, -0.3, 2.5)
    R = Rotation.from_euler("ZYX", [inst[5], inst[4], inst[3]]).as_matrix()
    fitted = fit_instrument(p, p @ R.T + np.array(inst[:3]))
    np.testing.assert_allclose(fitted.inst, inst, atol=1e-9)
    # Three points not on a line are enough.
    three = fit_instrument(p[:3], p[:3] @ R.T + np.array(inst[:3]))
    np.testing.assert_allclose(three.inst, inst, atol=1e-8)


def test_fit_instrument_returns_a_proper_rotation_for_mirrored_data(
    rng: np.random.Generator,
) -> None:
    p = _points(rng, 10)
    mirrored = p * np.array([1.0, 1.0, -1.0])
    fitted = fit_instrument(p, mirrored)
    R = Rotation.from_euler("ZYX", np.array(fitted.inst[3:])[::-1]).as_matrix()
    assert np.linalg.det(R) == pytest.approx(1.0)
    # The proper rotation that fits best is no worse than any other proper one tried.
    best = np.sum((p @ R.T + np.array(fitted.inst[:3]) - mirrored) ** 2)
    for rv in rng.normal(0, 0.3, (20, 3)):
        Rk = Rotation.from_rotvec(rv).as_matrix() @ R
        tk = mirrored.mean(axis=0) - Rk @ p.mean(axis=0)
        assert np.sum((p @ Rk.T + tk - mirrored) ** 2) >= best - 1e-6


def test_fit_instrument_input_checks(rng: np.random.Generator) -> None:
    p = _points(rng, 5)
    with pytest.raises(InputError, match=r"\(n >= 3, 3\) arrays, got \(5, 3\) and \(4, 3\)"):
        fit_instrument(p, p[:4])
    with pytest.raises(InputError, match="got \\(2, 3\\) and \\(2, 3\\)"):
        fit_instrument(p[:2], p[:2])
    line = np.outer(np.arange(5.0), [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="lie on one line"):
        fit_instrument(line, line + 1.0)


def test_point_distance_values_and_checks() -> None:
    m = PointDistance([1, 2, 3], offset=4, scale=0.5)  # type: ignore[arg-type]
    assert m.anchor == (1.0, 2.0, 3.0) and isinstance(m.offset, float) and m.scale == 0.5
    np.testing.assert_array_equal(m.to_vector(), [1.0, 2.0, 3.0, 4.0, 0.5, 0.0, 0.0])
    assert PointDistance.from_vector([1, 2, 3, 4, 0.5, 0, 0]) == m
    assert m.with_vector([0, 0, 0, 1, 0, 0, 0]) == PointDistance((0.0, 0.0, 0.0), 1.0, 0.0)
    assert m.parameter_names() == ["anchor.x", "anchor.y", "anchor.z", "sensor.offset",
                                   "sensor.scale", "sensor.quad", "sensor.radius"]  # fmt: skip
    assert m.parameter_units() == ["mm", "mm", "mm", "mm", "1", "1/mm", "mm"]
    for bad in ((1.0, 2.0), (1.0, np.nan, 3.0), (1.0, 2.0, np.inf)):
        with pytest.raises(InputError, match="three finite numbers x, y, z"):
            PointDistance(bad)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"parameters have shape \(4,\), expected \(7,\)"):
        PointDistance.from_vector([1, 2, 3, 4])
    # (1 + 0.5) * |(4, 6, 3) - (1, 2, 3)| + 4 = 1.5 * 5 + 4
    assert m.predict(np.array([[4.0, 6.0, 3.0]]))[0] == 11.5
    readings, d_point, d_own = m.jacobians(np.array([[4.0, 6.0, 3.0], [1.0, 2.0, 13.0]]))
    np.testing.assert_allclose(readings, [11.5, 19.0])
    np.testing.assert_allclose(d_point, [[0.9, 1.2, 0.0], [0.0, 0.0, 1.5]])
    np.testing.assert_allclose(d_own[:, :5], [[-0.9, -1.2, 0.0, 1.0, 5.0],
                                              [0.0, 0.0, -1.5, 1.0, 10.0]])  # fmt: skip
    # d/d quad = L^2; d/d radius = (1 + scale) (phi - sin phi), phi the cable's angle from z
    np.testing.assert_allclose(d_own[:, 5], [25.0, 100.0])
    np.testing.assert_allclose(d_own[:, 6], [1.5 * (np.pi / 2 - 1.0), 0.0], atol=1e-15)
    with pytest.raises(InputError, match="pose 1: the tool point coincides with the anchor"):
        m.jacobians(np.array([[4.0, 6.0, 3.0], [1.0, 2.0, 3.0]]))


def test_stations_values_and_checks() -> None:
    a, b = PointDistance((1.0, 2.0, 3.0), 4.0, 0.5), PointDistance((0.0, 0.0, 0.0), -1.0, 0.0)
    st = DistanceStations((a, b), ("A", "B"))
    assert st.parameter_names()[:7] == ["anchor[A].x", "anchor[A].y", "anchor[A].z",
                                        "sensor[A].offset", "sensor[A].scale", "sensor[A].quad",
                                        "sensor[A].radius"]  # fmt: skip
    assert st.parameter_names()[7] == "anchor[B].x" and len(st.parameter_names()) == 14
    assert st.parameter_units() == ["mm", "mm", "mm", "mm", "1", "1/mm", "mm"] * 2
    np.testing.assert_array_equal(st.to_vector(), [1, 2, 3, 4, 0.5, 0, 0, 0, 0, 0, -1, 0, 0, 0])
    assert st.with_vector(st.to_vector()[::-1].copy()[::-1]) == st
    swapped = st.with_vector(np.concatenate([b.to_vector(), a.to_vector()]))
    assert swapped.sensors == (b, a) and swapped.labels == ("A", "B")
    pts = np.array([[4.0, 6.0, 3.0], [3.0, 4.0, 0.0], [4.0, 6.0, 3.0]])
    readings, d_point, d_own = st.jacobians(pts, np.array([0, 1, 1]))
    np.testing.assert_allclose(readings, [11.5, 4.0, np.sqrt(61.0) - 1.0])
    assert d_own.shape == (3, 14)
    quarter = 1.5 * (np.pi / 2 - 1)  # d/d radius: (1 + scale) (phi - sin phi), phi = 90 deg
    np.testing.assert_allclose(d_own[0, :7], [-0.9, -1.2, 0.0, 1.0, 5.0, 25.0, quarter])
    np.testing.assert_allclose(d_own[1, 7:12], [-0.6, -0.8, 0.0, 1.0, 5.0])
    assert not d_own[1, :7].any() and not d_own[0, 7:].any()
    np.testing.assert_allclose(d_point[1], [0.6, 0.8, 0.0])
    np.testing.assert_allclose(st.predict(pts[:1]), [11.5])  # default: station 0
    for bad in (np.array([0, 2, 1]), np.array([0, -1, 1]), np.array([0, 1])):
        with pytest.raises(InputError, match=r"station indices must be 0..1, one per pose"):
            st.jacobians(pts, bad)
    with pytest.raises(InputError, match="one label per station"):
        DistanceStations((a, b), ("A",))
    with pytest.raises(InputError, match="at least one station"):
        DistanceStations((), ())
    with pytest.raises(InputError, match=r"labels must be unique, got \['A', 'A'\]"):
        DistanceStations((a, b), ("A", "A"))


def test_position_values_and_checks() -> None:
    m = Position((1, 2, 3, 0, 0, np.pi / 2), sigma=0.02)  # type: ignore[arg-type]
    assert m.inst == (1.0, 2.0, 3.0, 0.0, 0.0, np.pi / 2)
    np.testing.assert_array_equal(m.to_vector(), m.inst)
    assert m.with_vector(np.zeros(6)).sigma == 0.02
    assert m.parameter_names() == ["inst.x", "inst.y", "inst.z", "inst.rx", "inst.ry", "inst.rz"]
    assert m.parameter_units() == ["mm", "mm", "mm", "rad", "rad", "rad"]
    # A quarter turn about z: (1, 0, 0) -> (0, 1, 0), then + (1, 2, 3).
    np.testing.assert_allclose(m.predict(np.array([[1.0, 0.0, 0.0]])), [1.0, 3.0, 3.0], atol=1e-12)
    for bad in ((1.0, 2.0), (0, 0, 0, 0, 0, np.nan)):
        with pytest.raises(InputError, match="6 finite numbers"):
            Position(bad)  # type: ignore[arg-type]


def test_pair_distance_values_and_checks() -> None:
    np.testing.assert_array_equal(consecutive_pairs(4), [[0, 1], [1, 2], [2, 3]])
    assert consecutive_pairs(1).shape == (0, 2)
    m = PairDistance(offset=1.0, scale=0.5, sigma=0.03)
    np.testing.assert_array_equal(m.to_vector(), [1.0, 0.5])
    assert m.with_vector([2.0, 0.0]) == PairDistance(2.0, 0.0, 0.03)
    assert m.parameter_names() == ["pair.offset", "pair.scale"]
    assert m.parameter_units() == ["mm", "1"]
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 12.0]])
    pairs = np.array([[0, 1], [2, 0]])
    np.testing.assert_allclose(m.predict(pts, pairs), [8.5, 20.5])
    readings, d_point, d_own = m.jacobians(pts, pairs)
    np.testing.assert_allclose(readings, [8.5, 20.5])
    np.testing.assert_allclose(d_point, [[-0.9, -1.2, 0.0], np.array([3.0, 4.0, 12.0]) * 1.5 / 13])
    np.testing.assert_allclose(d_own, [[1.0, 5.0], [1.0, 13.0]])
    with pytest.raises(InputError, match="pair 1: both poses put the tool at the same point"):
        m.jacobians(pts, np.array([[0, 1], [2, 2]]))


def test_fit_anchor_nearly_planar_points_pick_the_right_side(rng: np.random.Generator) -> None:
    """Points within 5 mm of a plane: the anchor and its mirror image fit almost equally, and
    only the exact linear start lands on the right one."""
    p = rng.uniform([-600.0, -600.0, -5.0], [600.0, 600.0, 5.0], (30, 3))
    anchor = np.array([300.0, 200.0, 1500.0])
    L = np.linalg.norm(p - anchor, axis=1)
    np.testing.assert_allclose(fit_anchor(p, L), anchor, atol=1e-6)
    a, off = fit_anchor_and_offset(p, L + 3.0)
    np.testing.assert_allclose(a, anchor, atol=1e-4)
    assert off == pytest.approx(3.0, abs=1e-4)


def test_fit_minimum_counts_and_messages(rng: np.random.Generator) -> None:
    p = _points(rng, 5)
    L = np.linalg.norm(p - ANCHOR, axis=1) + 2.0
    _, offset = fit_anchor_and_offset(p, L)  # exactly five: enough
    assert offset == pytest.approx(2.0, abs=1e-6)
    with pytest.raises(InputError, match=r"^fitting an anchor needs at least 4 poses, got 2$"):
        fit_anchor(p[:2], L[:2])
    with pytest.raises(
        InputError,
        match=r"^the tool points lie in one plane or on one line: the anchor is ambiguous$",
    ):
        fit_anchor(np.outer(np.arange(6.0), [1.0, 2.0, 0.5]), np.arange(6.0) + 10.0)


def test_fit_instrument_shapes_and_near_lines(rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=r"\(n >= 3, 3\) arrays, got \(5, 2\) and \(5, 2\)"):
        fit_instrument(np.ones((5, 2)), np.ones((5, 2)))
    direction = np.array([1.0, np.sqrt(2.0), np.pi]) / 4.0
    line = np.array([100.0, -50.0, 20.0]) + np.outer(np.linspace(-400.0, 400.0, 7), direction)
    with pytest.raises(
        InputError,
        match=r"^the points lie on one line: the instrument's rotation about it is "
        r"not fixed by positions; measure at least three poses off that line, or record "
        r"orientations too \(a 6D probe: instrument tracker-pose\)$",
    ):
        fit_instrument(line, line + 5.0)


def test_models_store_floats_and_keep_sigma() -> None:
    m = PointDistance((1, 2, 3), offset=4, scale=1, sigma=0.03)  # type: ignore[arg-type]
    assert all(isinstance(v, float) for v in (*m.anchor, m.offset, m.scale))
    assert m.with_vector(np.zeros(7)).sigma == 0.03
    pos = Position([1, 2, 3, 0, 0, 0])  # type: ignore[arg-type]
    assert isinstance(pos.inst, tuple) and all(isinstance(v, float) for v in pos.inst)
    # One point as a (3,) array gives one reading.
    assert m.predict(np.array([4.0, 6.0, 3.0])) == pytest.approx(2.0 * 5.0 + 4.0)
    # A tool point half a millimetre from the anchor is fine; only a coincident one is refused.
    readings, _, _ = m.jacobians(np.array([[1.0, 2.0, 3.5]]))
    assert readings[0] == pytest.approx(2.0 * 0.5 + 4.0)
    bar = PairDistance()
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])
    assert bar.jacobians(pts, np.array([[0, 1]]))[0][0] == pytest.approx(0.5)


def test_parameter_records_name_their_blocks() -> None:
    wire = PointDistance((1.0, 2.0, 3.0))
    assert [r.block for r in wire.parameters()] == ["anchor"] * 3 + ["sensor"] * 4
    assert [r.name for r in wire.parameters()] == wire.parameter_names()
    two = DistanceStations((wire, wire), ("A", "B"))
    assert [r.block for r in two.parameters()] == (["anchor"] * 3 + ["sensor"] * 4) * 2
    assert [r.name for r in two.parameters()] == two.parameter_names()
    assert [r.block for r in PairDistance().parameters()] == ["pair", "pair"]
    assert [r.block for r in Position().parameters()] == ["instrument"] * 6


def test_stations_with_an_unused_station_in_the_middle() -> None:
    a = PointDistance((0.0, 0.0, 0.0), 1.0)
    b = PointDistance((100.0, 0.0, 0.0), 2.0)
    c = PointDistance((0.0, 100.0, 0.0), 3.0)
    st = DistanceStations((a, b, c), ("A", "B", "C"))
    pts = np.array([[3.0, 4.0, 0.0], [0.0, 100.0, 5.0]])
    readings, _, d_own = st.jacobians(pts, np.array([0, 2]))
    np.testing.assert_allclose(readings, [6.0, 8.0])
    assert not d_own[:, 7:14].any()
    np.testing.assert_allclose(d_own[1, 14:19], [0.0, 0.0, -1.0, 1.0, 5.0])
    with pytest.raises(InputError, match=r"^give one label per station, and at least one station$"):
        DistanceStations((a, b), ("A", "B", "C"))
