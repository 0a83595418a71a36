"""The instruments robcal calibrates from, one record each, registered by name.

``get(name)`` accepts a name or an alias and refuses anything else with a suggestion; every
file, plan and result uses the record's ``name``. A new instrument is one module with an
:class:`~robcal.instruments.record.Instrument` and one :func:`register` line below (see
``docs/DESIGN.md``, "Add an instrument").
"""

from __future__ import annotations

import difflib

from robcal.errors import InputError
from robcal.instruments.record import Column, Instrument

__all__ = ["Column", "Instrument", "default_sigma", "get", "names", "register", "rows"]

_REGISTRY: dict[str, Instrument] = {}
_ALIASES: dict[str, str] = {}


def register(instrument: Instrument) -> None:
    """Add ``instrument`` under its name and aliases (a name or alias taken twice is refused)."""
    for key in (instrument.name, *instrument.aliases):
        if key in _ALIASES and _ALIASES[key] != instrument.name:
            raise InputError(f"instrument name {key!r} is taken by {_ALIASES[key]!r}")
    _REGISTRY[instrument.name] = instrument
    for key in (instrument.name, *instrument.aliases):
        _ALIASES[key] = instrument.name


def names() -> tuple[str, ...]:
    """The registered instruments' names, in registration order."""
    return tuple(_REGISTRY)


def get(name: str, what: str = "instrument") -> Instrument:
    """The instrument called ``name`` or one of its aliases (case-insensitive).

    Raises
    ------
    InputError
        One line naming the unknown value, the closest known one and every name.
    """
    key = str(name).strip().lower()
    if key in _ALIASES:
        return _REGISTRY[_ALIASES[key]]
    close = difflib.get_close_matches(key, list(_ALIASES), n=1, cutoff=0.6)
    hint = f"; did you mean {_ALIASES[close[0]]!r}?" if close else ""
    raise InputError(f"{what}: unknown {name!r}{hint} (known: {', '.join(_REGISTRY)})")


def default_sigma(name: str) -> float:
    """The instrument's one default stated accuracy of a reading (mm, 1 sigma)."""
    return get(name).sigma


def rows() -> list[dict[str, str]]:
    """What ``robcal instruments`` prints: one row per instrument (name, aliases, what it
    measures, default sigma in mm, the columns it reads)."""
    return [i.row() for i in _REGISTRY.values()]


def _register_shipped() -> None:
    from robcal.instruments import (
        ballbar,
        drawwire,
        fixed_point,
        plane,
        tracker_pose,
        tracker_position,
    )

    register(drawwire.INSTRUMENT)
    register(tracker_position.INSTRUMENT)
    register(tracker_pose.INSTRUMENT)
    register(ballbar.INSTRUMENT)
    register(plane.INSTRUMENT)
    register(fixed_point.INSTRUMENT)


_register_shipped()
