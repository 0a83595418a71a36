"""What ``robcal demo`` and ``robcal study`` say: verdict sentences, the JSON object, the files.

The numbers come from :mod:`robcal.study`; this module turns them into plain sentences and
JSON-ready dictionaries, and writes the study's CSV and figure. It prints nothing; the CLI does.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from robcal.estimators import LABELS
from robcal.outputs import output_dir
from robcal.study import (
    SEED_TABLE3,
    StudyResult,
    StudyRow,
    SummaryRow,
    paired_wins,
)

#: How the paper's Table 3 names its rows (keys of :data:`robcal.study.SEED_TABLE3`).
PAPER_ROW_LABELS = {"before": "before", "ls": "LS", "ekf": "EKF", "ekf+rpf": "EKF+RPF"}

#: Every file :func:`write_study` writes: a folder holding any of them holds earlier results.
STUDY_FILES: tuple[str, ...] = ("study.csv", "study.png")

#: Ratio of a method's median with outliers to its median without, that counts as robust.
OUTLIER_TARGET = 1.5


def label(method: str) -> str:
    """What users read for ``method`` (:data:`robcal.estimators.LABELS`, else the name)."""
    return LABELS.get(method, method)


def verdict(res: StudyResult) -> list[str]:
    """Plain sentences: which method won on this data, and how the paper's claim fares."""
    fitted = {k: v for k, v in res.methods.items() if v.estimate is not None}
    if not fitted:
        return []
    win = min(fitted.values(), key=lambda m: m.validation_true.rms)
    lines = [
        f"On this data {label(win.method)} predicts the true distances best "
        f"({win.validation_true.rms:.4f} mm RMS)."
    ]
    hybrid, lm = fitted.get("ekf+rpf"), fitted.get("lm")
    if hybrid is not None and lm is not None:
        paper = SEED_TABLE3["ekf+rpf"]
        reached = (
            hybrid.validation_measured.mean <= paper["mean"]
            and hybrid.validation_measured.rms <= paper["rms"]
        )
        better = hybrid.validation_true.rms < lm.validation_true.rms
        lines.append(
            f"EKF+RPF: {hybrid.validation_measured.rms:.4f} mm RMS against measured distances, "
            f"{'within' if reached else 'outside'} the paper's own {paper['rms']:.4f} mm; against "
            f"the true distances it is {'better' if better else 'worse'} than LM "
            f"({hybrid.validation_true.rms:.4f} vs {lm.validation_true.rms:.4f} mm) and took "
            f"{hybrid.wall_s / max(lm.wall_s, 1e-9):.0f}x LM's time."
        )
    return lines


def _best_per_noise(summary: list[SummaryRow]) -> list[str]:
    """One sentence per noise model: the fitted method with the lowest median."""
    fitted = [r for r in summary if r.method != "before"]
    lines = []
    for kind in dict.fromkeys(r.noise for r in summary):
        best = min((r for r in fitted if r.noise == kind), key=lambda r: r.median)
        lines.append(f"{kind}: best median is {label(best.method)} ({best.median:.4f} mm).")
    return lines


def _hybrid_against_lm(summary: list[SummaryRow], rows: list[StudyRow]) -> list[str]:
    """One sentence per noise model: EKF+RPF against LM, medians and data set by data set."""
    by = {(r.method, r.noise): r for r in summary}
    lines = []
    for kind in dict.fromkeys(r.noise for r in summary):
        hybrid, lm = by.get(("ekf+rpf", kind)), by.get(("lm", kind))
        if hybrid is not None and lm is not None:
            wins, n = paired_wins(rows, "ekf+rpf", "lm", kind)
            lines.append(
                f"{kind}: EKF+RPF against LM, median {hybrid.median:.4f} vs {lm.median:.4f} mm; "
                f"EKF+RPF was closer to the truth on {wins} of {n} data sets, at "
                f"{hybrid.median_wall_s / max(lm.median_wall_s, 1e-9):.0f}x the time."
            )
    return lines


def _outlier_robustness(summary: list[SummaryRow]) -> list[str]:
    """The best method with outliers against its own median on Gaussian noise (if both ran)."""
    by = {(r.method, r.noise): r for r in summary}
    fitted = [r for r in summary if r.method != "before"]
    if not (
        any(r.noise == "gaussian_outliers" for r in fitted)
        and any(r.noise == "gaussian" for r in fitted)
    ):
        return []
    best = min((r for r in fitted if r.noise == "gaussian_outliers"), key=lambda r: r.median)
    clean = by.get((best.method, "gaussian"))
    if clean is None:
        return []
    ratio = best.median / clean.median
    return [
        f"With 5% outliers the best method, {label(best.method)}, has "
        f"{ratio:.2f}x its median without outliers (Gaussian noise of the same variance)"
        f": {'within' if ratio <= OUTLIER_TARGET else 'beyond'} the {OUTLIER_TARGET:g}x target."
    ]


def study_verdict(summary: list[SummaryRow], rows: list[StudyRow]) -> list[str]:
    """Plain sentences on a noise study: the best method per noise model, the paper's hybrid
    against LM data set by data set, and robustness to outliers."""
    return (
        _best_per_noise(summary) + _hybrid_against_lm(summary, rows) + _outlier_robustness(summary)
    )


def _method_json(res: StudyResult) -> dict[str, Any]:
    """Validation errors, wall time and convergence of every method (mm, s)."""
    return {
        name: {
            "validation_measured": m.validation_measured.as_dict(),
            "validation_true": m.validation_true.as_dict(),
            "fresh_true": m.fresh_true.as_dict(),
            "wall_s": m.wall_s,
            **(
                {"iterations": m.estimate.iterations, "converged": m.estimate.converged}
                if m.estimate is not None
                else {}
            ),
        }
        for name, m in res.methods.items()
    }


def study_json(res: StudyResult) -> dict[str, Any]:
    """The JSON object of ``robcal demo --json`` (lengths mm, angles rad, times s)."""
    return {
        "seed": res.seed,
        "rank": res.report.rank,
        "n_identify": res.scenario.n_identify,
        "n_validate": res.scenario.n_validate,
        "subset": list(res.subset),
        "subset_source": res.subset_source,
        "condition_number": res.report.condition_number,
        "noise": {"kind": res.scenario.noise.kind, "scale_mm": res.scenario.noise.scale},
        "anchor_mm": list(res.scenario.anchor),
        "units": "distances and lengths in mm, angles in rad, wall times in s",
        "methods": _method_json(res),
        "seed_table3": SEED_TABLE3,
        "parameters": [
            {
                "name": p.name,
                "unit": p.unit,
                "true_error": p.true,
                "identified_error": p.identified,
                "std": p.std,
                "z": p.z,
            }
            for p in res.parameters
        ],
    }


def write_study_csv(rows: Sequence[StudyRow], path: str | Path) -> Path:
    """Write one CSV row per method and data set, columns named as :class:`StudyRow`'s fields."""
    out = Path(path)
    with out.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow([f.name for f in fields(StudyRow)])
        for r in rows:
            writer.writerow([getattr(r, f.name) for f in fields(StudyRow)])
    return out


def write_study(
    rows: Sequence[StudyRow], out_dir: str | Path, force: bool = False
) -> tuple[Path, Path]:
    """Write ``study.csv`` and ``study.png`` into ``out_dir``, both or neither.

    Through :func:`robcal.outputs.output_dir`: earlier results (:data:`STUDY_FILES`) are refused
    with an :class:`~robcal.errors.InputError` unless ``force``; a failure, a full disk or
    Ctrl-C leaves ``out_dir`` as it was. Returns the final paths of the CSV and the PNG.
    """
    from robcal.report.plots import study_boxplot

    final = Path(out_dir)
    with output_dir(final, force, STUDY_FILES) as out:
        write_study_csv(rows, out / "study.csv")
        study_boxplot(rows, out / "study.png", noise_floor=None)
    return final / "study.csv", final / "study.png"
