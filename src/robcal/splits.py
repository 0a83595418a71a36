"""How a campaign's poses are split into calibration and validation: random, blocked, by column.

A random split validates each pose against its neighbours when the poses were recorded along a
trajectory (a pose 2 mm from the next one is no test of the model), so robcal also offers
*blocked* splits, contiguous runs of the file's row order, and splits by the values of a column
(a run, a day, a station): whole groups are held out. :func:`split` returns the validation
folds and the poses the fit uses, as indices into the dataset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError, InputError

IntArray = NDArray[np.intp]

#: Contiguous blocks a blocked hold-out cuts the row order into; it holds out
#: ``round(holdout * BLOCKS)`` of them, chosen at random.
BLOCKS = 10


@dataclass(frozen=True)
class SplitSpec:
    """A parsed ``--split``: ``kind`` is ``random``, ``blocked`` or ``column``."""

    kind: str
    column: str | None = None

    @property
    def label(self) -> str:
        """``random``, ``blocked`` or ``column:NAME``."""
        return f"column:{self.column}" if self.kind == "column" else self.kind


def parse_split(text: str) -> SplitSpec:
    """``random``, ``blocked`` or ``column:NAME``.

    Raises
    ------
    InputError
        For anything else, listing the three forms.
    """
    t = text.strip()
    if t in ("random", "blocked"):
        return SplitSpec(t)
    if t.startswith("column:") and t[len("column:") :].strip():
        return SplitSpec("column", t[len("column:") :].strip())
    raise InputError(f"--split: unknown {text!r}; expected random, blocked or column:NAME")


def _groups_to_folds(
    groups: NDArray[np.intp], n_folds: int, rng: np.random.Generator
) -> list[IntArray]:
    """Folds that each hold whole groups, groups shuffled then dealt round-robin."""
    labels = np.unique(groups)
    order = rng.permutation(labels)
    return [np.flatnonzero(np.isin(groups, order[k::n_folds])) for k in range(n_folds)]


def split(
    n_poses: int,
    spec: SplitSpec,
    holdout: float,
    kfold: int,
    seed: int,
    groups: NDArray[np.intp] | None = None,
    where: str = "",
) -> tuple[list[IntArray], IntArray]:
    """Validation folds and the poses the fit uses (indices, each sorted).

    Parameters
    ----------
    n_poses : int
    spec : SplitSpec
    holdout : float
        Fraction held out when ``kfold <= 1``.
    kfold : int
        k-fold cross-validation when greater than 1: the fit then uses every pose.
    seed : int
    groups : array of int, optional
        One group per pose, for ``column`` splits.
    where : str
        The data file, for messages.
    """
    rng = np.random.default_rng(seed)
    k = kfold if kfold > 1 else 0
    if spec.kind == "random":
        order = rng.permutation(n_poses)
        if k:
            _enough(n_poses, 2 * k, f"{k} folds", where)
            return [np.sort(f) for f in np.array_split(order, k)], np.arange(n_poses)
        n_val = max(1, round(holdout * n_poses))
        return [np.sort(order[:n_val])], np.sort(order[n_val:])
    if spec.kind == "blocked":
        blocks = np.array_split(np.arange(n_poses), k or BLOCKS)
        _enough(n_poses, 2 * (k or BLOCKS), f"{k or BLOCKS} blocks", where)
        if k:
            return blocks, np.arange(n_poses)
        n_val = min(BLOCKS - 1, max(1, round(holdout * BLOCKS)))
        held = np.sort(rng.choice(BLOCKS, n_val, replace=False))
        val = np.concatenate([blocks[b] for b in held])
        return [val], np.setdiff1d(np.arange(n_poses), val)
    if groups is None:
        raise InputError("a column split needs the column's values")
    n_groups = np.unique(groups).size
    if n_groups < 2:
        raise DataError(f"{where}: --split column:{spec.column} has one value only; a split by "
                        "column needs at least two groups")  # fmt: skip
    if k:
        if n_groups < k:
            raise DataError(f"{where}: --split column:{spec.column} has {n_groups} groups, "
                            f"fewer than {k} folds")  # fmt: skip
        return _groups_to_folds(groups, k, rng), np.arange(n_poses)
    labels = rng.permutation(np.unique(groups))
    held_labels: list[int] = []
    for label in labels[:-1]:  # at least one group stays in the fit
        if np.isin(groups, held_labels).sum() >= holdout * n_poses:
            break
        held_labels.append(int(label))
    val = np.flatnonzero(np.isin(groups, held_labels))
    return [val], np.setdiff1d(np.arange(n_poses), val)


def _enough(n_poses: int, need: int, what: str, where: str) -> None:
    if n_poses < need:
        raise DataError(f"{where}: {n_poses} poses are too few for {what}")


def blocked_folds(n_poses: int, k: int = 5) -> list[IntArray]:
    """``k`` contiguous folds of the row order (for the prior-strength curve)."""
    return list(np.array_split(np.arange(n_poses), k))


def describe(spec: SplitSpec, holdout: float, kfold: int, folds: list[IntArray]) -> str:
    """Words for the validation: ``"blocked hold-out of 200 poses (2 of 10 runs)"``..."""
    if kfold > 1:
        what = {"random": "random", "blocked": "blocked", "column": f"by {spec.column}"}
        return f"{kfold}-fold cross-validation, {what[spec.kind]}"
    n = len(folds[0])
    if spec.kind == "random":
        return f"hold-out of {n} poses, {holdout:.0%}, random"
    if spec.kind == "blocked":
        return f"hold-out of {n} poses, {holdout:.0%}, blocked (contiguous runs of the row order)"
    return f"hold-out of {n} poses, whole groups of column {spec.column!r}"
