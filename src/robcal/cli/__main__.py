"""``python -m robcal.cli``: the ``robcal`` command."""

from robcal.cli import main

main()
