"""``robcal instruments``: the registered instruments, what each measures, its default sigma
and the columns it reads (:mod:`robcal.instruments`)."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.table import Table

from robcal import instruments as registry
from robcal.cli.application import app
from robcal.cli.ui import esc, out


@app.command()
def instruments(
    as_json: Annotated[bool, typer.Option("--json", help="One JSON list on stdout.")] = False,
) -> None:
    """List the instruments robcal calibrates from: name, what it measures, default sigma."""
    rows = registry.rows()
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    table = Table(title="Instruments (--instrument, a campaign part's instrument:)")
    for head, justify in (("Name", "left"), ("Aliases", "left"), ("Measures", "left"),
                          ("Sigma (mm)", "right"), ("Columns (unit)", "left")):  # fmt: skip
        table.add_column(head, justify=justify)  # type: ignore[arg-type]
    for r in rows:
        table.add_row(*(esc(r[k]) for k in ("name", "aliases", "measures", "sigma_mm",
                                            "columns")))  # fmt: skip
    out.print(table)
