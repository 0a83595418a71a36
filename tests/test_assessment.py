"""What a fit can be trusted for: determination thresholds, implausible changes and their
sentences, joint usage, and the one-sentence summary with its grammar."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.assessment import (
    BARELY_MOVED_DEG,
    DETERMINED_RATIO,
    IMPLAUSIBLE_FACTOR,
    WEAK_RATIO,
    Determination,
    JointUse,
    determination,
    implausible,
    joint_usage,
    summary_sentence,
)
from robcal.parameters import REFERENCE_SCALES, Parameter
from robcal.robot import Robot

DEG = np.pi / 180.0


def _length(name: str = "a[1]", tol: float | None = 1.0) -> Parameter:
    return Parameter(name, "length", name.split("[")[0].split(".")[0], 2, 100.0, tol)


def _angle(name: str = "alpha[2]", tol: float | None = 0.3 * DEG) -> Parameter:
    return Parameter(name, "angle", name.split("[")[0], 3, 0.5, tol)


# --- determination -----------------------------------------------------------------------------
def test_determination_thresholds_are_strict_below() -> None:
    """Ratio just below 0.3 determined, exactly 0.3 weak, just below 0.7 weak, exactly 0.7 not."""
    # Tolerance 1 mm: the ratio is the std itself, so the boundaries are hit exactly.
    stds = [
        np.nextafter(DETERMINED_RATIO, 0),
        DETERMINED_RATIO,
        np.nextafter(WEAK_RATIO, 0),
        WEAK_RATIO,
        5.0,
    ]
    found = determination([_length(f"a[{i}]") for i in range(5)], np.array(stds))
    assert [d.status for d in found] == [
        "determined",
        "weak",
        "weak",
        "not_determined",
        "not_determined",
    ]
    assert [d.ratio for d in found] == stds
    assert found[1].name == "a[1]" and found[1].unit == "mm" and found[1].scale == 1.0


def test_infinite_or_nan_std_is_not_determined() -> None:
    """An unbounded direction (inf std) is not determined, ratio inf; so is NaN."""
    found = determination([_length(), _angle()], np.array([np.inf, np.nan]))
    assert [d.status for d in found] == ["not_determined", "not_determined"]
    assert found[0].ratio == np.inf and found[1].ratio == np.inf


def test_angles_are_judged_against_their_tolerance_in_radians() -> None:
    """An angle tolerance of 0.3 deg: std 0.05 deg determined, 0.15 deg weak, 0.3 deg not."""
    std = np.array([0.05, 0.15, 0.3]) * DEG
    found = determination([_angle(f"alpha[{i}]") for i in range(3)], std)
    assert [d.status for d in found] == ["determined", "weak", "not_determined"]
    assert found[0].ratio == pytest.approx(1 / 6, rel=1e-12)


def test_without_a_tolerance_the_reference_scale_of_the_kind_judges() -> None:
    """tool.x (length, 2 mm), base.rz (angle, 0.3 deg), sensor.scale (1e-3): the same ratios."""
    records = [
        Parameter("tool.x", "length", "tool"),
        Parameter("base.rz", "angle", "base"),
        Parameter("sensor.scale", "scale", "sensor"),
    ]
    scales = [REFERENCE_SCALES[k] for k in ("length", "angle", "scale")]
    assert scales[0] == 2.0 and scales[1] == pytest.approx(0.3 * DEG) and scales[2] == 1e-3
    found = determination(records, np.array([0.5, 0.5 * scales[1], 0.9 * scales[2]]))
    assert [d.status for d in found] == ["determined", "weak", "not_determined"]
    assert [d.scale for d in found] == scales
    # A stated tolerance replaces the reference scale: 0.5 mm against 1 mm is weak.
    assert determination([_length("tool.x", 1.0)], np.array([0.5]))[0].status == "weak"


def test_determination_needs_one_std_per_record() -> None:
    """Records and stds are zipped strictly."""
    with pytest.raises(ValueError):
        determination([_length(), _angle()], np.array([0.1]))


# --- implausible -------------------------------------------------------------------------------
def test_exactly_three_tolerances_is_plausible_and_just_beyond_is_not() -> None:
    """|error| == 3 tol passes (either sign); the next float beyond is implausible."""
    records = [_length("a[1]"), _length("a[2]"), _length("a[3]")]
    edge = IMPLAUSIBLE_FACTOR * 1.0
    errors = np.array([edge, -edge, np.nextafter(edge, np.inf)])
    out = implausible(records, errors, np.array([0.1, 0.1, 0.1]))
    assert [x.name for x in out] == ["a[3]"]
    assert out[0].factor > IMPLAUSIBLE_FACTOR and out[0].tolerance == 1.0
    assert out[0].error == errors[2]
    neg = implausible([_length()], np.array([-np.nextafter(edge, np.inf)]), np.array([0.1]))
    assert len(neg) == 1 and neg[0].error < 0


def test_free_parameters_are_never_implausible() -> None:
    """No tolerance, no bound: even a metre's change is not flagged."""
    records = [Parameter("tool.z", "length", "tool"), Parameter("anchor.x", "length", "anchor")]
    assert implausible(records, np.array([1000.0, -5e4]), np.array([0.1, np.inf])) == []


def test_implausible_changes_are_sorted_worst_first() -> None:
    """By the factor over the tolerance, not by the raw size of the change."""
    records = [
        _length("a[1]", 1.0),
        _length("d[2]", 0.1),
        _angle("alpha[3]", 0.3 * DEG),
        _length("a[4]", 1.0),
    ]
    errors = np.array([5.0, -0.8, 1.2 * DEG, 2.0])  # factors 5, 8, 4, (2: plausible)
    out = implausible(records, errors, np.full(4, 1e-3))
    assert [x.name for x in out] == ["d[2]", "a[1]", "alpha[3]"]
    assert [x.factor for x in out] == pytest.approx([8.0, 5.0, 4.0], rel=1e-12)


def test_the_sentence_names_the_change_in_display_units_and_the_factor() -> None:
    """An angle reads in degrees with its factor; the data asked for it when std <= tol."""
    (x,) = implausible([_angle("alpha[2]")], np.array([1.5 * DEG]), np.array([0.01 * DEG]))
    s = x.sentence
    assert s.startswith("alpha[2] changed by +1.5 deg, 5x its tolerance of 0.3 deg")
    assert "rad" not in s
    assert "the data ask for it" in s and "cannot determine" not in s
    assert "Do not export or compensate" in s
    assert x.error == pytest.approx(1.5 * DEG) and x.tolerance == pytest.approx(0.3 * DEG)
    (y,) = implausible([_length("d[4]", 0.5)], np.array([-2.25]), np.array([0.01]))
    assert y.sentence.startswith("d[4] changed by -2.25 mm, 4x its tolerance of 0.5 mm")


@pytest.mark.parametrize("std_deg", [0.5, float("inf")])
def test_when_the_std_exceeds_the_tolerance_the_data_cannot_determine_it(std_deg: float) -> None:
    """std beyond the tolerance (or unbounded): the sentence says the data cannot determine it."""
    (x,) = implausible([_angle("theta[5]")], np.array([-2.0 * DEG]), np.array([std_deg * DEG]))
    assert "the data cannot determine it" in x.sentence
    assert "ask for it" not in x.sentence
    assert ("std 0.5 deg" in x.sentence) == np.isfinite(std_deg)
    assert "inf" not in x.sentence


def test_a_std_exactly_at_the_tolerance_still_means_the_data_ask_for_it() -> None:
    """std == tolerance is not "beyond" it."""
    (x,) = implausible([_length("a[2]", 1.0)], np.array([4.0]), np.array([1.0]))
    assert "ask for it" in x.sentence


# --- joint usage -------------------------------------------------------------------------------
def test_joint_usage_spans_and_fractions(er20: Robot) -> None:
    """Per joint: min, max, span and the share of the limits; joints numbered from 1."""
    rng = np.random.default_rng(0)
    lo, hi = er20.q_min, er20.q_max
    q = rng.uniform(lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo), (40, 6))
    q[0, 2], q[1, 2] = lo[2], hi[2]  # joint 3 covers its whole range
    q[:, 4] = 0.1  # joint 5 does not move
    usage = joint_usage(q, er20)
    assert [u.joint for u in usage] == [1, 2, 3, 4, 5, 6]
    for j, u in enumerate(usage):
        assert (u.low, u.high) == (q[:, j].min(), q[:, j].max())
        assert (u.q_min, u.q_max) == (lo[j], hi[j])
        assert u.span == pytest.approx(q[:, j].max() - q[:, j].min())
        assert u.fraction == pytest.approx(u.span / (hi[j] - lo[j]))
    assert usage[2].fraction == pytest.approx(1.0)
    assert usage[4].span == 0.0 and usage[4].fraction == 0.0
    assert all(0.0 <= u.fraction <= 0.5 + 1e-12 for u in usage if u.joint not in (3,))


def test_a_joint_without_range_counts_as_fully_used() -> None:
    """Limits min == max: the fraction is 1, not a division by zero."""
    u = JointUse(1, 0.2, 0.2, 0.2, 0.2)
    assert u.span == 0.0 and u.fraction == 1.0


# --- summary sentence --------------------------------------------------------------------------
def _use(joint: int, span_deg: float) -> JointUse:
    return JointUse(joint, 0.1, 0.1 + np.radians(span_deg), -np.pi, np.pi)


def _found(*lost: str) -> list[Determination]:
    ok = [
        Determination("a[1]", "mm", 2.0, 0.1, 0.05, "determined"),
        Determination("d[2]", "mm", 2.0, 1.0, 0.5, "weak"),
    ]
    return ok + [Determination(n, "rad", 0.005, 1.0, 200.0, "not_determined") for n in lost]


def test_nothing_to_say_when_everything_is_determined_and_every_joint_moved() -> None:
    """All determined (or weak) and every joint moved at least 10 deg: None."""
    usage = [_use(j, 10.0 if j == 2 else 90.0) for j in range(1, 7)]
    assert np.degrees(usage[1].span) >= BARELY_MOVED_DEG
    assert summary_sentence(usage, _found()) is None


def test_one_barely_moving_joint_in_the_singular() -> None:
    """One joint and nothing lost: "joint 4 moved only 5.2 deg: ... of that joint ..."."""
    usage = [_use(1, 90.0), _use(4, 5.2), _use(5, 40.0)]
    text = summary_sentence(usage, _found())
    assert text == (
        "joint 4 moved only 5.2 deg: the parameters of that joint rest on few independent poses"
    )


def test_several_barely_moving_joints_in_the_plural() -> None:
    """Joints listed with "and", each with its span."""
    usage = [_use(2, 3.0), _use(4, 7.4), _use(5, 1.0), _use(6, 60.0)]
    text = summary_sentence(usage, _found())
    assert text is not None
    assert text.startswith("joints 2, 4 and 5 moved only 3.0, 7.4 and 1.0 deg: ")
    assert "of those joints" in text


def test_a_span_reads_the_same_whatever_its_round_off() -> None:
    """5 deg (or its round-off either side) reads "5.0 deg"."""
    five = 5.0 * DEG
    for high in (five, np.nextafter(five, 0.0), np.nextafter(five, 1.0)):
        text = summary_sentence([JointUse(5, 0.0, high, -np.pi, np.pi)], _found())
        assert text is not None and text.startswith("joint 5 moved only 5.0 deg:"), high


def test_joints_and_lost_parameters_together() -> None:
    """The joints that barely moved, then which parameters the campaign cannot tell apart."""
    usage = [_use(4, 6.5), _use(5, 7.9), _use(1, 120.0)]
    text = summary_sentence(usage, _found("alpha[4]", "theta[5]", "d[6]"))
    assert text == (
        "joints 4 and 5 moved only 6.5 and 7.9 deg: this campaign cannot tell "
        "alpha[4], theta[5] and d[6] apart; their tolerances (the prior) set them, "
        "not the data"
    )


def test_lost_parameters_alone_start_with_a_capital() -> None:
    """No joint to blame: the sentence starts with "This campaign"."""
    usage = [_use(j, 90.0) for j in range(1, 7)]
    text = summary_sentence(usage, _found("beta[2]", "d[6]"))
    assert text == (
        "This campaign cannot tell beta[2] and d[6] apart; their tolerances "
        "(the prior) set them, not the data"
    )


def test_one_lost_parameter_in_the_singular() -> None:
    """One parameter: "cannot determine X; its tolerance (the prior) sets it"."""
    usage = [_use(j, 90.0) for j in range(1, 7)]
    text = summary_sentence(usage, _found("d[6]"))
    expected = (
        "This campaign cannot determine d[6]; its tolerance (the prior) sets it, not the data"
    )
    assert text == expected


def test_without_a_prior_the_values_are_arbitrary() -> None:
    """prior=False: nothing set them, in the singular and the plural."""
    usage = [_use(j, 90.0) for j in range(1, 7)]
    one = summary_sentence(usage, _found("d[6]"), prior=False)
    many = summary_sentence([_use(3, 2.0)], _found("a[2]", "d[6]"), prior=False)
    assert one == "This campaign cannot determine d[6]; without a prior its value is arbitrary"
    assert many == (
        "joint 3 moved only 2.0 deg: this campaign cannot tell a[2] and d[6] "
        "apart; without a prior their values are arbitrary"
    )
    assert one is not None and many is not None
    assert "tolerance" not in one + many


def _story(name: str, status: str, free: bool, std: float = 1.0) -> Determination:
    return Determination(name, "mm", 2.0, std, std / 2.0, status, free)


def test_one_story_per_parameter() -> None:
    """Free parameters are free, never set by a prior; a parameter that moved beyond its
    tolerances is never said to be set by it."""
    found = [
        _story("a[1]", "not_determined", False, 40.0),
        _story("d[4]", "not_determined", False, 3.0),
        _story("tool.x", "not_determined", True, 22.0),
        _story("a[2]", "determined", False, 0.01),
    ]
    text = summary_sentence([], found, moved=["a[1]"])
    assert text is not None
    assert "cannot tell a[1], d[4] and tool.x apart" in text
    assert "its tolerance (d[4]) (the prior) sets it, not the data" in text
    assert "free (no tolerance, so no prior holds them): the data leave tool.x undetermined " \
           "(std tool.x 22 mm)" in text  # fmt: skip
    assert "a[1] moved beyond 3 tolerances all the same" in text
    # No parameter named both as set by the prior and as moved.
    prior_clause = text.split("(the prior)")[0].rsplit(";", 1)[-1]
    assert "a[1]" not in prior_clause and "tool.x" not in prior_clause
    # When every undetermined parameter is held by its tolerance, the sentence is unchanged.
    held = [_story("d[4]", "not_determined", False), _story("d[6]", "not_determined", False)]
    assert summary_sentence([], held) == (
        "This campaign cannot tell d[4] and d[6] apart; their tolerances (the prior) set them, "
        "not the data"
    )
