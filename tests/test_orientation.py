"""Orientation conventions: each one against a rotation worked by hand, scipy, and round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from robcal.errors import DataError, InputError
from robcal.orientation import from_matrix, parse_convention, to_matrix

S = math.sqrt(0.5)
#: 90 deg about z: x -> y, y -> -x.
RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
#: 90 deg about the fixed x, then 90 deg about the fixed z: e_x -> e_y, e_y -> e_z, e_z -> e_x.
RX_THEN_Z = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

HAND = [
    ("quat-wxyz", [S, 0, 0, S], RZ90),
    ("quat-xyzw", [0, 0, S, S], RZ90),
    ("quat-wxyz", [-S, 0, 0, -S], RZ90),  # the other sign: the same rotation
    ("rotvec-rad", [0, 0, math.pi / 2], RZ90),
    ("rotvec-deg", [0, 0, 90], RZ90),
    ("rpy-xyz-deg", [0, 0, 90], RZ90),
    ("euler-ZYX-rad", [math.pi / 2, 0, 0], RZ90),
    # fixed x by 90, then fixed z by 90: R = Rz Rx
    ("euler-xyz-deg", [90, 0, 90], RX_THEN_Z),
    # intrinsic Z by 90, then the new X by 90: R = Rz Rx, the same matrix
    ("euler-ZXY-deg", [90, 90, 0], RX_THEN_Z),
    # extrinsic z then x (columns z-angle, x-angle): R = Rx Rz, not Rz Rx
    ("rpy-zxy-deg", [90, 90, 0], np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])),
]


@pytest.mark.parametrize(("text", "values", "expected"), HAND)
def test_each_convention_gives_the_rotation_worked_by_hand(
    text: str, values: list[float], expected: np.ndarray
) -> None:
    R = to_matrix(np.array([values], dtype=float), text)
    np.testing.assert_allclose(R[0], expected, atol=1e-12)


CONVENTIONS = ["quat-wxyz", "quat-xyzw", "rotvec-rad", "rotvec-deg", "euler-xyz-deg",
               "euler-ZYX-rad", "rpy-zyx-deg", "euler-XYZ-deg", "euler-zyz-rad",
               "euler-ZXZ-deg"]  # fmt: skip


def _scipy(text: str, values: np.ndarray) -> np.ndarray:
    conv = parse_convention(text)
    if conv.kind == "quat":
        xyzw = values if conv.order == "xyzw" else values[:, [1, 2, 3, 0]]
        return np.asarray(Rotation.from_quat(xyzw).as_matrix())
    if conv.kind == "rotvec":
        return np.asarray(Rotation.from_rotvec(values, degrees=conv.unit == "deg").as_matrix())
    return np.asarray(Rotation.from_euler(conv.order, values, degrees=conv.unit == "deg")
                      .as_matrix())  # fmt: skip


@pytest.mark.parametrize("text", CONVENTIONS)
def test_to_matrix_agrees_with_scipy_on_random_rotations(text: str) -> None:
    rng = np.random.default_rng(0)
    R = Rotation.random(50, random_state=1).as_matrix()
    values = from_matrix(R, text)
    np.testing.assert_allclose(to_matrix(values, text), R, atol=1e-12)
    # independent of robcal's from_matrix: values drawn at random, scipy's matrices
    conv = parse_convention(text)
    if conv.kind == "quat":
        raw = rng.normal(size=(50, 4))
        raw /= np.linalg.norm(raw, axis=1, keepdims=True)
    else:
        raw = rng.uniform(-3.0, 3.0, size=(50, 3)) * (180 / math.pi if conv.unit == "deg" else 1)
    np.testing.assert_allclose(to_matrix(raw, text), _scipy(text, raw), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(CONVENTIONS),
    st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
        lambda v: np.linalg.norm(v) > 0.1
    ),
)
def test_round_trip_matrix_values_matrix(text: str, q: list[float]) -> None:
    R = Rotation.from_quat(np.array([q])).as_matrix()
    values = from_matrix(R, text)
    np.testing.assert_allclose(to_matrix(values, text), R, atol=1e-10)
    # and values -> matrix -> values returns the same rotation (angles may take another branch)
    np.testing.assert_allclose(to_matrix(from_matrix(to_matrix(values, text), text), text), R,
                               atol=1e-10)  # fmt: skip


def test_quaternions_come_back_with_a_non_negative_scalar_and_rotvec_within_pi() -> None:
    R = Rotation.random(200, random_state=3).as_matrix()
    assert np.all(from_matrix(R, "quat-wxyz")[:, 0] >= 0.0)
    assert np.all(from_matrix(R, "quat-xyzw")[:, 3] >= 0.0)
    assert np.all(np.linalg.norm(from_matrix(R, "rotvec-rad"), axis=1) <= math.pi + 1e-12)
    np.testing.assert_allclose(from_matrix(RZ90[None], "rotvec-deg"), [[0, 0, 90]], atol=1e-12)
    np.testing.assert_allclose(from_matrix(np.eye(3)[None], "rotvec-rad"), [[0, 0, 0]])
    # a half turn: the vector's length is pi
    half = Rotation.from_rotvec([[0.0, math.pi, 0.0]]).as_matrix()
    np.testing.assert_allclose(np.abs(from_matrix(half, "rotvec-rad")), [[0, math.pi, 0]],
                               atol=1e-12)  # fmt: skip


def test_a_slightly_off_quaternion_is_normalised_and_a_bad_one_refused_with_its_row() -> None:
    R = to_matrix(np.array([[S * 1.0005, 0, 0, S * 1.0005]]), "quat-wxyz")
    np.testing.assert_allclose(R[0], RZ90, atol=1e-12)
    with pytest.raises(DataError, match=r"poses.csv row 7: the quaternion .* has norm 1.01"):
        to_matrix(np.array([[1.01, 0, 0, 0]]), "quat-wxyz", where="poses.csv", rows=[7])
    with pytest.raises(DataError, match="row 1: an orientation value is not finite"):
        to_matrix(np.array([[np.nan, 0, 0]]), "rotvec-rad")
    with pytest.raises(InputError, match="4 values per row"):
        to_matrix(np.zeros((2, 3)), "quat-xyzw")


@pytest.mark.parametrize(
    "text",
    ["quat", "quaternion-wxyz", "rotvec", "rotvec-grad", "rpy-xyz", "euler-xYz-deg",
     "euler-xxy-deg", "euler-abc-deg", "rpy-xyz-degrees", ""],
)  # fmt: skip
def test_anything_else_is_refused_with_the_accepted_forms(text: str) -> None:
    with pytest.raises(InputError) as err:
        parse_convention(text)
    message = str(err.value)
    assert "\n" not in message
    assert "quat-wxyz" in message and "euler-ZYX-deg" in message


def test_canonical_names_and_words() -> None:
    assert parse_convention("RPY-xyz-DEG").text == "euler-xyz-deg"
    assert parse_convention("Quat-XYZW").text == "quat-xyzw"
    assert parse_convention("euler-ZYX-rad").intrinsic
    assert not parse_convention("euler-zyx-rad").intrinsic
    assert "fixed axes (extrinsic) x, then y, then z" in parse_convention("rpy-xyz-deg").describe()
    assert parse_convention("quat-xyzw").components == ("qx", "qy", "qz", "qw")
    with pytest.raises(InputError, match="not a proper rotation"):
        from_matrix(-np.eye(3)[None], "quat-wxyz")
