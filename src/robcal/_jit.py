"""Whether numba's on-disk cache already holds robcal's compiled kernels.

The kernels (:mod:`robcal._kernels`, the filters' draws) are compiled with ``cache=True``: the
first run of an installation compiles them (several seconds), later runs load them. The CLI
asks :func:`cold_kernels` before a command so that the first run can say why it is slow. The
check reads numba's small cache index files; it does not import or compile anything else.
:func:`warm_kernels` then compiles them, so that the notice stands where the time goes.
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


def warm_kernels() -> float:
    """Compile (or load from the cache) the :data:`ALWAYS_USED` kernels now, on one pose of the
    built-in ER20-C10, and return the seconds it took.

    The CLI calls it on a cold cache, under its compile notice, so that the compile happens
    while the notice (and on a terminal its spinner) is shown, not inside the command's work.
    """
    import time

    import numpy as np

    from robcal.io import load_robot
    from robcal.kinematics import tool_point_jacobian, tool_points

    start = time.perf_counter()
    robot = load_robot("er20_c10")
    q = np.zeros((1, robot.n_joints))
    tool_points(robot, q)
    tool_point_jacobian(robot, q)
    return time.perf_counter() - start
