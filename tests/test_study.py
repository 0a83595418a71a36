"""The foundation issue's targets on the default seed (the 20-seed medians are in benchmarks/)."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.robot import Robot
from robcal.simulation import SEED_ERRORS
from robcal.study import StudyResult, run_seed_study


@pytest.fixture(scope="module")
def seed_run() -> StudyResult:
    from robcal.io import load_robot

    return run_seed_study(load_robot("er20_c10"), seed=0, subset="seed")


def test_rank(seed_run: StudyResult) -> None:
    assert seed_run.report.rank == 19


def test_lm_reaches_the_noise_floor(seed_run: StudyResult) -> None:
    lm = seed_run.methods["lm"]
    assert lm.validation_measured.rms <= 0.015
    assert lm.validation_true.rms <= 0.010
    # ...from an uncalibrated model that was far off.
    assert seed_run.methods["before"].validation_true.rms > 0.2


def test_seed_subset_recovers_table2_within_4_sigma(seed_run: StudyResult) -> None:
    by_name = {p.name: p for p in seed_run.parameters}
    assert set(SEED_ERRORS) <= set(by_name)
    for name in SEED_ERRORS:
        p = by_name[name]
        assert abs(p.z) <= 4.0, f"{name}: {p.identified} vs {p.true} (std {p.std})"


def test_auto_subset_predicts_fresh_poses(er20: Robot) -> None:
    res = run_seed_study(er20, seed=0, subset="auto")
    assert res.methods["lm"].fresh_true.n == 1000
    assert res.methods["lm"].fresh_true.rms <= 0.010


def test_different_seeds_differ(er20: Robot) -> None:
    a = run_seed_study(er20, seed=1, methods=("lm",))
    b = run_seed_study(er20, seed=2, methods=("lm",))
    assert not np.isclose(a.methods["lm"].validation_measured.rms,
                          b.methods["lm"].validation_measured.rms)  # fmt: skip


def test_paired_wins_and_summary() -> None:
    from robcal.study import StudyRow, paired_wins, summarize

    rows = [
        StudyRow("uniform", s, 50, m, v, v, v, v, 0.1)
        for s, (a, b) in enumerate([(1.0, 2.0), (3.0, 2.0), (1.0, 5.0)])
        for m, v in (("ekf+rpf", a), ("lm", b))
    ]
    assert paired_wins(rows, "ekf+rpf", "lm", "uniform") == (2, 3)
    summary = {r.method: r for r in summarize(rows)}
    assert summary["lm"].median == 2.0 and summary["ekf+rpf"].median == 1.0
    assert summary["lm"].n == 3
