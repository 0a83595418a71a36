"""What ``robcal compensate`` writes: the corrected joint commands as a CSV table."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robcal.compensation import Compensation


def write_compensation_csv(result: Compensation, path: str | Path) -> Path:
    """One row per target: ``j1..jN`` (deg), ``predicted_error_mm``, ``ok`` and ``reason``."""
    import pandas as pd

    frame = pd.DataFrame(
        np.degrees(result.q), columns=[f"j{k + 1}" for k in range(result.q.shape[1])]
    )
    frame["predicted_error_mm"] = result.predicted_error
    frame["ok"] = result.ok
    frame["reason"] = list(result.reasons)
    out = Path(path)
    frame.to_csv(out, index=False, float_format="%.10g")
    return out
