"""Calibration/validation splits: parsing ``--split``, random hold-out and k-fold (as before),
blocked runs of the row order, whole groups of a column, and the words that describe them."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import DataError, InputError
from robcal.splits import BLOCKS, SplitSpec, blocked_folds, describe, parse_split, split

RANDOM, BLOCKED = SplitSpec("random"), SplitSpec("blocked")


def _runs(idx: np.ndarray) -> list[tuple[int, int]]:
    """``idx`` (sorted) as maximal runs of consecutive integers, (first, last)."""
    breaks = np.flatnonzero(np.diff(idx) != 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [idx.size - 1]])
    return [(int(idx[s]), int(idx[e])) for s, e in zip(starts, ends, strict=True)]


def _assert_partition(folds: list[np.ndarray], n: int) -> None:
    """Every pose in exactly one fold, each fold sorted and non-empty."""
    for f in folds:
        assert f.size and np.all(np.diff(f) > 0)
    np.testing.assert_array_equal(np.sort(np.concatenate(folds)), np.arange(n))


# --- parse_split -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "kind", "column", "label"),
    [("random", "random", None, "random"), ("blocked", "blocked", None, "blocked"),
     (" blocked ", "blocked", None, "blocked"), ("column:run", "column", "run", "column:run"),
     ("column: day 2 ", "column", "day 2", "column:day 2")],
)  # fmt: skip
def test_parse_split_reads_the_three_forms(
    text: str, kind: str, column: str | None, label: str
) -> None:
    """random, blocked and column:NAME (spaces around the name dropped) and their labels."""
    spec = parse_split(text)
    assert (spec.kind, spec.column, spec.label) == (kind, column, label)


@pytest.mark.parametrize("text", ["blocks", "column:", "column:  ", "Random", "", "col:run"])
def test_parse_split_refuses_anything_else_naming_the_three_forms(text: str) -> None:
    """Unknown forms, an empty column name and the wrong case are refused with the choices."""
    with pytest.raises(InputError, match=r"^--split: unknown .*random, blocked or column:NAME"):
        parse_split(text)


# --- random ------------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "holdout", "seed"), [(50, 0.2, 0), (37, 0.3, 5), (10, 0.01, 2)])
def test_random_holdout_is_one_permutation_as_before(n: int, holdout: float, seed: int) -> None:
    """The first round(holdout * n) (at least 1) of one permutation held out; fit rows sorted."""
    folds, fit = split(n, RANDOM, holdout, 0, seed)
    order = np.random.default_rng(seed).permutation(n)
    n_val = max(1, round(holdout * n))
    assert len(folds) == 1
    np.testing.assert_array_equal(folds[0], np.sort(order[:n_val]))
    np.testing.assert_array_equal(fit, np.sort(order[n_val:]))
    assert folds[0].dtype.kind == "i" and fit.dtype.kind == "i"


@pytest.mark.parametrize(("n", "k"), [(50, 5), (23, 4), (6, 3)])
def test_random_kfold_covers_every_pose_once_and_fits_on_all(n: int, k: int) -> None:
    """k folds, the array_split of one permutation, partition the poses; the fit uses all."""
    folds, fit = split(n, RANDOM, 0.2, k, 3)
    assert len(folds) == k
    _assert_partition(folds, n)
    order = np.random.default_rng(3).permutation(n)
    for f, expected in zip(folds, np.array_split(order, k), strict=True):
        np.testing.assert_array_equal(f, np.sort(expected))
    np.testing.assert_array_equal(fit, np.arange(n))


def test_kfold_of_one_is_a_holdout() -> None:
    """kfold <= 1 means a hold-out, the same as kfold 0."""
    for spec in (RANDOM, BLOCKED):
        one, zero = split(40, spec, 0.25, 1, 9), split(40, spec, 0.25, 0, 9)
        np.testing.assert_array_equal(one[0][0], zero[0][0])
        np.testing.assert_array_equal(one[1], zero[1])


@pytest.mark.parametrize(("spec", "n", "k"), [(RANDOM, 9, 5), (BLOCKED, 9, 5), (BLOCKED, 19, 0)])
def test_too_few_poses_for_the_folds_or_blocks(spec: SplitSpec, n: int, k: int) -> None:
    """Fewer than two poses per fold (or per block of a blocked hold-out) is a DataError."""
    with pytest.raises(DataError, match=rf"^runs\.csv: {n} poses are too few for"):
        split(n, spec, 0.2, k, 0, where="runs.csv")
    split(n + 1, spec, 0.2, k, 0)  # one more pose is enough


# --- blocked -----------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "holdout"), [(100, 0.2), (57, 0.3), (20, 0.1), (203, 0.5)])
def test_blocked_holdout_is_a_union_of_whole_runs(n: int, holdout: float) -> None:
    """Validation = round(holdout * BLOCKS) of the contiguous blocks; fit = everything else."""
    blocks = [tuple(b) for b in np.array_split(np.arange(n), BLOCKS)]
    for seed in range(6):
        folds, fit = split(n, BLOCKED, holdout, 0, seed)
        (val,) = folds
        held = [b for b in blocks if set(b) <= set(val.tolist())]
        assert len(held) == round(holdout * BLOCKS)
        np.testing.assert_array_equal(val, np.sort(np.concatenate(held)))
        np.testing.assert_array_equal(fit, np.setdiff1d(np.arange(n), val))
        # Each run of the validation set is one or more whole blocks.
        starts = {b[0] for b in blocks}
        ends = {b[-1] for b in blocks}
        assert all(s in starts and e in ends for s, e in _runs(val))


def test_blocked_holdout_is_reproducible_and_the_seed_matters() -> None:
    """One seed, one split; over a few seeds the held-out blocks differ."""
    a, b = split(120, BLOCKED, 0.2, 0, 4), split(120, BLOCKED, 0.2, 0, 4)
    np.testing.assert_array_equal(a[0][0], b[0][0])
    np.testing.assert_array_equal(a[1], b[1])
    seen = {tuple(split(120, BLOCKED, 0.2, 0, seed)[0][0].tolist()) for seed in range(8)}
    assert len(seen) > 1


def test_blocked_holdout_keeps_at_least_one_block_either_side() -> None:
    """A tiny hold-out still validates one block; a huge one still fits on one."""
    (val,), _ = split(100, BLOCKED, 0.01, 0, 1)
    assert val.size == 10
    (val,), fit = split(100, BLOCKED, 0.99, 0, 1)
    assert val.size == 90 and fit.size == 10


@pytest.mark.parametrize(("n", "k"), [(100, 5), (31, 4), (10, 5)])
def test_blocked_kfold_is_k_contiguous_folds(n: int, k: int) -> None:
    """k-fold blocked: the array_split of the row order, each fold one run; fit on all."""
    folds, fit = split(n, BLOCKED, 0.2, k, 0)
    assert len(folds) == k
    _assert_partition(folds, n)
    for f, expected in zip(folds, np.array_split(np.arange(n), k), strict=True):
        np.testing.assert_array_equal(f, expected)
        assert len(_runs(f)) == 1
    np.testing.assert_array_equal(fit, np.arange(n))
    # Seed-free: the row order decides.
    np.testing.assert_array_equal(np.concatenate(split(n, BLOCKED, 0.2, k, 99)[0]), np.arange(n))


def test_blocked_folds_are_contiguous_runs() -> None:
    """blocked_folds: k runs of the row order (5 by default), together every pose once."""
    folds = blocked_folds(23)
    assert len(folds) == 5
    _assert_partition(folds, 23)
    assert all(len(_runs(f)) == 1 for f in folds)
    assert [f.size for f in blocked_folds(10, 3)] == [4, 3, 3]


# --- by column ---------------------------------------------------------------------------------
COLUMN = SplitSpec("column", "run")


def _groups(sizes: list[int], labels: list[int] | None = None) -> np.ndarray:
    """Group labels, shuffled over the rows (groups need not be contiguous)."""
    labels = labels or list(range(len(sizes)))
    g = np.repeat(np.asarray(labels, dtype=np.intp), sizes)
    return np.random.default_rng(0).permutation(g)


@pytest.mark.parametrize("holdout", [0.01, 0.2, 0.5, 0.9, 0.99])
def test_column_holdout_moves_whole_groups_and_keeps_one_in_the_fit(holdout: float) -> None:
    """No group straddles fit and validation; at least one group is held, one stays fitted."""
    groups = _groups([7, 3, 12, 5, 9, 4], [10, 20, 30, 40, 50, 60])
    n = groups.size
    for seed in range(5):
        (val,), fit = split(n, COLUMN, holdout, 0, seed, groups=groups)
        assert set(groups[val]).isdisjoint(groups[fit])
        assert val.size and fit.size
        np.testing.assert_array_equal(np.sort(np.concatenate([val, fit])), np.arange(n))
        assert np.all(np.diff(val) > 0) and np.all(np.diff(fit) > 0)
        # Groups are held until the hold-out is reached (or only one group is left).
        assert val.size >= holdout * n or np.unique(groups[fit]).size == 1


def test_column_holdout_with_two_groups_holds_exactly_one() -> None:
    """Two groups: one validates, the other fits, whatever the hold-out."""
    groups = _groups([6, 14])
    for holdout in (0.05, 0.95):
        (val,), fit = split(20, COLUMN, holdout, 0, 0, groups=groups)
        assert np.unique(groups[val]).size == 1 and np.unique(groups[fit]).size == 1


@pytest.mark.parametrize("k", [2, 3, 6])
def test_column_kfold_folds_hold_whole_groups(k: int) -> None:
    """k folds, each a non-empty union of whole groups, together every pose once; fit on all."""
    groups = _groups([7, 3, 12, 5, 9, 4])
    n = groups.size
    folds, fit = split(n, COLUMN, 0.2, k, 1, groups=groups)
    assert len(folds) == k
    _assert_partition(folds, n)
    for f in folds:
        np.testing.assert_array_equal(f, np.flatnonzero(np.isin(groups, groups[f])))
    np.testing.assert_array_equal(fit, np.arange(n))


def test_column_split_errors_name_the_column() -> None:
    """One value only, or fewer groups than folds: DataError naming the file and the column."""
    with pytest.raises(DataError, match=r"^m\.csv: --split column:run has one value only"):
        split(10, COLUMN, 0.2, 0, 0, groups=np.full(10, 3, dtype=np.intp), where="m.csv")
    with pytest.raises(DataError, match=r"column:run has one value only"):
        split(10, COLUMN, 0.2, 4, 0, groups=np.zeros(10, dtype=np.intp), where="m.csv")
    with pytest.raises(DataError, match=r"^m\.csv: --split column:run has 3 groups, fewer than 4"):
        split(12, COLUMN, 0.2, 4, 0, groups=_groups([4, 4, 4]), where="m.csv")
    split(12, COLUMN, 0.2, 3, 0, groups=_groups([4, 4, 4]))  # as many groups as folds: fine
    with pytest.raises(InputError, match="needs the column's values"):
        split(12, COLUMN, 0.2, 0, 0)


# --- describe ----------------------------------------------------------------------------------
def test_describe_says_how_the_poses_were_split() -> None:
    """Hold-outs give the count and the kind; k-folds the kind (or the column)."""
    folds, _ = split(100, RANDOM, 0.2, 0, 0)
    text = describe(RANDOM, 0.2, 0, folds)
    assert "20 poses" in text and "20%" in text and "random" in text and "blocked" not in text
    folds, _ = split(100, BLOCKED, 0.3, 0, 0)
    text = describe(BLOCKED, 0.3, 0, folds)
    assert "30 poses" in text and "blocked" in text and "random" not in text
    groups = _groups([30, 30, 40])
    folds, _ = split(100, COLUMN, 0.2, 0, 0, groups=groups)
    text = describe(COLUMN, 0.2, 0, folds)
    assert f"{folds[0].size} poses" in text and "'run'" in text
    assert describe(RANDOM, 0.2, 5, []) == "5-fold cross-validation, random"
    assert describe(BLOCKED, 0.2, 4, []) == "4-fold cross-validation, blocked"
    assert describe(COLUMN, 0.2, 3, []) == "3-fold cross-validation, by run"
