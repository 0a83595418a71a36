"""The ``robcal`` command. This package and ``report/`` are the only places that print.

One module per command (:mod:`~robcal.cli.demo`, :mod:`~robcal.cli.identifiability`,
:mod:`~robcal.cli.study`, :mod:`~robcal.cli.calibrate`, :mod:`~robcal.cli.batch`,
:mod:`~robcal.cli.simulate`, :mod:`~robcal.cli.compensate`, :mod:`~robcal.cli.plan`,
:mod:`~robcal.cli.import_bag`, :mod:`~robcal.cli.robots`, :mod:`~robcal.cli.instruments`),
each registering itself on the one
Typer application of :mod:`robcal.cli.application`; the options several commands share are
declared once in :mod:`robcal.cli.options`, the option text parsed in :mod:`robcal.cli.parse`,
and everything printed goes through :mod:`robcal.cli.ui`. The commands parse and print; what the
options mean together is decided in the library (e.g. :mod:`robcal.simulation_request`,
:mod:`robcal.planning.request`), where the Python API finds it too.
"""

from __future__ import annotations

# The commands, imported in the order ``robcal --help`` lists them (each registers on app).
# isort: off
from robcal.cli import demo as demo
from robcal.cli import identifiability as identifiability
from robcal.cli import study as study
from robcal.cli import calibrate as calibrate
from robcal.cli import batch as batch
from robcal.cli import simulate as simulate
from robcal.cli import compensate as compensate
from robcal.cli import plan as plan
from robcal.cli import import_bag as import_bag
from robcal.cli import robots as robots
from robcal.cli import instruments as instruments

# isort: on
from robcal.cli.application import app as app
from robcal.cli.application import main as main
