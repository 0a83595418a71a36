"""What ``robcal identifiability --json`` prints: the analysis as one JSON-ready dictionary."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from robcal.identifiability import IdentifiabilityReport


def identifiability_json(
    report: IdentifiabilityReport, robot: str, poses: int, anchor_mm: Sequence[float]
) -> dict[str, Any]:
    """Candidates, singular values, rank, chosen subset and why each other candidate is out.

    Parameters
    ----------
    report : IdentifiabilityReport
    robot : str
        The robot's name.
    poses : int
        Number of random poses analysed.
    anchor_mm : sequence of 3 floats
        The anchor (mm).
    """
    return {
        "robot": robot,
        "poses": poses,
        "anchor_mm": list(anchor_mm),
        "candidates": list(report.candidates),
        "singular_values": report.singular_values.tolist(),
        "rank": report.rank,
        "rtol": report.rtol,
        "chosen": list(report.chosen),
        "condition_number": report.condition_number,
        "eliminated": [
            {"name": e.name, "partners": [list(p) for p in e.partners], "reason": e.reason}
            for e in report.eliminated
        ],
    }
