"""The runs of a campaign's parts (a part's ``segments`` key, ``--segments auto``): where a
draw-wire or tracker-position part's residual steps, each run its own reading offset or tracker
pose, as :mod:`robcal.pipeline.segment` does for one file.

Runs are a part's own; an instrument's model holds the runs of all its parts. Its run labels
are ``""`` (the first run of every part: the readings from the station's zero, which the
instrument's parts share as they share its anchors) and then each part's later runs, named by
the file row they start at (``"NAME:ROW"`` when two parts of one instrument start a run at the
same row), so a step is ``segment[ROW].offset`` (``segment[L@ROW].offset`` per station) and a
moved tracker's pose ``inst[ROW].*`` as for one file. Each part's data carry their poses' runs
as indices into those labels (:attr:`Dataset.segment`) and the instrument's station labels, so
that the concatenation of its parts (:func:`concat_datasets`) is one segmented data set.

``auto`` detects on every row of the part (validation rows included, as for one file) under
the campaign's fit, each pose read at its station's first zero (the steps fitted so far added
back), refits the campaign with the runs found, and repeats until the rows stop changing (at
most :data:`robcal.segments.MAX_ROUNDS` rounds). Rows given in the key are checked against the
part's rows (:func:`robcal.segments.check_starts`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.errors import DataError, InputError
from robcal.io.dataset import Dataset
from robcal.measurements.point_distance import DistanceStations
from robcal.measurements.segmented import SegmentedDistance, SegmentedPosition, combined_index
from robcal.pipeline.options import CalibrationOptions
from robcal.pipeline.parts import SEGMENTED, Part
from robcal.pipeline.segment import detect_in, fitted_steps_in
from robcal.problems import Problem
from robcal.segments import (
    MAX_ROUNDS,
    Segmentation,
    check_starts,
    ordered,
    parse_segments,
    steps_sentence,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def asked(part: Part, options: CalibrationOptions) -> str | tuple[int, ...]:
    """What a part asks for: its ``segments`` key, else ``--segments`` (``auto`` applies to
    every draw-wire and tracker-position part; file rows are one file's and refused)."""
    if part.segments is not None:
        return parse_segments(part.segments)
    given = parse_segments(options.segments)
    if isinstance(given, tuple):
        raise InputError("--segments ROWS names the rows of one --data file; in a campaign give "
                         "each part its own 'segments' key (auto or its rows), or use "
                         "--segments auto")  # fmt: skip
    return given if part.instrument in SEGMENTED else ""


def check_asked(parts: Sequence[Part], options: CalibrationOptions, notes: list[str]) -> None:
    """Refuse ``--segments ROWS`` (before any file is read; :func:`asked`) and note the parts
    ``--segments auto`` does not split into runs (a ballbar, a 6D tracker, a contact file)."""
    for part in parts:
        asked(part, options)
    left = [p.name for p in parts if p.instrument not in SEGMENTED]
    if options.segments.strip() == "auto" and left:
        notes.append(f"--segments auto: part(s) {', '.join(left)} not split into runs (runs "
                     f"are fitted for {' and '.join(SEGMENTED)} parts)")  # fmt: skip


def concat_datasets(items: list[Dataset]) -> Dataset:
    """Several draw-wire or tracker datasets as one, stations matched by label; their runs
    (all labelled alike by :func:`with_runs`) kept."""
    labels = tuple(sorted({lab for d in items for lab in d.station_labels}))
    if len(labels) > 1 and "" in labels:
        raise DataError(f"{items[0].path}: one part of this instrument has a station column and "
                        "another has none; name every part's stations")  # fmt: skip
    station = np.concatenate([np.array([labels.index(d.station_labels[s]) for s in d.station],
                                       dtype=np.intp) for d in items])  # fmt: skip
    first = items[0]
    runs = [d for d in items if d.segment is not None]
    segment = None
    if runs:
        segment = np.concatenate([np.zeros(d.n_poses, np.intp) if d.segment is None else
                                  d.segment for d in items])  # fmt: skip
    return Dataset(
        path=", ".join(dict.fromkeys(d.path for d in items)),
        q=np.concatenate([d.q for d in items]),
        distance=np.concatenate([d.distance for d in items]),
        station=station,
        station_labels=labels,
        rows=np.concatenate([d.rows for d in items]),
        columns=first.columns,
        positions=None if first.positions is None else
        np.concatenate([d.positions for d in items if d.positions is not None]),
        derived={k: np.concatenate([d.derived[k] for d in items]) for k in first.derived
                 if all(k in d.derived for d in items)},
        segment=segment,
        segment_labels=runs[0].segment_labels if runs else (),
    )  # fmt: skip


def model_station(model: Any, data: Dataset) -> IntArray:
    """Each pose's index into ``model``'s stations (a problem's station argument): its
    station by label, with runs the (station, run) pair (a pose without runs in its first)."""
    inner = model.inner if isinstance(model, SegmentedDistance) else model
    labels = inner.labels if isinstance(inner, DistanceStations) else ("",)
    missing = [lab for lab in data.station_labels if lab not in labels]
    if missing:
        raise DataError(f"{data.path}: station {missing[0]!r} validates but no part identifies "
                        "it, so its anchor is unknown")  # fmt: skip
    station = np.array([labels.index(data.station_labels[s]) for s in data.station],
                       dtype=np.intp)  # fmt: skip
    if not isinstance(model, SegmentedDistance | SegmentedPosition):
        return station
    run = np.zeros(data.n_poses, np.intp) if data.segment is None else data.segment
    return combined_index(station, run, len(model.runs))


def with_runs(parts: Sequence[Part], data: Sequence[Any], starts: dict[str, tuple[int, ...]]
              ) -> list[Any]:  # fmt: skip
    """The data of one instrument's parts, each pose with its run (indices into the labels
    the parts' ``starts`` make, see the module notes) and every part with the instrument's
    station labels; unchanged when no part has runs."""
    mine = [(p, d) for p, d in zip(parts, data, strict=True) if isinstance(d, Dataset)]
    rows = [r for p, _ in mine for r in starts.get(p.name, ())]
    if not rows:
        return [replace(d, segment=None, segment_labels=()) if isinstance(d, Dataset) else d
                for d in data]  # fmt: skip
    twice = {r for r in rows if rows.count(r) > 1}
    labels, first = [""], {}
    for p, _ in mine:
        first[p.name] = len(labels)
        labels += [f"{p.name}:{r}" if r in twice else str(r) for r in starts.get(p.name, ())]
    stations = tuple(sorted({lab for _, d in mine for lab in d.station_labels}))
    out = []
    for p, d in zip(parts, data, strict=True):
        if not isinstance(d, Dataset):
            out.append(d)
            continue
        station = np.array([stations.index(d.station_labels[s]) for s in d.station], np.intp)
        run = np.zeros(d.n_poses, np.intp)
        given = starts.get(p.name, ())
        if given:
            local = np.searchsorted(np.array(given), d.rows, side="right")
            run = np.where(local > 0, first[p.name] + local - 1, 0).astype(np.intp)
        out.append(replace(d, station=station, station_labels=stations, segment=run,
                           segment_labels=tuple(labels)))  # fmt: skip
    return out


def _part_problem(fit: Any, instrument: str) -> tuple[Problem, FloatArray] | None:
    """The instrument's problem in a campaign fit and its full vector there."""
    k = fit.combination.index.get(instrument)
    problem = fit.combination.built[instrument].problem
    if k is None or not isinstance(problem, Problem):
        return None
    return problem, fit.problem.split_part(fit.estimate.full, k)


def _steps(fit: Any, instrument: str, data: Dataset, options: CalibrationOptions
           ) -> tuple[float, ...]:  # fmt: skip
    """A part's fitted steps: at each of its later runs against its run before."""
    pp = _part_problem(fit, instrument)
    if pp is None or data.segment is None:
        return ()
    mine = [int(k) for k in np.unique(data.segment) if k > 0]
    pairs = [(k, mine[j - 1] if j else 0) for j, k in enumerate(mine)]
    return fitted_steps_in(pp[0], pp[1], data, options, pairs)


def _found(groups: Sequence[Any], fit: Any, options: CalibrationOptions,
           auto: Sequence[str]) -> dict[str, tuple[int, ...]]:  # fmt: skip
    """The rows where each ``auto`` part's residual steps under ``fit``: a draw-wire part's
    read at its stations' first zero (a re-zeroed run's step is the same at every pose, so
    the rows found move to where it is), a tracker part's in its own runs, the runs it has
    kept (the first tracker pose seen from a later run's poses is no step but a motion that
    varies with the pose)."""
    out = {}
    for g in groups:
        pp = _part_problem(fit, g.instrument)
        own = g.instrument != "drawwire"
        for part, data in zip(g.parts, g.data, strict=True):
            if part.name in auto and pp is not None and isinstance(data, Dataset):
                rows = detect_in(pp[0], pp[1], data, options, own)[0]
                kept = _starts_of(data) if own else ()
                out[part.name] = tuple(sorted({*rows, *kept}))
    return out


def _starts_of(data: Dataset) -> tuple[int, ...]:
    """The file rows where a part's runs start (from its data's runs)."""
    if data.segment is None:
        return ()
    order = ordered(data)
    run = data.segment[order]
    return tuple(int(data.rows[order[i]]) for i in np.flatnonzero(np.diff(run)) + 1)


def part_runs(
    groups: list[Any], fit: Any, options: CalibrationOptions,
    refit: Callable[[list[Any]], Any], say: Callable[[str], None], notes: list[str],
) -> tuple[list[Any], Any, dict[str, Segmentation]]:  # fmt: skip
    """Every part's runs as it asks (:func:`asked`): the groups with each part's data
    carrying its runs, the campaign refitted with them (``refit``: the groups to a fit) and
    what was found, by part name, for every draw-wire and tracker-position part. A part that
    asks for none has its steps only found (the diagnosis: a sentence in ``notes`` naming the
    rows, as for one file).

    Raises
    ------
    InputError
        Rows given outside the part's data or runs of too few poses, naming the part.
    """
    asks = {p.name: asked(p, options) for g in groups for p in g.parts}
    auto = [name for name, a in asks.items() if a == "auto"]
    starts = {name: a for name, a in asks.items() if isinstance(a, tuple)}
    for g in groups:
        for part, data in zip(g.parts, g.data, strict=True):
            if part.name in starts and isinstance(data, Dataset):
                check_starts(data, starts[part.name], f"part {part.name!r}, segments")
    starts |= _found(groups, fit, options, auto)
    rounds = 0
    while any(starts.values()):
        rounds += 1
        say(f"fitting each part's runs on their own (round {rounds})")
        groups = [replace(g, data=with_runs(g.parts, g.data, starts)) for g in groups]
        fit = refit(groups)
        more = {**starts, **_found(groups, fit, options, auto)}
        if more == starts or rounds == MAX_ROUNDS:
            break
        starts = more
    out = {}
    for g in groups:
        word = "tracker" if g.instrument.startswith("tracker") else "sensor"
        pp = _part_problem(fit, g.instrument)
        for part, data in zip(g.parts, g.data, strict=True):
            if part.instrument not in SEGMENTED or pp is None or not isinstance(data, Dataset):
                continue
            if asks[part.name] == "":  # the diagnosis only
                rows, steps = detect_in(pp[0], pp[1], data, options)
                seg = Segmentation(False, "auto" if rows else "none", rows, steps, 1, word)
                sentence = steps_sentence(seg)
                if sentence:
                    notes.append(f"part {part.name!r}: {sentence}")
                out[part.name] = seg
                continue
            rows = starts.get(part.name, ())
            steps = _steps(fit, g.instrument, data, options) if rows else ()
            method = "auto" if part.name in auto else "rows"
            out[part.name] = Segmentation(bool(rows), method, rows, steps,
                                          rounds if method == "auto" else 0, word)  # fmt: skip
    return groups, fit, out
