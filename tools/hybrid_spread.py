"""How far the demo's EKF+RPF row can move between machines: the hybrid on the demo's data
(``robcal demo``, seed 0) with 20 other random streams of its filters.

The hybrid's particle filter is chaotic in round-off: a last-bit difference (another CPU, BLAS
kernel or BLAS build) sends its resampling down another path, which is statistically the same
as running it with another random stream. ``docs/tutorials/paper-study.md`` states the row
with the spread this script prints (``python tools/hybrid_spread.py``, about a minute);
``robcal demo`` on any machine prints one draw from it.
"""

from __future__ import annotations

import numpy as np

from robcal import study
from robcal.io import load_robot

STREAMS = 20


def main() -> None:
    nominal = load_robot("er20_c10")
    real = np.random.default_rng
    rows = []
    for k in range(STREAMS):

        def stream(seed=None, _k=k):  # type: ignore[no-untyped-def]
            # run_seed_study seeds each method with default_rng([seed, i]): give it another one
            if isinstance(seed, list) and len(seed) == 2:
                return real([seed[0], 1000 + _k, seed[1]])
            return real(seed)

        study.np.random.default_rng = stream  # type: ignore[assignment]
        try:
            res = study.run_seed_study(nominal, seed=0, methods=("ekf+rpf",))
        finally:
            study.np.random.default_rng = real  # type: ignore[assignment]
        m, t = res.methods["ekf+rpf"].validation_measured, res.methods["ekf+rpf"].validation_true
        rows.append((m.max, m.mean, m.rms, t.rms))
        print(f"stream {k:2d}: max {m.max:.4f}  mean {m.mean:.4f}  RMS {m.rms:.4f}  "
              f"RMS vs true {t.rms:.4f} mm", flush=True)  # fmt: skip
    a = np.array(rows)
    for label, values in (("min", a.min(0)), ("median", np.median(a, 0)), ("max", a.max(0))):
        print(f"{label:>6}: " + "  ".join(f"{v:.4f}" for v in values))


if __name__ == "__main__":
    main()
