"""What ``robcal compensate`` writes: the corrected joint commands as a CSV table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robcal.compensation import Compensation
from robcal.outputs import output_file


def write_compensation_csv(
    result: Compensation,
    path: str | Path,
    rows: NDArray[np.intp] | None = None,
    others: Mapping[str, Sequence[object]] | None = None,
) -> Path:
    """One row per target: ``row`` (the target's row in its file, header = 1, when ``rows`` is
    given), the targets file's ``others`` columns as read (a program's name), ``j1..jN``
    (deg), ``predicted_error_mm``, ``ok`` and ``reason``.

    Written to a temporary file beside ``path`` and renamed over it when complete
    (:func:`robcal.outputs.output_file`): a failure or a full disk leaves ``path`` as it was and
    raises a one-line :class:`~robcal.errors.InputError`. Returns ``path``.
    """
    import pandas as pd

    frame = pd.DataFrame(
        np.degrees(result.q), columns=[f"j{k + 1}" for k in range(result.q.shape[1])]
    )
    ours = {*frame.columns, "row", "predicted_error_mm", "ok", "reason"}
    for k, (name, cells) in enumerate((others or {}).items()):
        frame.insert(k, name if name not in ours else f"{name}_target", list(cells))
    if rows is not None:
        frame.insert(0, "row", np.asarray(rows, dtype=np.int64))
    frame["predicted_error_mm"] = result.predicted_error
    frame["ok"] = result.ok
    frame["reason"] = list(result.reasons)
    with output_file(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.10g")
    return Path(path)
