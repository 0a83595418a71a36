from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import InputError
from robcal.robot import Robot, mdh_names


def test_parameter_names_follow_mdh_indexing(er20: Robot) -> None:
    names = er20.parameter_names()
    assert names[:6] == [f"alpha[{j}]" for j in range(6)]
    assert names[12:18] == [f"theta[{j}]" for j in range(1, 7)]
    assert names[24:33] == ["base.x", "base.y", "base.z", "base.rx", "base.ry", "base.rz",
                            "tool.x", "tool.y", "tool.z"]  # fmt: skip
    assert names[33:] == [f"beta[{j}]" for j in range(6)]
    assert er20.parameter_units()[names.index("beta[2]")] == "rad"
    assert len(names) == er20.n_parameters == len(set(names))
    assert er20.parameter_units()[names.index("theta[2]")] == "rad"
    assert er20.parameter_units()[names.index("d[4]")] == "mm"
    assert mdh_names(2) == ["alpha[0]", "alpha[1]", "a[0]", "a[1]", "theta[1]", "theta[2]",
                            "d[1]", "d[2]"]  # fmt: skip


def test_vector_round_trip_and_errors(er20: Robot) -> None:
    v = er20.to_vector()
    again = er20.with_vector(v)
    np.testing.assert_array_equal(again.to_vector(), v)
    moved = er20.with_errors({"d[4]": 0.85, "alpha[5]": -0.001})
    assert moved.d[3] == pytest.approx(761.35 + 0.85)
    assert moved.alpha[5] == pytest.approx(er20.alpha[5] - 0.001)
    assert er20.d[3] == pytest.approx(761.35)  # the original is untouched


def test_arrays_are_read_only(er20: Robot) -> None:
    with pytest.raises(ValueError):
        er20.d[0] = 1.0


def test_unknown_parameter_is_an_error(er20: Robot) -> None:
    with pytest.raises(InputError, match="unknown parameter 'd\\[9\\]'"):
        er20.with_errors({"d[9]": 1.0})


def test_limits_and_shapes_are_checked() -> None:
    kw = dict(alpha=[0, 0], a=[0, 1], theta=[0, 0], d=[0, 0])
    with pytest.raises(InputError, match="joint 2: limit min"):
        Robot("r", q_min=[0, 1], q_max=[1, 0], **kw)
    with pytest.raises(InputError, match="q_max has 3 values, expected 2"):
        Robot("r", q_min=[0, 0], q_max=[1, 1, 1], **kw)


def test_configurations_are_checked(er20: Robot) -> None:
    with pytest.raises(InputError, match="needs \\(n_poses, 6\\)"):
        er20.check_configurations(np.zeros((4, 5)))
    q = np.zeros((3, 6))
    q[1, 2] = np.nan
    with pytest.raises(InputError, match="row 1"):
        er20.check_configurations(q)


def test_parallel_axes_get_beta() -> None:
    from robcal.io import load_robot
    from robcal.robot import parallel_betas

    assert parallel_betas(load_robot("er20_c10")) == ["beta[2]"]  # axes 2 and 3
    assert parallel_betas(load_robot("ur5")) == ["beta[2]", "beta[3]"]  # axes 2, 3 and 4
    assert parallel_betas(load_robot("kr5")) == ["beta[2]"]
