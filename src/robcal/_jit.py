"""Whether numba's on-disk cache already holds robcal's compiled kernels.

The kernels (:mod:`robcal._kernels`, the filters' draws) are compiled with ``cache=True``: the
first run of an installation compiles them (several seconds), later runs load them. The CLI
asks :func:`cold_kernels` before a command so that the first run can say why it is slow. The
check reads numba's small cache index files; it does not import or compile anything else.
"""

from __future__ import annotations

#: The kernels every computing command calls; when one of them is not cached, the run compiles.
ALWAYS_USED = ("tool_points", "tool_point_jacobian")


def cold_kernels() -> list[str]:
    """Names of :data:`ALWAYS_USED` kernels whose compiled code is not in numba's cache.

    Empty when all are cached, and also when numba's cache cannot be inspected (its layout is
    numba's own): then nothing is announced rather than something wrong.
    """
    from robcal import _kernels

    cold = []
    for name in ALWAYS_USED:
        try:
            index = getattr(_kernels, name)._cache._cache_file._load_index()
        except (AttributeError, OSError, ValueError, EOFError):
            return []
        if not index:
            cold.append(name)
    return cold
