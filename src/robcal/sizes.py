"""Will a request fit in memory? Estimates before allocating, and one line when it will not.

``robcal simulate --poses 1000000000`` used to end in a MemoryError traceback (44.7 GiB for the
first array), and ``robcal plan --candidates 1000000000`` ran silently for minutes before it
did. Every entry point that allocates per pose or per candidate calls :func:`require` with the
count and a per-item estimate from this module first; the estimate is an upper bound on the
arrays that live at once (a few copies of each, as numpy's temporaries make them), so a request
that passes fits, and one that fails says the largest count that would.

The memory available is the kernel's ``MemAvailable`` (``/proc/meminfo``), else the free
physical pages (``os.sysconf``); on a system with neither, nothing is refused. Only
:data:`SHARE` of it is offered, leaving room for the interpreter, the libraries and the rest of
the machine.
"""

from __future__ import annotations

import os
from pathlib import Path

from robcal.errors import InputError

#: Share of the available memory one request may take.
SHARE = 0.8
#: Bytes in one float64.
F8 = 8


class SizeError(InputError):
    """A request needs more memory than the machine has (names the option and the largest size
    that would fit)."""


def available_bytes(meminfo: str | Path = "/proc/meminfo") -> int | None:
    """Memory available to a new allocation (bytes): ``MemAvailable`` of ``meminfo``, else the
    free physical pages; None when neither is known."""
    try:
        for line in Path(meminfo).read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 2**10:.3g} KiB"


def require(
    count: int,
    per_item: int,
    option: str,
    what: str,
    available: int | None = None,
    fix: str | None = None,
) -> None:
    """Raise :class:`SizeError` when ``count`` items of ``per_item`` bytes will not fit.

    Parameters
    ----------
    count : int
        Items asked for (poses, candidates).
    per_item : int
        Estimated bytes per item (:func:`pose_bytes`, :func:`candidate_bytes`).
    option : str
        The option that set ``count`` (``"--poses"``), named in the message; empty when no
        one option did.
    what : str
        The items, plural (``"poses"``).
    available : int, optional
        Bytes available; default :func:`available_bytes`.
    fix : str, optional
        What to do instead; default "ask for fewer with OPTION".
    """
    have = available_bytes() if available is None else available
    if have is None or count <= 0:
        return
    budget = int(SHARE * have)
    need = int(count) * int(per_item)
    if need <= budget:
        return
    most = budget // per_item
    subject = f"{option} {int(count):,}" if option else f"{int(count):,} {what}"
    raise SizeError(
        f"{subject} needs about {_bytes(need)} of memory and {_bytes(have)} is available: at "
        f"most {most:,} {what} fit on this machine; {fix or f'ask for fewer with {option}'}"
    )


def pose_bytes(n_joints: int, n_outputs: int = 1) -> int:
    """Bytes per pose of a simulation or a pose sample: the joints (and a copy), every joint's
    frame of the forward kinematics (4 x 4, two at once), the tool point and the readings (and
    their text in a written file)."""
    frames = 2 * 16 * (n_joints + 2)
    return F8 * (2 * n_joints + frames + 3 + 3 * n_outputs) + 24 * (n_joints + n_outputs)


def jacobian_bytes(n_rows: int, n_params: int) -> int:
    """Bytes per pose of a Jacobian of ``n_rows`` readings per pose and ``n_params`` columns:
    the matrix, its column-scaled copy and the SVD's workspace."""
    return 3 * F8 * n_rows * max(n_params, 1)


def candidate_bytes(n_joints: int, n_rows: int = 3, n_params: int | None = None) -> int:
    """Bytes per candidate of a planning pool: its joints and tool point, the kinematics of a
    draw batch, and the whitened rows of every candidate the planner keeps (``n_rows`` readings,
    ``n_params`` columns: default every geometric parameter of the robot, base, tool and an
    anchor), with the Jacobian they are cut from."""
    p = 4 * n_joints + 12 if n_params is None else n_params
    return F8 * (n_joints + 3) + pose_bytes(n_joints, n_rows) + 2 * F8 * n_rows * p
