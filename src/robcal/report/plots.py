"""Figures written to PNG files with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from robcal.study import StudyRow

LABELS = {
    "before": "before",
    "ls": "LS (1 step)",
    "lm": "LM",
    "lm_robust": "robust LM",
    "ekf": "EKF",
    "rpf": "RPF",
    "ekf+rpf": "EKF+RPF",
}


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
    fig.suptitle(f"Seed scenario, {n_seeds} seeds per noise model")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
