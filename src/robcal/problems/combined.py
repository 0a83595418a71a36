"""Several measurement sets of one robot in one problem, each weighted by its sigma.

A :class:`CombinedProblem` stacks any problems that share one robot (draw-wire distances,
tracker positions, pair distances, 6D poses): its residuals are each part's
``(predicted - measured) / sigma``, hence dimensionless, and its parameters are the robot's
followed by every part's own.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.parameters import Parameter, ParameterSpace
from robcal.problems.base import ProblemBase, check_rows
from robcal.problems.protocols import ResidualsOfRows
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def _joined(parts: Sequence[ProblemBase]) -> tuple[list[Parameter], list[NDArray[np.intp]]]:
    """The combined records (robot first, then each part's own) and each part's column map."""
    robot = parts[0].robot
    k = parts[0].chain.n_parameters
    records = list(parts[0].space.records[:k])
    names = {r.name for r in records}
    maps = []
    for part in parts:
        if not np.array_equal(part.robot.to_vector(), robot.to_vector()):
            raise InputError("every part must start from the same robot")
        if [r.name for r in part.space.records[:k]] != [r.name for r in records[:k]]:
            raise InputError("every part must have the same joint blocks")
        own = part.space.records[k:]
        clash = [r.name for r in own if r.name in names]
        if clash:
            raise InputError(
                f"two parts both have parameters {clash}; give each instrument its own "
                "names (e.g. one DistanceStations for several anchors)"
            )
        maps.append(np.concatenate([np.arange(k), len(records) + np.arange(len(own))]))
        records += own
        names |= {r.name for r in own}
    return records, maps


class CombinedProblem(ProblemBase):
    """Several measurement sets of one robot, each weighted by its standard deviation.

    Parameters
    ----------
    parts : sequence of problems
        Any :class:`~robcal.problems.protocols.CalibrationProblem` built on :class:`ProblemBase`
        (readings, pairs, poses, even another combination). They must share the robot (the
        first one's is used) and have distinct instrument parameter names.
    sigmas : sequence of float or None
        Standard deviation of each part's readings (mm); residuals are divided by it. ``None``
        takes the part's own stated sigmas (e.g. a 6D part's separate position and angle ones).
    free : sequence of str
        Free parameters, from the robot's and every part's instrument names.
    """

    weighted = True

    def __init__(
        self, parts: Sequence[ProblemBase], sigmas: Sequence[float | None], free: Sequence[str]
    ) -> None:
        if not parts or len(parts) != len(sigmas):
            raise InputError("give one sigma per part, and at least one part")
        if any(s is not None and s <= 0 for s in sigmas):
            raise InputError(f"every sigma must be positive (mm), got {list(sigmas)}")
        self.parts = tuple(parts)
        self.sigmas = tuple(None if s is None else float(s) for s in sigmas)
        records, self._maps = _joined(self.parts)
        self.robot = self.parts[0].robot
        self.chain = self.parts[0].chain
        self.instrument = " and ".join(dict.fromkeys(p.instrument for p in self.parts))
        self.frame_note = "; ".join(dict.fromkeys(p.frame_note for p in self.parts))
        self._starts = np.cumsum([0] + [p.n_measurements for p in self.parts]).astype(np.intp)
        self.space = ParameterSpace(records, tuple(free))

    @property
    def n_measurements(self) -> int:
        """Readings of every part."""
        return int(self._starts[-1])

    @property
    def reading_sigma(self) -> FloatArray:
        """Each row's sigma: its part's given sigma, or the part's own stated one."""
        return np.concatenate([
            p.reading_sigma if s is None else np.full(p.n_measurements, s)
            for p, s in zip(self.parts, self.sigmas, strict=True)
        ])  # fmt: skip

    @property
    def characteristic_length(self) -> float:
        """The largest of the parts' characteristic lengths (mm)."""
        return max(p.characteristic_length for p in self.parts)

    def split_part(self, full: ArrayLike, k: int) -> FloatArray:
        """Part ``k``'s own full parameter vector taken from a combined one."""
        return np.asarray(np.asarray(full, dtype=np.float64)[self._maps[k]])

    def split(self, full: ArrayLike) -> tuple[Robot, tuple[FloatArray, ...]]:
        """The robot and each part's full vector."""
        parts = tuple(self.split_part(full, k) for k in range(len(self.parts)))
        return self.parts[0].split(parts[0])[0], parts

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """Every part's unweighted residuals, stacked, and their Jacobian for every parameter."""
        res, jacs = [], []
        for part, m in zip(self.parts, self._maps, strict=True):
            r, Jp = part.raw_residuals(full[m], jac)
            res.append(r)
            if Jp is not None:
                J = np.zeros((part.n_measurements, full.size))
                J[:, m] = Jp
                jacs.append(J)
        return np.concatenate(res), (np.vstack(jacs) if jac else None)

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Unweighted residuals of many full vectors, by rows, part by part."""
        parts = [p.raw_residuals_many(full[:, m]) for p, m in zip(self.parts, self._maps,
                                                                   strict=True)]  # fmt: skip
        starts = self._starts

        def residuals(rows: ArrayLike | None = None) -> FloatArray:
            idx = check_rows(rows, self.n_measurements)
            part_of = np.searchsorted(starts, idx, side="right") - 1
            out = np.empty((full.shape[0], idx.size))
            for k in np.unique(part_of):
                sel = np.flatnonzero(part_of == k)
                out[:, sel] = parts[k](idx[sel] - starts[k])
            return out

        return residuals


class CombinedPiece(ProblemBase):
    """Some rows of one part of a :class:`CombinedProblem` (a run of a large part's poses), in
    the combination's parameter layout and weighting: what a streamed pass reduces one piece at
    a time (:func:`robcal.problems.streamed.chunks`).

    Parameters
    ----------
    whole : CombinedProblem
    k : int
        The part.
    rows : ProblemBase
        Those rows of part ``k`` as a problem of the part's own layout (e.g. a
        :class:`~robcal.problems.readings.ReadingsProblem` run of its poses).
    """

    weighted = True

    def __init__(self, whole: CombinedProblem, k: int, rows: ProblemBase) -> None:
        self.space = whole.space
        self.robot = whole.robot
        self.chain = whole.chain
        self.instrument = rows.instrument
        self.frame_note = rows.frame_note
        self.rows = rows
        self._map = whole._maps[k]
        self._sigma = whole.sigmas[k]
        self._n_total = len(whole.space.records)

    @property
    def n_measurements(self) -> int:
        """Readings of these rows."""
        return int(self.rows.n_measurements)

    @property
    def reading_sigma(self) -> FloatArray:
        """Each reading's sigma, as the combination weighs it."""
        if self._sigma is None:
            return self.rows.reading_sigma
        return np.full(self.n_measurements, self._sigma)

    @property
    def characteristic_length(self) -> float:
        """The part's characteristic length (mm)."""
        return self.rows.characteristic_length

    def split(self, full: ArrayLike) -> tuple[Robot, object]:
        """The robot and the part's own vector, as its rows' problem splits them."""
        x = np.asarray(full, dtype=np.float64)
        return self.rows.split(x[self._map])

    def raw_residuals(self, full: FloatArray, jac: bool) -> tuple[FloatArray, FloatArray | None]:
        """These rows' unweighted residuals and their Jacobian for every combined parameter."""
        r, Jp = self.rows.raw_residuals(full[self._map], jac)
        if Jp is None:
            return r, None
        J = np.zeros((r.size, full.size))
        J[:, self._map] = Jp
        return r, J

    def raw_residuals_many(self, full: FloatArray) -> ResidualsOfRows:
        """Unweighted residuals of many full vectors, by rows."""
        return self.rows.raw_residuals_many(full[:, self._map])
