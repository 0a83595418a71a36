"""The ``robcal`` console script: the command line, and a clean exit on an early Ctrl-C.

Importing the command line loads numpy, scipy and numba, which takes about a second; a Ctrl-C
in that second would otherwise end in a traceback. This module imports nothing heavy itself.
"""

from __future__ import annotations

import sys


def main() -> None:
    """Run ``robcal``; a Ctrl-C while it loads exits with status 130 and one line."""
    try:
        from robcal.cli import main as run
    except KeyboardInterrupt:
        sys.stderr.write("robcal: interrupted\n")
        raise SystemExit(130) from None
    run()
