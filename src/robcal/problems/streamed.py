"""A problem's readings reduced to a small triangular factor, chunk by chunk of poses.

Least squares needs the Jacobian ``J`` (m, n) and the residuals ``r`` (m,) only through the
upper-triangular factor ``R`` of the stacked matrix ``[J | r]``: if ``[J | r] = Q R``, then
``J^T J = R_11^T R_11``, ``J^T r = R_11^T z`` and ``|r|^2 = |z|^2 + rho^2``, where ``R_11`` is
the leading ``n x n`` block, ``z`` the first ``n`` entries of the last column and ``rho`` the
corner. ``R`` is found one chunk of poses at a time (a tall-skinny QR: each chunk's factor, then
the factor of the running factor stacked on it), so the full Jacobian is never held, and it is
as accurate as a QR of the whole matrix: no normal equations are formed, whose condition number
is the square of the Jacobian's.

The factor keeps what :mod:`robcal.identifiability` needs as well: ``J = Q R_11`` with ``Q``
orthonormal, so singular values, the distance of a column to the span of others and the
coefficients that combine columns are the same for ``R_11`` as for ``J``. The factor of a
subset of the columns comes from the factor of all of them (:meth:`Reduced.columns`), without a
new pass over the data.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack
from threadpoolctl import threadpool_limits

from robcal.problems.combined import CombinedPiece, CombinedProblem
from robcal.problems.protocols import CalibrationProblem
from robcal.problems.readings import Problem

FloatArray = NDArray[np.float64]

#: Poses per chunk: small enough that a chunk's Jacobian stays in cache-sized memory (a few MB),
#: large enough that the per-chunk Python overhead is negligible.
CHUNK_POSES = 8192


def one_thread() -> Any:
    """A context in which BLAS and LAPACK run on one thread."""
    return threadpool_limits(1, "blas")


def _triangle(A: FloatArray) -> FloatArray:
    """The upper-triangular factor of ``A`` (k, c), shape (min(k, c), c); ``A`` is overwritten.

    LAPACK's Householder QR; a Fortran-ordered array is factored in place. Callers that
    factor many tall, narrow pieces hold BLAS to one thread (:func:`one_thread`): there the
    threads only contend (eight times slower on two busy cores).
    """
    F = np.asfortranarray(A)
    qr, _, _, info = lapack.dgeqrf(F, overwrite_a=1)
    if info != 0:
        raise ValueError(f"LAPACK dgeqrf failed (info {info})")
    out: FloatArray = np.triu(qr[: min(A.shape[0], A.shape[1])])
    return out


@dataclass(frozen=True)
class Reduced:
    """The triangular factor of ``[J | r]`` over ``m`` rows.

    Attributes
    ----------
    names : tuple of str
        The columns of ``J``, in order.
    R : array of shape (n + 1, n + 1)
        Upper triangular (rows beyond the data's rank are zero).
    m : int
        Rows (readings) reduced.
    """

    names: tuple[str, ...]
    R: FloatArray
    m: int

    @property
    def n(self) -> int:
        """Columns of ``J``."""
        return len(self.names)

    @property
    def factor(self) -> FloatArray:
        """``R_11`` (n, n): a matrix with the column geometry of ``J``."""
        return self.R[: self.n, : self.n]

    @property
    def z(self) -> FloatArray:
        """``Q^T r`` (n,)."""
        return self.R[: self.n, self.n]

    @property
    def sum_of_squares(self) -> float:
        """``|r|^2``."""
        return float(self.R[:, self.n] @ self.R[:, self.n])

    def columns(self, names: Sequence[str]) -> Reduced:
        """The factor of ``[J[:, names] | r]``: of the columns of these rows' Jacobian."""
        idx = [self.names.index(n) for n in names] + [self.n]
        return Reduced(tuple(names), _triangle(np.array(self.R[:, idx])), self.m)

    def merged(self, other: Reduced) -> Reduced:
        """The factor of both sets of rows (same columns)."""
        if other.names != self.names:
            raise ValueError("only factors of the same columns can be merged")
        return Reduced(self.names, _square(np.vstack([self.R, other.R])), self.m + other.m)


def _square(stacked: FloatArray) -> FloatArray:
    """The (c, c) factor of ``stacked`` (k, c), zero-padded when k < c."""
    c = stacked.shape[1]
    R = _triangle(np.array(stacked))
    if R.shape[0] < c:
        R = np.vstack([R, np.zeros((c - R.shape[0], c))])
    return R


def merge(parts: Sequence[Reduced]) -> Reduced:
    """The factor of every part's rows (same columns), in one QR of the stacked factors."""
    if not parts:
        raise ValueError("nothing to merge")
    names = parts[0].names
    if any(p.names != names for p in parts):
        raise ValueError("only factors of the same columns can be merged")
    return Reduced(names, _square(np.vstack([p.R for p in parts])), sum(p.m for p in parts))


def chunks(problem: CalibrationProblem, size: int = CHUNK_POSES) -> list[CalibrationProblem]:
    """``problem`` as consecutive pieces whose readings, stacked, are ``problem``'s.

    A :class:`~robcal.problems.readings.Problem` is cut into runs of ``size`` poses (views of
    its arrays, not copies); a :class:`~robcal.problems.combined.CombinedProblem` into its
    parts, each cut so (:class:`~robcal.problems.combined.CombinedPiece`); any other problem
    is one piece.
    """
    if isinstance(problem, CombinedProblem):
        return [CombinedPiece(problem, k, piece) for k, part in enumerate(problem.parts)
                for piece in _runs(part, size)]  # fmt: skip
    return _runs(problem, size)


def _runs(problem: Any, size: int) -> list[Any]:
    """A readings problem in runs of ``size`` poses (each with ``problem``'s records); any other
    problem whole."""
    if not isinstance(problem, Problem) or problem.n_poses <= size:
        return [problem]
    k = problem.model.n_outputs
    out: list[Any] = []
    for a in range(0, problem.n_poses, size):
        b = min(a + size, problem.n_poses)
        chain = problem.chain
        data = chain.with_poses(np.arange(a, b)).pose_data if chain.pose_data else {}
        piece = Problem(problem.robot, problem.model, problem.q[a:b],
                        problem.measured[a * k : b * k], problem.free, problem.station[a:b],
                        blocks=problem.chain.blocks, pose_data=data)  # fmt: skip
        piece.space = problem.space
        out.append(piece)
    return out


@dataclass
class Stream:
    """A problem and its pieces, for passes over its readings.

    Attributes
    ----------
    problem : CalibrationProblem
    pieces : list of CalibrationProblem
        :func:`chunks` of ``problem``; each follows ``problem``'s free set.
    passes : int
        Passes with the Jacobian made so far (for the tests and benchmarks).
    """

    problem: CalibrationProblem
    pieces: list[CalibrationProblem]
    passes: int = 0

    @classmethod
    def of(cls, problem: CalibrationProblem, size: int = CHUNK_POSES) -> Stream:
        """The pieces of ``problem``."""
        return cls(problem, chunks(problem, size))

    def with_free(self, free: Sequence[str]) -> Stream:
        """The same pieces with another free set (the pass count carried on)."""
        return Stream(self.problem.with_free(free), [p.with_free(free) for p in self.pieces],
                      self.passes)  # fmt: skip

    def _pieces(self) -> Iterator[CalibrationProblem]:
        free = tuple(self.problem.free)
        for piece in self.pieces:
            yield piece if tuple(piece.free) == free else piece.with_free(free)

    def reduce(self, delta: ArrayLike) -> tuple[Reduced, FloatArray]:
        """The factor of ``[J | r]`` at the free errors ``delta``, and the residuals (m,).

        Residuals and Jacobian are those of :meth:`residuals_and_jacobian` (weighted when the
        problem is), one piece at a time.
        """
        d = np.asarray(delta, dtype=np.float64)
        residuals: list[FloatArray] = []
        with one_thread():
            R = self._factor(d, residuals)
        self.passes += 1
        r = np.concatenate(residuals)
        return Reduced(tuple(self.problem.free), _square(R), int(r.size)), r

    def _factor(self, d: FloatArray, residuals: list[FloatArray]) -> FloatArray:
        n = self.problem.n_free
        R = np.zeros((0, n + 1))
        for piece in self._pieces():
            r, J = piece.residuals_and_jacobian(d)
            residuals.append(r)
            top = R.shape[0]
            A = np.empty((top + r.size, n + 1), order="F")  # the running factor on top
            A[:top] = R
            A[top:, :n] = J
            A[top:, n] = r
            R = _triangle(A)
        return R

    def residuals(self, delta: ArrayLike) -> FloatArray:
        """The residuals at ``delta`` (m,), without the Jacobian (the model alone)."""
        return np.asarray(self.problem.residuals(np.asarray(delta, dtype=np.float64)))
