"""robcal.splits at its limits: how many groups a column hold-out takes, the smallest campaigns
each split accepts, and its messages word for word."""

from __future__ import annotations

import numpy as np
import pytest

from robcal.errors import DataError, InputError
from robcal.splits import BLOCKS, SplitSpec, describe, split

RANDOM, BLOCKED, RUN = SplitSpec("random"), SplitSpec("blocked"), SplitSpec("column", "run")


def test_a_column_hold_out_stops_at_the_first_group_that_reaches_the_fraction() -> None:
    """Five runs of ten poses and a 20% hold-out: one run (ten poses, exactly 20%) is enough."""
    groups = np.repeat(np.arange(5), 10)
    for seed in range(5):
        folds, fit = split(50, RUN, 0.2, 0, seed, groups)
        held = np.unique(groups[folds[0]])
        assert held.size == 1 and folds[0].size == 10
        assert np.array_equal(np.sort(np.concatenate([folds[0], fit])), np.arange(50))
    # one pose more than a run's worth: a second run is needed
    folds, _ = split(50, RUN, 0.2 + 1e-9, 0, 0, groups)
    assert np.unique(groups[folds[0]]).size == 2


def test_a_column_hold_out_always_keeps_one_group_to_fit() -> None:
    groups = np.repeat(np.arange(3), 4)
    folds, fit = split(12, RUN, 0.99, 0, 0, groups)
    assert folds[0].size == 8 and np.unique(groups[fit]).size == 1


def test_the_smallest_campaigns_each_split_takes() -> None:
    assert len(split(10, RANDOM, 0.2, 5, 0)[0]) == 5  # 2 per fold
    with pytest.raises(DataError) as err:
        split(9, RANDOM, 0.2, 5, 0)
    assert str(err.value) == ": 9 poses are too few for 5 folds"
    assert len(split(6, BLOCKED, 0.2, 3, 0, where="d.csv")[0]) == 3
    with pytest.raises(DataError) as err:
        split(5, BLOCKED, 0.2, 3, 0, where="d.csv")
    assert str(err.value) == "d.csv: 5 poses are too few for 3 blocks"
    assert len(split(2 * BLOCKS, BLOCKED, 0.2, 0, 0)[0]) == 1
    with pytest.raises(DataError) as err:
        split(2 * BLOCKS - 1, BLOCKED, 0.2, 0, 0, where="d.csv")
    assert str(err.value) == f"d.csv: {2 * BLOCKS - 1} poses are too few for {BLOCKS} blocks"


def test_column_split_messages() -> None:
    with pytest.raises(InputError) as err:
        split(10, RUN, 0.2, 0, 0)
    assert str(err.value) == "a column split needs the column's values"
    with pytest.raises(DataError) as err:
        split(10, RUN, 0.2, 0, 0, np.zeros(10, dtype=np.intp), "d.csv")
    assert str(err.value) == ("d.csv: --split column:run has one value only; a split by column "
                              "needs at least two groups")  # fmt: skip


def test_describe_tells_a_hold_out_from_a_k_fold() -> None:
    folds = [np.arange(4)]
    assert describe(RANDOM, 0.2, 0, folds) == "hold-out of 4 poses, 20%, random"
    assert describe(RANDOM, 0.2, 1, folds) == "hold-out of 4 poses, 20%, random"
    assert describe(RANDOM, 0.2, 2, folds) == "2-fold cross-validation, random"
    assert describe(BLOCKED, 0.2, 2, folds) == "2-fold cross-validation, blocked"
    assert describe(RUN, 0.2, 3, folds) == "3-fold cross-validation, by run"
