"""The ``robcal`` console script: the command line, and a clean exit on an early Ctrl-C.

Importing the command line loads numpy, scipy and numba, which takes about a second. A Ctrl-C
in that second would raise KeyboardInterrupt somewhere inside the import machinery, which may
print a traceback or even swallow it ("Exception ignored in ...") and carry on. So until the
import is done, Ctrl-C ends the process at once: nothing has been computed or written yet.
"""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType


def _stop_now(signum: int, frame: FrameType | None) -> None:
    sys.stderr.write("robcal: interrupted\n")
    sys.stderr.flush()
    os._exit(130)


def main() -> None:
    """Run ``robcal``; a Ctrl-C while it loads exits with status 130 and one line."""
    previous = signal.signal(signal.SIGINT, _stop_now)
    try:
        from robcal.cli import main as run
    finally:
        signal.signal(signal.SIGINT, previous)
    run()
