"""The estimators are timed after their compiled kernels are ready
(:func:`robcal.estimators.warm.warm_up`), so a study's wall times hold no compile."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from robcal.io import load_robot
from robcal.study import run_seed_study

#: In a fresh process: the study's warm-up, spied on, then the study's estimators and a short
#: particle filter (both kernels) on the same problem; the kernels' signatures after the warm-up
#: and at the end. A kernel the warm-up left out, or called there with other types, compiles
#: (first run) or loads (later runs) inside an estimator's timed run and adds a signature.
_SCRIPT = """
import importlib, json
import numpy as np
from robcal import _kernels
from robcal.io import load_robot
import robcal.study as study
ekf = importlib.import_module("robcal.estimators.ekf")
rpf = importlib.import_module("robcal.estimators.rpf")
kernels = {"tool_points": _kernels.tool_points,
           "tool_point_jacobian": _kernels.tool_point_jacobian, "sweep": ekf._sweep,
           "systematic": rpf._systematic, "kernel_draws": rpf._kernel_draws}
def signatures():
    return {k: sorted(str(s) for s in d.signatures) for k, d in kernels.items()}
seen = {}
warm_up = study.warm_up
def spy(problem):
    warm_up(problem)
    seen["warm"], seen["problem"] = signatures(), problem
study.warm_up = spy
study.run_seed_study(load_robot("er20_c10"), methods=("ls", "lm", "lm_robust", "ekf"), n_fresh=5)
for kernel in ("gaussian", "epanechnikov"):
    rpf.rpf(seen["problem"], np.random.default_rng(1), n_particles=50, max_iterations=200,
            kernel=kernel)
print(json.dumps({"warm": seen["warm"], "after": signatures()}))
"""


@pytest.mark.slow
def test_no_kernel_compiles_or_loads_inside_a_timed_estimator() -> None:
    done = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(got["warm"].values()), got["warm"]  # every kernel was warmed
    assert got["after"] == got["warm"]  # and the estimators met no new types


def test_the_seed_study_tells_its_stages() -> None:
    stages: list[str] = []
    res = run_seed_study(load_robot("er20_c10"), methods=("ls", "lm"), n_identify=30,
                         n_validate=10, n_fresh=0, progress=stages.append)  # fmt: skip
    assert stages == ["simulating the data", "warming the estimators' kernels",
                      "estimating: LS (one linear step), 1 of 2",
                      "estimating: LM (iterated), 2 of 2"]  # fmt: skip
    assert set(res.methods) == {"before", "ls", "lm"}
