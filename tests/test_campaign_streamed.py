"""The streamed solver for campaigns: a combination's readings reduced a run of poses at a time,
and a campaign fitted streamed against the dense path."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.calibration import CalibrationOptions
from robcal.campaign import calibrate_campaign, load_campaign
from robcal.estimators.streamed import start_at, streamed_lm
from robcal.identifiability import analyze
from robcal.problems.combined import CombinedPiece
from robcal.problems.streamed import Stream, chunks
from robcal.robot import Robot
from test_campaign import _mixed
from test_combined import _combined


def test_a_combination_streams_part_by_part_in_runs(er20: Robot, rng: np.random.Generator) -> None:
    """Cut into runs of 7 poses, a draw-wire + tracker + ballbar combination gives the factor,
    the residuals and the LM fit of the combination whole, weighted as it weighs them."""
    candidates, _ = _combined(er20, rng)
    problem = candidates.with_free(analyze(candidates).chosen)
    pieces = chunks(problem, 7)
    assert all(isinstance(p, CombinedPiece) for p in pieces)
    # 90 draw-wire poses in 13 runs, 12 tracker poses in 2, the bar whole
    assert len(pieces) == 13 + 2 + 1
    assert sum(p.n_measurements for p in pieces) == problem.n_measurements
    delta = rng.normal(0.0, 1e-4, problem.n_free)
    whole, r_whole = Stream(problem, [problem]).reduce(delta)
    cut, r_cut = Stream(problem, pieces).reduce(delta)
    np.testing.assert_allclose(r_cut, problem.residuals(delta), rtol=0, atol=1e-12)
    np.testing.assert_allclose(r_cut, r_whole, rtol=0, atol=1e-12)
    # the same normal equations (the factors may differ by the signs of their rows)
    np.testing.assert_allclose(cut.R.T @ cut.R, whole.R.T @ whole.R, rtol=1e-10, atol=1e-6)
    stream = Stream(problem, pieces)
    fit = streamed_lm(stream, start_at(stream))
    dense = np.linalg.lstsq(problem.jacobian(fit.delta), -problem.residuals(fit.delta),
                            rcond=None)[0]  # fmt: skip
    assert np.max(np.abs(dense)) < 1e-9  # converged: no Gauss-Newton step left
    assert fit.converged


@pytest.mark.slow
def test_a_mixed_campaign_streamed_is_the_dense_fit(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The draw-wire + ballbar + tracker campaign through ``--solver streamed`` (the default)
    and ``--solver dense``: the same subset, parameters within 1e-3 of their std, the same
    validation figures to 1e-5 mm (the dense LM stops within about 2e-6 mm of the streamed
    one's tighter optimum), the same verdict."""
    path, nominal, _ = _mixed(tmp_path)
    campaign = load_campaign(path)
    fast = calibrate_campaign(nominal, campaign, CalibrationOptions(curve=False))
    slow = calibrate_campaign(nominal, campaign, CalibrationOptions(curve=False, solver="dense"))
    assert fast.report.chosen == slow.report.chosen
    std = fast.estimate.std
    assert np.all(np.abs(fast.estimate.delta - slow.estimate.delta) < 1e-3 * std)
    for a, b in zip(fast.validations, slow.validations, strict=True):
        for m in ("before", "tool", "after"):
            np.testing.assert_allclose(getattr(a.validation, m), getattr(b.validation, m),
                                       rtol=0, atol=1e-5)  # fmt: skip
    assert fast.verdict.helps and slow.verdict.helps


def test_a_large_combination_is_screened_on_a_subsample(
    er20: Robot, rng: np.random.Generator
) -> None:
    """The robust screening fit of a streamed campaign runs on evenly spaced poses of its
    draw-wire and tracker parts (the bar whole) and judges every row: here 30 of the 102
    readings parts' poses, its parameters within 3 std of the fit on every row."""
    from robcal.estimators.lm import robust_lm
    from robcal.streamed_calibration import combined_screening

    candidates, _ = _combined(er20, rng)
    problem = candidates.with_free(analyze(candidates).chosen)
    whole = robust_lm(problem)
    cut = combined_screening(problem, n=30)
    assert cut.residuals.shape == (problem.n_measurements,)
    np.testing.assert_allclose(cut.residuals, problem.residuals(cut.delta), rtol=0, atol=1e-12)
    assert np.all(np.abs(cut.delta - whole.delta) < 3 * whole.std)
    same = combined_screening(problem, n=1000)  # few enough poses: every row
    np.testing.assert_allclose(same.delta, whole.delta, rtol=0, atol=1e-12)
