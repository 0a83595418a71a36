"""Parameters as records, and the space that maps free errors to full parameter vectors.

Every quantity robcal can identify is a :class:`Parameter`: a name (``alpha[2]``, ``tool.z``,
``anchor[A].x``), a kind (length, angle, scale, ...), the block it belongs to (MDH, base, tool,
an anchor, a tracker pose, ...), the joint it belongs to, its reference value and, where one is
known, a tolerance. Units follow from the kind, so no code guesses a unit from a name.

A :class:`ParameterSpace` is the ordered list of a problem's records plus the names of the free
ones. An estimator sees only the free parameters, as an error ``delta`` added to the reference
values: ``full = x_ref; full[free] += delta``. The space also gives every consumer its column
scaling (:meth:`ParameterSpace.angle_mask`) and display units (:mod:`robcal.units`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.units import display_unit

FloatArray = NDArray[np.float64]

#: Internal unit of each kind of parameter.
KIND_UNITS = {
    "length": "mm",
    "angle": "rad",
    "scale": "1",
    "compliance": "rad/(N m)",
    "per_length": "1/mm",
    "time": "s",
    "samples": "samples",
    "expansion": "1/K",
}

#: Preference of each block when a subset is chosen (lower is kept first): instrument
#: parameters first (an anchor or a tracker pose is always needed, and it absorbs whatever moves
#: the whole robot), then the tool point, then rotations before lengths, then the base. The tool
#: point comes before the links because it has no drawing to be held to: when ``tool.z`` and
#: ``d[n]`` cannot be told apart, a change of 16 mm is a mismeasured tool, not a flange 16 mm
#: longer than built (and it keeps the robot's own parameters within their tolerances). A
#: ballbar's own offset and scale and a 6D probe's mounting come last: the bar's certified
#: length is what fixes the robot's scale, and a probe turned about the flange axis looks like
#: ``theta[n]``, so when they cannot be told from the robot's own parameters the robot's are
#: kept (they carry over to the next tool). Joint compliance (``c[j]``) comes after all of
#: them: it is kept only where no geometric or instrument parameter explains its effect. Where
#: a compliance and a geometric parameter cannot be told apart (one payload, few poses), the
#: geometry keeps the effect: it has a drawing and a tolerance to be judged by, and a
#: compliance whose load never changes has nothing but the torque's shape over the poses to
#: separate it. The contact instruments' own parameters (a plane's tilts and offset, a fixed
#: point's position) come first, as an anchor does: they absorb every motion of the whole
#: robot. A probe ball's radius comes last: it shifts every touch alike, as the plane offsets
#: do, so they keep the effect. A run's step (``segment``: a re-zeroed sensor's new zero) ranks
#: as a sensor term. Blocks not listed come last, in their order in the problem.
PREFERENCE = {
    "anchor": 0,
    "sensor": 1,
    "segment": 1,
    "instrument": 2,
    "tool": 3,
    "alpha": 4,
    "beta": 5,
    "theta": 6,
    "a": 7,
    "d": 8,
    "base": 9,
    "probe": 10,
    "pair": 10,
    "compliance": 11,
    "plane": 0,
    "point": 0,
    "tip": 12,
}

_DEG = np.pi / 180.0

#: How far a built robot can plausibly be from its drawing, per block and kind (internal
#: units): link lengths and offsets a few mm, joint twists and angle offsets a few tenths of a
#: degree. Blocks not listed (the base, the tool point, anchors, sensors, tracker poses,
#: probes, ballbars, joint blocks) are free: no prior, unless a robot file or ``--tolerance``
#: states one.
DEFAULT_TOLERANCES: dict[tuple[str, str], float] = {
    ("alpha", "angle"): 0.3 * _DEG,
    ("beta", "angle"): 0.3 * _DEG,
    ("theta", "angle"): 0.3 * _DEG,
    ("a", "length"): 2.0,
    ("d", "length"): 2.0,
}

#: The scale against which a parameter without a tolerance is judged determined or not
#: (internal units): what a calibration would call a small change of that kind.
REFERENCE_SCALES: dict[str, float] = {
    "length": 2.0,
    "angle": 0.3 * _DEG,
    "scale": 1e-3,
    "compliance": 1e-5,
    "per_length": 1e-5,
    "time": 1e-3,
    "samples": 0.1,
    "expansion": 1e-5,
}


@dataclass(frozen=True)
class Parameter:
    """One identifiable quantity.

    Attributes
    ----------
    name : str
        Stable name, e.g. ``"alpha[2]"``, ``"tool.z"``, ``"anchor[A].x"``.
    kind : {"length", "angle", "scale", "compliance", "per_length", "time", "samples", \
"expansion"}
        Sets the internal unit (:data:`KIND_UNITS`).
    block : str
        The group it belongs to and that explains it: ``alpha``, ``a``, ``theta``, ``d``,
        ``beta``, ``base``, ``tool``, ``anchor``, ``sensor``, ``instrument``, ``probe``, ``pair``.
    joint : int or None
        The joint (1-based) it belongs to: ``alpha[i-1]`` and ``a[i-1]`` precede joint ``i``.
    nominal : float
        Reference value, internal unit.
    tolerance : float or None
        How far a built robot can plausibly be from ``nominal`` (internal unit); ``None`` when
        no bound is stated.
    """

    name: str
    kind: str
    block: str
    joint: int | None = None
    nominal: float = 0.0
    tolerance: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KIND_UNITS:
            raise InputError(
                f"parameter {self.name!r}: unknown kind {self.kind!r}; "
                f"expected one of {', '.join(KIND_UNITS)}"
            )

    @property
    def unit(self) -> str:
        """Internal unit: ``mm``, ``rad``, ``1`` or ``rad/(N m)``."""
        return KIND_UNITS[self.kind]

    @property
    def display_unit(self) -> str:
        """The unit users read (``deg`` for angles)."""
        return display_unit(self.unit)

    @property
    def preference(self) -> int:
        """Rank of the block when a subset is chosen (see :data:`PREFERENCE`)."""
        return PREFERENCE.get(self.block, len(PREFERENCE))

    @property
    def scale(self) -> float:
        """The tolerance, or :data:`REFERENCE_SCALES` of the kind when none is stated."""
        return self.tolerance if self.tolerance is not None else REFERENCE_SCALES[self.kind]


class ParameterSpace:
    """An ordered set of parameter records and which of them are free.

    Parameters
    ----------
    records : sequence of Parameter
        Every parameter of a problem, in the order of its full vectors; names must be unique.
    free : sequence of str
        Names of the parameters an estimator identifies, in the order of ``delta``.
    """

    def __init__(self, records: Iterable[Parameter], free: Sequence[str] = ()) -> None:
        self.records: tuple[Parameter, ...] = tuple(records)
        self.names: tuple[str, ...] = tuple(r.name for r in self.records)
        self._index = {n: i for i, n in enumerate(self.names)}
        if len(self._index) != len(self.names):
            seen: set[str] = set()
            twice = [n for n in self.names if n in seen or seen.add(n)]  # type: ignore[func-returns-value]
            raise InputError(f"parameter names must be unique; repeated: {sorted(set(twice))}")
        self.free: tuple[str, ...] = tuple(free)
        self.free_index = self.index_of(self.free)
        x = np.array([r.nominal for r in self.records], dtype=np.float64)
        x.setflags(write=False)
        self.x_ref: FloatArray = x

    # --- lookup -------------------------------------------------------------------------------
    def index_of(self, names: Sequence[str]) -> NDArray[np.intp]:
        """Positions of ``names`` in the full vector; unknown or repeated names raise."""
        unknown = [n for n in names if n not in self._index]
        if unknown:
            raise InputError(f"unknown parameter name(s) {unknown}; known: {', '.join(self.names)}")
        if len(set(names)) != len(names):
            raise InputError("a parameter is named twice in the free set")
        return np.array([self._index[n] for n in names], dtype=np.intp)

    def record(self, name: str) -> Parameter:
        """The record called ``name``."""
        return self.records[int(self.index_of([name])[0])]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    # --- the free subset ----------------------------------------------------------------------
    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    @property
    def units(self) -> tuple[str, ...]:
        """Internal unit of every parameter."""
        return tuple(r.unit for r in self.records)

    @property
    def free_records(self) -> tuple[Parameter, ...]:
        """The free parameters' records, in the order of ``delta``."""
        return tuple(self.records[i] for i in self.free_index)

    @property
    def free_units(self) -> tuple[str, ...]:
        """Internal unit of each free parameter."""
        return tuple(r.unit for r in self.free_records)

    def tolerances(self) -> FloatArray:
        """Tolerance of each free parameter (internal unit; ``inf`` when free), (n_free,)."""
        return np.array([np.inf if r.tolerance is None else r.tolerance for r in self.free_records])

    def angle_mask(self) -> NDArray[np.bool_]:
        """True for each free parameter that is an angle (rad), shape (n_free,)."""
        return np.array([r.kind == "angle" for r in self.free_records], dtype=bool)

    def filter_factors(self, per_angle: float) -> FloatArray:
        """Squared size of one filter state unit of each free parameter, shape (n_free,).

        ``per_angle**2`` for angles (the paper's settings read in degrees), 1 for lengths and
        scales; for the other kinds (compliance, 1/mm) ``(REFERENCE_SCALES[kind] / 0.01)**2``,
        so that the paper's ``P0 = 1e-4`` (0.01 mm, 0.01 deg) is one reference scale of them
        rather than a value of 0.01 in their own unit (0.01 rad/(N m) is no compliance).
        """
        out = []
        for r in self.free_records:
            if r.kind == "angle":
                out.append(per_angle**2)
            elif r.kind in ("length", "scale"):
                out.append(1.0)
            else:
                out.append((REFERENCE_SCALES.get(r.kind, 0.01) / 0.01) ** 2)
        return np.asarray(out, dtype=np.float64)

    def with_free(self, free: Sequence[str]) -> ParameterSpace:
        """The same records with another free set."""
        return ParameterSpace(self.records, free)

    # --- vectors ------------------------------------------------------------------------------
    def full(self, delta: ArrayLike | None = None) -> FloatArray:
        """Full parameter vector for the free-parameter error ``delta`` (zeros if None)."""
        x = self.x_ref.copy()
        if delta is not None:
            d = np.asarray(delta, dtype=np.float64)
            if d.shape != (self.n_free,):
                raise InputError(f"delta has shape {d.shape}, expected ({self.n_free},)")
            x[self.free_index] += d
        return x

    def full_many(self, deltas: ArrayLike) -> FloatArray:
        """Full vectors (n_sets, n_total) for many free-parameter errors (n_sets, n_free)."""
        D = np.atleast_2d(np.asarray(deltas, dtype=np.float64))
        if D.shape[1] != self.n_free:
            raise InputError(f"deltas have {D.shape[1]} columns, expected {self.n_free}")
        X = np.broadcast_to(self.x_ref, (D.shape[0], self.x_ref.size)).copy()
        X[:, self.free_index] += D
        return X


class SpaceView:
    """Read-only access to a problem's :class:`ParameterSpace` under the names estimators use.

    A problem *has* a space (``self.space``); this base class only forwards to it.
    """

    space: ParameterSpace

    @property
    def names(self) -> tuple[str, ...]:
        """Every parameter's name, in the order of full vectors."""
        return self.space.names

    @property
    def units(self) -> tuple[str, ...]:
        """Every parameter's internal unit."""
        return self.space.units

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the free parameters, in the order of ``delta``."""
        return self.space.free

    @property
    def free_index(self) -> NDArray[np.intp]:
        """Positions of the free parameters in full vectors."""
        return self.space.free_index

    @property
    def x_ref(self) -> FloatArray:
        """Reference values of every parameter."""
        return self.space.x_ref

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return self.space.n_free

    @property
    def free_units(self) -> tuple[str, ...]:
        """Internal unit of each free parameter."""
        return self.space.free_units

    def full(self, delta: ArrayLike | None = None) -> FloatArray:
        """Full parameter vector for the free-parameter error ``delta`` (zeros if None)."""
        return self.space.full(delta)


def block_records(
    names: Sequence[str], kinds: Sequence[str], block: str, values: ArrayLike
) -> list[Parameter]:
    """Records of one block whose entries belong to no joint (an anchor, a tracker pose)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    return [Parameter(n, k, block, None, float(x)) for n, k, x in zip(names, kinds, v, strict=True)]


def default_tolerance(block: str, kind: str) -> float | None:
    """:data:`DEFAULT_TOLERANCES` of a block and kind, or None (free)."""
    return DEFAULT_TOLERANCES.get((block, kind))


def with_tolerances(
    records: Iterable[Parameter], stated: Sequence[tuple[str, float | None]]
) -> list[Parameter]:
    """Records with the tolerances ``stated`` applied, later entries winning.

    Each entry is ``(key, value)`` in internal units (``None`` frees the parameter): the key is
    a parameter name (``d[4]``), a block (``a``, ``tool``, ``anchor``) or a kind (``length``,
    ``angle``). A parameter's own name beats its block, its block beats its kind, whatever the
    order.
    """
    out = []
    for r in records:
        value: float | None = r.tolerance
        for rank_key in (r.kind, r.block, r.name):
            for key, v in stated:
                if key == rank_key:
                    value = v
        out.append(replace(r, tolerance=value))
    return out


def parse_tolerances(text: str, known: Iterable[Parameter]) -> tuple[tuple[str, float | None], ...]:
    """``--tolerance`` text (``"a=1,d[4]=0.5,alpha=0.1,tool=free"``) as internal-unit entries
    for :func:`with_tolerances`.

    Values are in the unit users read: mm for lengths, deg for angles, 1 for scales; a key
    that is a block or kind of mixed units (``base=1``) means 1 mm and 1 deg. ``free`` (or
    ``none``) removes the tolerance. Keys must name a parameter, block or kind of ``known``.

    Raises
    ------
    InputError
        Naming the first entry that is not ``key=value``, an unknown key or a value that is
        not a positive number.
    """
    records = list(known)
    keys = {r.name for r in records} | {r.block for r in records} | {r.kind for r in records}
    out: list[tuple[str, float | None]] = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        key, sep, raw = (s.strip() for s in item.partition("="))
        if not sep or not key or not raw:
            raise InputError(f"--tolerance: {item!r} is not key=value (e.g. a=1,alpha=0.1)")
        if key not in keys:
            near = ", ".join(sorted({r.block for r in records} | {r.kind for r in records}))
            raise InputError(f"--tolerance: unknown {key!r}; expected a parameter name or one "
                             f"of {near}")  # fmt: skip
        if raw.lower() in ("free", "none"):
            out.append((key, None))
            continue
        try:
            value = float(raw)
        except ValueError:
            raise InputError(f"--tolerance: {key}={raw!r} is not a number") from None
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"--tolerance: {key}={raw} must be a positive number (or free)")
        out.append((key, value))
    return tolerances_in_display(out, records)


def tolerances_in_display(
    entries: Sequence[tuple[str, float | None]], records: Iterable[Parameter]
) -> tuple[tuple[str, float | None], ...]:
    """Entries given in display units (mm, deg) converted to each key's internal unit.

    A key naming a kind or a block of one kind converts by that kind; a block of mixed kinds
    is split into one entry per kind (``base=1`` -> base lengths 1 mm, base angles 1 deg) by
    parameter name, leaving out the names stated in entries of their own (so that a name still
    beats its block, whatever the order).
    """
    from robcal.units import from_display

    recs = list(records)
    named = {key for key, _ in entries}
    out: list[tuple[str, float | None]] = []
    for key, value in entries:
        kinds = sorted({r.kind for r in recs if key in (r.name, r.block, r.kind)})
        for kind in kinds:
            v = None if value is None else from_display(value, KIND_UNITS[kind])
            if len(kinds) == 1:
                out.append((key, v))
            else:
                own = (r for r in recs if r.block == key and r.kind == kind)
                out += [(r.name, v) for r in own if r.name not in named]
    return tuple(out)
