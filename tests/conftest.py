"""Shared fixtures: built-in robots and a seeded generator; the ``slow``/``long`` markers.

Markers (registered in pyproject.toml): ``slow`` marks an end-to-end run of a few seconds or
more, ``long`` a run of the paper's full study (RPF and hybrid at the paper's 10,000
iterations) or longer. ``pytest`` leaves out ``long``; ``pytest -m "not slow"`` leaves out
both, since every ``long`` test is made ``slow`` here; ``.ci/run`` runs ``pytest`` and then
``pytest -m long``.
"""

from __future__ import annotations

import numpy as np
import pytest

from robcal.io import builtin_names, load_robot
from robcal.robot import Robot


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile (and cache) the kernels every command uses before the first test, so that on a
    fresh machine (an empty numba cache) a CLI test's one-line output is not preceded by the
    first run's "compiling robcal's kernels" notice, whichever test file runs first."""
    from robcal.kinematics import tool_point_jacobian, tool_points

    robot = load_robot("er20_c10")
    tool_points(robot, [[0.0] * 6])
    tool_point_jacobian(robot, [[0.0] * 6])


@pytest.hookimpl(tryfirst=True)  # before ``-m`` selects
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("long") is not None:
            item.add_marker(pytest.mark.slow)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture
def er20() -> Robot:
    return load_robot("er20_c10")


@pytest.fixture(params=builtin_names())
def builtin(request: pytest.FixtureRequest) -> Robot:
    return load_robot(request.param)
