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

    # LM only: what these tests check is LM's (the full study runs in tests/test_docs.py,
    # tests/test_cli.py and tests/test_filters_on_problems.py).
    return run_seed_study(load_robot("er20_c10"), seed=0, subset="seed", methods=("lm",))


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
    res = run_seed_study(er20, seed=0, subset="auto", methods=("lm",))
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


def test_study_verdict_sentences() -> None:
    """The verdict of a noise study names the winner per noise model by its label, the hybrid
    against LM data set by data set, and the outlier ratio against the 1.5x target."""
    from robcal.report.study_report import study_verdict
    from robcal.study import StudyRow, summarize

    rms = {  # (method, noise) -> rms_true of seeds 0, 1, 2
        ("lm", "gaussian"): (1.0, 1.0, 1.0),
        ("ekf+rpf", "gaussian"): (0.5, 2.0, 2.0),
        ("lm", "gaussian_outliers"): (3.0, 3.0, 3.0),
        ("lm_robust", "gaussian_outliers"): (1.2, 1.2, 1.2),
        ("lm_robust", "gaussian"): (1.0, 1.0, 1.0),
        ("ekf+rpf", "gaussian_outliers"): (9.0, 9.0, 9.0),
    }
    rows = [
        StudyRow(noise, s, 50, m, v, v, v, v, 0.01 if m == "lm" else 1.0)
        for (m, noise), values in rms.items()
        for s, v in enumerate(values)
    ]
    lines = study_verdict(summarize(rows), rows)
    assert lines[0] == "gaussian: best median is LM (iterated) (1.0000 mm)."
    assert lines[1] == "gaussian_outliers: best median is Robust LM (Cauchy) (1.2000 mm)."
    assert lines[2] == (
        "gaussian: EKF+RPF against LM, median 2.0000 vs 1.0000 mm; EKF+RPF was closer to the "
        "truth on 1 of 3 data sets, at 100x the time."
    )
    assert lines[4] == (
        "With 5% outliers the best method, Robust LM (Cauchy), has 1.20x its median without "
        "outliers (Gaussian noise of the same variance): within the 1.5x target."
    )
    assert len(lines) == 5


def test_one_list_of_method_labels() -> None:
    from robcal.estimators import LABELS, METHODS
    from robcal.report import plots, study_report
    from robcal.study import ALL_METHODS

    assert set(LABELS) == {"before", *METHODS} == {"before", *ALL_METHODS}
    assert plots.LABELS is LABELS and study_report.LABELS is LABELS
    assert LABELS["ekf+rpf"] == "EKF+RPF (the paper's hybrid)"
    assert not any("seed" in label for label in LABELS.values())
