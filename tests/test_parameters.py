"""Parameter records and the parameter space: units from kinds, lookups, free <-> full vectors."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import InputError
from robcal.io import load_robot
from robcal.parameters import KIND_UNITS, PREFERENCE, Parameter, ParameterSpace, block_records
from robcal.units import display_factor, display_unit, to_display


def _space(free: tuple[str, ...] = ()) -> ParameterSpace:
    records = [
        Parameter("alpha[1]", "angle", "alpha", 2, 0.5),
        Parameter("a[1]", "length", "a", 2, 150.0),
        Parameter("anchor.x", "length", "anchor", None, 1600.0),
        Parameter("sensor.scale", "scale", "sensor", None, 1e-3),
        Parameter("c[2]", "compliance", "compliance", 2, 2e-6),
    ]
    return ParameterSpace(records, free)


def test_units_follow_the_kind_and_angles_show_in_degrees() -> None:
    space = _space()
    assert space.units == ("rad", "mm", "mm", "1", "rad/(N m)")
    assert [r.display_unit for r in space.records] == ["deg", "mm", "mm", "1", "deg/(kN m)"]
    assert to_display(np.pi / 4, "rad") == pytest.approx(45.0)
    assert to_display(2e-6, "rad/(N m)") == pytest.approx(np.degrees(2e-6) * 1000.0)
    assert to_display(3.5, "mm") == 3.5 and display_factor("1") == 1.0
    assert display_unit("furlong") == "furlong" and to_display(2.0, "furlong") == 2.0
    assert set(KIND_UNITS) == {"length", "angle", "scale", "compliance", "per_length", "time",
                               "samples", "expansion"}  # fmt: skip
    assert display_unit("s") == "ms" and to_display(0.004, "s") == pytest.approx(4.0)
    assert display_unit("samples") == "samples" and to_display(1.5, "samples") == 1.5
    assert display_unit("1/mm") == "1/mm" and to_display(2e-6, "1/mm") == 2e-6
    assert display_unit("1/K") == "um/(m K)" and to_display(1.2e-5, "1/K") == pytest.approx(12.0)


def test_an_unknown_kind_is_refused_by_name() -> None:
    with pytest.raises(InputError, match=r"'d\[9\]': unknown kind 'inch'.*length, angle"):
        Parameter("d[9]", "inch", "d")


def test_preference_follows_the_block_and_unknown_blocks_come_last() -> None:
    order = ["anchor", "sensor", "instrument", "tool", "alpha", "beta", "theta", "a", "d", "base"]
    ranks = [Parameter("p", "length", b).preference for b in order]
    assert ranks == sorted(set(ranks))  # strictly increasing
    assert Parameter("p", "length", "pair").preference == PREFERENCE["pair"]
    assert Parameter("p", "length", "probe").preference > PREFERENCE["tool"]
    assert Parameter("p", "length", "joint_scale").preference == len(PREFERENCE)


def test_lookups_and_the_free_subset() -> None:
    space = _space(("sensor.scale", "alpha[1]"))
    assert space.names == ("alpha[1]", "a[1]", "anchor.x", "sensor.scale", "c[2]")
    assert list(space.free_index) == [3, 0] and space.n_free == 2
    assert space.free_units == ("1", "rad")
    assert list(space.angle_mask()) == [False, True]
    assert [r.name for r in space.free_records] == ["sensor.scale", "alpha[1]"]
    assert space.record("anchor.x").nominal == 1600.0 and space.record("a[1]").joint == 2
    assert "a[1]" in space and "a[9]" not in space
    np.testing.assert_array_equal(space.x_ref, [0.5, 150.0, 1600.0, 1e-3, 2e-6])
    assert not space.x_ref.flags.writeable
    other = space.with_free(["a[1]"])
    assert other.free == ("a[1]",) and space.free == ("sensor.scale", "alpha[1]")


def test_unknown_repeated_and_duplicate_names_are_refused() -> None:
    with pytest.raises(InputError, match=r"unknown parameter name\(s\) \['d\[7\]'\]"):
        _space(("d[7]",))
    with pytest.raises(InputError, match="named twice"):
        _space(("a[1]", "a[1]"))
    twice = [Parameter("x", "length", "a"), Parameter("y", "length", "a"),
             Parameter("x", "angle", "alpha")]  # fmt: skip
    with pytest.raises(InputError, match=r"unique; repeated: \['x'\]"):
        ParameterSpace(twice)


def test_full_vectors_from_free_errors() -> None:
    space = _space(("anchor.x", "alpha[1]"))
    full = space.full([2.0, -0.1])
    np.testing.assert_allclose(full, [0.4, 150.0, 1602.0, 1e-3, 2e-6])
    np.testing.assert_array_equal(space.full(), space.x_ref)
    many = space.full_many([[2.0, -0.1], [0.0, 0.0], [-1.0, 0.2]])
    assert many.shape == (3, 5)
    np.testing.assert_allclose(many[0], full)
    np.testing.assert_allclose(many[2], [0.7, 150.0, 1599.0, 1e-3, 2e-6])
    with pytest.raises(InputError, match=r"delta has shape \(3,\), expected \(2,\)"):
        space.full([1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="deltas have 3 columns, expected 2"):
        space.full_many([[1.0, 2.0, 3.0]])


def test_block_records_and_the_robots_records() -> None:
    recs = block_records(["inst.x", "inst.rz"], ["length", "angle"], "instrument", [4.0, 0.5])
    assert [(r.name, r.unit, r.block, r.joint, r.nominal) for r in recs] == [
        ("inst.x", "mm", "instrument", None, 4.0),
        ("inst.rz", "rad", "instrument", None, 0.5),
    ]
    ur5 = load_robot("ur5")
    records = {r.name: r for r in ur5.parameters()}
    # Craig's indexing: alpha[i-1] and a[i-1] belong to joint i, theta[i] and d[i] to joint i.
    assert records["alpha[0]"].joint == 1 and records["a[2]"].joint == 3
    assert records["theta[1]"].joint == 1 and records["d[6]"].joint == 6
    assert records["beta[2]"].joint == 3 and records["beta[2]"].kind == "angle"
    assert records["base.rz"].kind == "angle" and records["base.z"].kind == "length"
    assert records["tool.z"].block == "tool" and records["tool.z"].joint is None
    assert [r.nominal for r in ur5.parameters()] == list(ur5.to_vector())
