"""``robcal robots``: the built-in robot models and their sources."""

from __future__ import annotations

from rich.table import Table

from robcal.cli.application import app
from robcal.cli.ui import esc, out
from robcal.io import builtin_names, load_robot


@app.command()
def robots() -> None:
    """List the built-in robot models and their sources."""
    table = Table(title="Built-in robots")
    table.add_column("Name")
    table.add_column("Joints", justify="right")
    table.add_column("Source")
    for name in builtin_names():
        r = load_robot(name)
        table.add_row(name, str(r.n_joints), esc(r.source))
    out.print(table)
