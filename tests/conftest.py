"""Shared fixtures: built-in robots and a seeded generator."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.io import builtin_names, load_robot
from robcal.robot import Robot


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture
def er20() -> Robot:
    return load_robot("er20_c10")


@pytest.fixture(params=builtin_names())
def builtin(request: pytest.FixtureRequest) -> Robot:
    return load_robot(request.param)
