"""The joint transmission-error block (harmonics of each joint angle): its model against a
plain loop of the formula, ``--extras harmonics:K``, what the campaign cannot see, and what
simulated random-pose campaigns recover with and without transmission errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from joint_error_cases import FLOOR_MM, run
from robcal.calibration import CalibrationOptions, parse_extras
from robcal.errors import InputError
from robcal.identifiability import analyze
from robcal.io import load_robot
from robcal.joint_error_simulation import JointErrors, parse_harmonics
from robcal.kinematics import tool_points
from robcal.measurements import PointDistance
from robcal.pipeline.options import joint_blocks
from robcal.problems import Harmonics, Problem
from robcal.problems.chain import joint_block
from robcal.simulation import DEFAULT_ANCHOR, sample_configurations

ER20 = load_robot("er20_c10")


def test_deflection_is_the_sum_of_sines_and_cosines() -> None:
    rng = np.random.default_rng(1)
    q = rng.uniform(-3, 3, (9, 6))
    values = rng.normal(0, 1e-3, 6 * 2 * 3)
    block = Harmonics(values, 3)
    dq, d = block.deflection(ER20, q, {})
    expected = np.zeros((9, 6))
    for i in range(9):
        for j in range(6):
            for k in (1, 2, 3):
                s, c = values[j * 6 + 2 * (k - 1)], values[j * 6 + 2 * (k - 1) + 1]
                expected[i, j] += s * np.sin(k * q[i, j]) + c * np.cos(k * q[i, j])
                assert d[i, j, j * 6 + 2 * (k - 1)] == pytest.approx(np.sin(k * q[i, j]))
                assert d[i, j, j * 6 + 2 * (k - 1) + 1] == pytest.approx(np.cos(k * q[i, j]))
    np.testing.assert_allclose(dq, expected, atol=1e-15)
    assert np.count_nonzero(d) == 9 * 6 * 6  # each joint's row holds its own basis only
    sets = rng.normal(0, 1e-3, (4, values.size))
    loop = np.stack([block.with_vector(s).deflection(ER20, q, {})[0] for s in sets])
    np.testing.assert_allclose(block.deflection_many(ER20, q, sets, {}), loop, atol=1e-15)
    names = [r.name for r in block.parameters(ER20)]
    assert names[:6] == ["harm[1].sin1", "harm[1].cos1", "harm[1].sin2", "harm[1].cos2",
                         "harm[1].sin3", "harm[1].cos3"]  # fmt: skip
    assert {(r.kind, r.block, r.display_unit) for r in block.parameters(ER20)} == {
        ("angle", "harmonics", "deg")}  # fmt: skip


def test_a_simulated_term_is_named_as_the_blocks_records() -> None:
    """A sin(k q + phi) of the simulation is harm[j].sin{k} = A cos(phi), harm[j].cos{k} =
    A sin(phi) of the block: the truth file's figures are what a fit should return."""
    (h,) = parse_harmonics("3:2:0.015:60", 6)
    assert (h.joint, h.k) == (3, 2) and h.amplitude == pytest.approx(np.radians(0.015))
    q = np.random.default_rng(2).uniform(-3, 3, (20, 6))
    true = JointErrors(harmonics=(h,)).true_joints(q) - q
    truth = JointErrors(harmonics=(h,)).description()["harmonics"][0]
    values = np.zeros(24)
    values[2 * 4 + 2] = np.radians(truth["harm[3].sin2"])
    values[2 * 4 + 3] = np.radians(truth["harm[3].cos2"])
    np.testing.assert_allclose(Harmonics(values).deflection(ER20, q, {})[0], true, atol=1e-15)
    with pytest.raises(InputError, match="JOINT:K:AMPLITUDE_DEG"):
        parse_harmonics("3:2", 6)
    with pytest.raises(InputError, match=r"joint 1\.\.6"):
        parse_harmonics("7:1:0.01", 6)


def test_the_number_of_harmonics_is_part_of_the_extra() -> None:
    assert parse_extras("tool,harmonics:3") == ("tool", "harmonics:3")
    assert parse_extras("harmonics:2") == ("harmonics",)
    for bad in ("harmonics:0", "harmonics:x", "harmonics:99"):
        with pytest.raises(InputError, match="from 1 to 8"):
            parse_extras(bad)
    with pytest.raises(InputError, match="name harmonics once"):
        parse_extras("harmonics,harmonics:3")
    (block,) = joint_blocks(ER20, CalibrationOptions(extras=("harmonics:3",)).extras)
    assert isinstance(block, Harmonics) and block.to_vector().size == 36
    assert joint_block("harmonics", ER20).to_vector().size == 24


def _problem(q: np.ndarray) -> Problem:
    sensor = PointDistance(DEFAULT_ANCHOR)
    free = [r.name for r in ER20.parameters() if r.block in ("alpha", "a", "theta", "d")]
    block = Harmonics.zero(ER20, 1)
    free += ["anchor.x", "anchor.y", "anchor.z", *(r.name for r in block.parameters(ER20))]
    return Problem(ER20, sensor, q, sensor.predict(tool_points(ER20, q)), free, blocks=(block,))


def _correlation(problem: Problem, a: str, b: str) -> float:
    chosen = analyze(problem).chosen
    sub = problem.with_free(chosen)
    J = sub.jacobian(np.zeros(sub.n_free))
    cov = np.linalg.inv(J.T @ J)
    i, j = chosen.index(a), chosen.index(b)
    return float(cov[i, j] / np.sqrt(cov[i, i] * cov[j, j]))


def test_the_first_cosine_and_the_joint_offset() -> None:
    """Over wide ranges cos(q_j) is kept beside theta[j], strongly correlated with it; a joint
    held still makes both harmonics constants, and the analysis keeps theta[j] alone; a joint
    within +-0.5 deg keeps them (not exactly degenerate), nearly collinear, and the words say
    so: the tolerance's prior is then what holds them."""
    rng = np.random.default_rng(3)
    span = ER20.q_max - ER20.q_min
    wide = sample_configurations(rng, np.stack([ER20.q_min + 0.05 * span,
                                                ER20.q_max - 0.05 * span], 1), 200)  # fmt: skip
    problem = _problem(wide)
    assert {"theta[4]", "harm[4].cos1", "harm[4].sin1"} <= set(analyze(problem).chosen)
    assert 0.9 < abs(_correlation(problem, "theta[4]", "harm[4].cos1")) < 0.9999
    still = wide.copy()
    still[:, 3] = 0.3
    report = analyze(_problem(still))
    assert "theta[4]" in report.chosen
    assert not {"harm[4].cos1", "harm[4].sin1"} & set(report.chosen)
    narrow = wide.copy()
    narrow[:, 3] = np.radians(rng.uniform(-0.5, 0.5, 200))
    assert abs(_correlation(_problem(narrow), "theta[4]", "harm[4].cos1")) > 0.9999
    words = Harmonics.zero(ER20).words(ER20, narrow, {})
    assert len(words) == 1 and ", 4 (0.99" in words[0] and "too small a range" in words[0]
    assert "3 (" not in words[0]  # joint 3 sweeps 120 deg here


# --- simulated campaigns -------------------------------------------------------------------------
TERMS = "2:1:0.02,3:2:0.015:60,5:1:0.02:30"
CAMPAIGN = {"poses": 300, "errors": "random"}


def _z(got: object, truth: dict[str, float]) -> dict[str, float]:
    value, std = got.value, got.std  # type: ignore[attr-defined]
    return {n: (value[n] - np.radians(t)) / std[n] for n, t in truth.items() if n in value}


def _true_values(got: object) -> dict[str, float]:
    out: dict[str, float] = {}
    for term in got.truth["joint_errors"]["harmonics"]:  # type: ignore[attr-defined]
        out.update({k: v for k, v in term.items() if k.startswith("harm[")})
    return out


@pytest.mark.slow
def test_transmission_errors_are_recovered(tmp_path: Path) -> None:
    errors = JointErrors(harmonics=parse_harmonics(TERMS, 6))
    got = run(tmp_path / "h", ("harmonics",), joint_errors=errors, seed=1, **CAMPAIGN)
    truth = _true_values(got)
    z = _z(got, truth)
    assert len(z) == 6 and all(abs(v) < 3 for v in z.values()), z
    # every other harmonic record is 0 in truth
    rest = {n: 0.0 for n in got.value if n.startswith("harm[") and n not in truth}
    assert all(abs(v) < 3 for v in _z(got, rest).values()), _z(got, rest)
    assert got.validation_rms < 1.3 * FLOOR_MM, got.validation_rms
    assert any("not in the calibrated robot file" in w for w in got.result.warnings)


@pytest.mark.long
def test_harmonics_over_20_seeds_recovered_and_not_invented(tmp_path: Path) -> None:
    """Medians over 20 seeds: with the three terms, each simulated record's |z| (error over
    its std); on clean campaigns, every harmonic's."""
    errors = JointErrors(harmonics=parse_harmonics(TERMS, 6))
    with_terms, clean = [], []
    for seed in range(20):
        got = run(tmp_path / f"h{seed}", ("harmonics",), joint_errors=errors, seed=seed,
                  **CAMPAIGN)  # fmt: skip
        with_terms.append(_z(got, _true_values(got)))
        zero = run(tmp_path / f"c{seed}", ("harmonics",), seed=seed, **CAMPAIGN)
        clean.append(_z(zero, {n: 0.0 for n in zero.value if n.startswith("harm[")}))
    for name in with_terms[0]:
        med = np.median([abs(z[name]) for z in with_terms])
        assert med < 1.5, (name, med)
    for name in clean[0]:
        med = np.median([abs(z[name]) for z in clean if name in z])
        assert med < 1.5, (name, med)
