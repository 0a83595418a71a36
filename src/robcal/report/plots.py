"""Figures written to PNG files with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from numpy.typing import NDArray

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from robcal.estimators import LABELS
from robcal.study import StudyRow

FloatArray = NDArray[np.float64]


def study_boxplot(
    rows: Sequence[StudyRow], path: str | Path, noise_floor: float | None = None
) -> Path:
    """Box plot of the validation RMS against true distances: one panel per noise model.

    Parameters
    ----------
    rows : sequence of StudyRow
        From :func:`robcal.study.noise_study`.
    path : path of the PNG to write.
    noise_floor : float, optional
        Drawn as a dashed line (mm).
    """
    noises = list(dict.fromkeys(r.noise for r in rows))
    methods = [m for m in LABELS if any(r.method == m for r in rows)]
    fig, axes = plt.subplots(1, len(noises), figsize=(4.2 * len(noises), 4.4), sharey=True,
                             squeeze=False)  # fmt: skip
    for ax, noise in zip(axes[0], noises, strict=True):
        data = [[r.rms_true for r in rows if r.noise == noise and r.method == m] for m in methods]
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(methods) + 1), [LABELS[m] for m in methods], rotation=45,
                      ha="right")  # fmt: skip
        ax.set_yscale("log")
        ax.set_title(noise.replace("_", " + "))
        if noise_floor is not None:
            ax.axhline(noise_floor, color="grey", ls="--", lw=0.8)
        ax.grid(True, which="both", axis="y", alpha=0.3)
    axes[0][0].set_ylabel("validation RMS vs true distances (mm)")
    n_seeds = len({r.seed for r in rows})
    fig.suptitle(f"The paper's scenario, {n_seeds} seeds per noise model")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def validation_histograms(
    before: FloatArray, after: FloatArray, path: str | Path, quantity: str = "distance"
) -> Path:
    """Histograms of validation errors before and after calibration (mm).

    ``quantity`` is ``"distance"`` (signed errors) or ``"position"`` (error lengths).
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, errors, title, color in (
        (axes[0], before, "before (nominal model)", "tab:red"),
        (axes[1], after, "after calibration", "tab:green"),
    ):
        ax.hist(errors, bins=min(40, max(5, errors.size // 4)), color=color, alpha=0.8)
        rms = float(np.sqrt(np.mean(errors**2))) if errors.size else float("nan")
        ax.set_title(f"{title}: RMS {rms:.4f} mm")
        ax.set_xlabel("predicted - measured distance (mm)" if quantity == "distance"
                      else "|predicted - measured position| (mm)")  # fmt: skip
        ax.set_ylabel("poses")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def error_per_pose(
    rows: NDArray[np.intp],
    before: FloatArray,
    after: FloatArray,
    path: str | Path,
    quantity: str = "distance",
) -> Path:
    """Absolute validation error of each pose (by file row), before and after (mm, log scale)."""
    order = np.argsort(rows)
    fig, ax = plt.subplots(figsize=(10, 3.8))
    ax.semilogy(rows[order], np.abs(before[order]), "o", ms=3, color="tab:red", label="before")
    ax.semilogy(rows[order], np.abs(after[order]), "o", ms=3, color="tab:green", label="after")
    ax.set_xlabel("row in the data file")
    ax.set_ylabel(f"|{quantity} error| (mm)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def singular_values(values: FloatArray, rank: int, rtol: float, path: str | Path) -> Path:
    """Singular values of the scaled Jacobian, relative to the largest, with the tolerance."""
    rel = values / values[0]
    fig, ax = plt.subplots(figsize=(7, 3.8))
    colors = ["tab:blue" if i < rank else "tab:grey" for i in range(rel.size)]
    ax.bar(np.arange(1, rel.size + 1), np.maximum(rel, 1e-17), color=colors)
    ax.axhline(rtol, color="tab:red", ls="--", lw=0.8, label=f"rank tolerance {rtol:g}")
    ax.set_yscale("log")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value / largest")
    ax.set_title(f"identifiability: rank {rank} of {rel.size}")
    ax.legend()
    ax.grid(True, which="both", axis="y", alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
