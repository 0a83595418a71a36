"""Many campaigns at once: a fleet of robots of one type, or one robot over weeks.

:func:`run_batch` calibrates every file as ``robcal calibrate`` does, each in its own output
folder, through :func:`robcal.fanout.run` (one process per core, or an existing dask cluster),
then gathers the fleet table and the parameters that drifted between campaigns into a
:class:`BatchResult`. The fleet files are written by the caller's ``write`` (``robcal batch``
passes :func:`robcal.report.fleet_report.write_fleet`; this module imports nothing from
``report/`` but the per-campaign writer). A file that fails is listed with its one-line reason
and never stops the others. Nothing here prints.

The drift rule (:func:`campaign_drift`): a robot parameter *drifted* in a campaign when its
estimate there is farther than :data:`DRIFT_SIGMAS` combined standard deviations from the
reference: by default the median over the calibrated campaigns (the typical robot of a fleet,
or the usual state of one robot; one campaign that moved hardly moves the median), with the
median's own standard error (``sqrt(pi/2)`` times the median posterior std over ``sqrt(n)``)
combined with the campaign's posterior std; or, with ``reference="previous"``, the previous
calibrated campaign in file order (one robot over time, files named so that they sort by
date), the two posterior stds combined. Only campaigns whose fit helped (status ``ok``) take
part. Instrument parameters (anchors, sensor errors, a tracker's pose) are listed but not
judged: they belong to each campaign's set-up, not to the robot.

The whole output folder is written through :func:`robcal.outputs.output_dir`: the campaigns'
folders and the files ``write`` writes go into a temporary folder that is moved into place when
complete, so an interrupted batch leaves ``--out`` as it was. With ``scheduler`` (a running dask
cluster) the workers write there too: ``--out`` and the data files must be on a file system they
share.
"""

from __future__ import annotations

import glob
import itertools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from robcal import fanout
from robcal.calibration import CalibrationOptions
from robcal.calibration import calibrate as run_calibration
from robcal.errors import InputError, RobcalError
from robcal.io.dataset import ColumnMap, read_dataset
from robcal.outputs import output_dir
from robcal.robot import Robot

#: A parameter drifted when it moved by more than this many combined standard deviations.
DRIFT_SIGMAS = 3.0
#: What a campaign's estimate is compared with: the fleet's median or the previous campaign.
DRIFT_REFERENCES = ("median", "previous")
#: Fewest calibrated campaigns for the median to be a reference.
MIN_MEDIAN_CAMPAIGNS = 3
#: The fleet files of a batch's output folder (written by
#: :func:`robcal.report.fleet_report.write_fleet`; the campaigns' folders are named after their
#: files). Reserved in the output folder: earlier ones are refused unless ``force``.
FLEET_FILES: tuple[str, ...] = ("fleet.csv", "fleet_parameters.csv", "fleet.png", "fleet.html",
                                "plotly.min.js")  # fmt: skip
#: A campaign's status: calibrated, failed (no result), or fitted but kept back (the fit did not
#: help, or its model is not handed out: robcal.handout).
STATUSES = ("ok", "failed", "kept-back")


@dataclass(frozen=True)
class ParameterEstimate:
    """One identified parameter of one campaign: its value (nominal + identified error) and
    posterior std, internal units (mm, rad, ...); ``instrument`` for a parameter of the
    measuring set-up (anchor, sensor, tracker) rather than of the robot."""

    name: str
    unit: str
    value: float
    std: float
    instrument: bool


@dataclass(frozen=True)
class CampaignSummary:
    """What the fleet table needs of one campaign; small and picklable (a worker's answer).

    Validation figures in mm (``nan`` when the file failed): ``before`` the nominal robot with
    the instruments fitted, ``tool`` with the tool point fitted too, ``after`` the calibrated
    model. ``reason``: why it failed (one line), or why the fit did not help.
    """

    file: str
    name: str
    status: str
    reason: str | None = None
    n_poses: int = 0
    before_rms: float = math.nan
    before_max: float = math.nan
    tool_rms: float = math.nan
    tool_max: float = math.nan
    after_rms: float = math.nan
    after_max: float = math.nan
    helps: bool | None = None
    model_written: bool = False
    implausible: tuple[str, ...] = ()
    parameters: tuple[ParameterEstimate, ...] = ()

    @property
    def verdict(self) -> str:
        """``helps``, ``does not help`` or ``-`` (no fit)."""
        return "-" if self.helps is None else "helps" if self.helps else "does not help"


@dataclass(frozen=True)
class BatchItem:
    """Everything one worker needs to calibrate one file and write its folder."""

    path: str
    name: str
    out: str
    robot: Robot
    columns: ColumnMap
    options: CalibrationOptions
    force: bool = False


@dataclass(frozen=True)
class Move:
    """A parameter's move in one campaign from its reference (internal units): ``sigma`` the
    combined standard deviation, ``z`` the move in sigmas."""

    campaign: str
    value: float
    reference: float
    move: float
    sigma: float

    @property
    def z(self) -> float:
        """The move in combined sigmas."""
        return self.move / self.sigma if self.sigma > 0 else math.inf


@dataclass(frozen=True)
class ParameterDrift:
    """One parameter over the calibrated campaigns: its estimate in each (campaign name ->
    (value, std), internal units), every campaign's move from its reference (``moves``; none
    for the first with ``previous``), those beyond the rule (``drifted``), or why it is not
    judged (``note``; no moves then)."""

    name: str
    unit: str
    estimates: dict[str, tuple[float, float]]
    moves: tuple[Move, ...] = ()
    drifted: tuple[Move, ...] = ()
    note: str | None = None


@dataclass(frozen=True)
class BatchResult:
    """A batch: every campaign in file order, the drift of every identified parameter, the
    notes (folder names changed, files left out) and the files written (final paths)."""

    robot: str
    campaigns: list[CampaignSummary]
    drift: list[ParameterDrift]
    reference: str
    sigmas: float = DRIFT_SIGMAS
    notes: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)

    def with_status(self, status: str) -> list[CampaignSummary]:
        """The campaigns of one status."""
        return [c for c in self.campaigns if c.status == status]

    def drifted_in(self, campaign: str) -> list[tuple[ParameterDrift, Move]]:
        """The parameters that drifted in ``campaign``, with their moves."""
        return [(d, m) for d in self.drift for m in d.drifted if m.campaign == campaign]


def find_files(patterns: Sequence[str], out_dir: str | Path) -> tuple[list[Path], list[str]]:
    """The files ``--data`` names: each pattern's matches (``**`` spans folders) sorted, in the
    order of the patterns, each file once; files inside ``out_dir`` are left out and said.

    Raises
    ------
    InputError
        A pattern that matches nothing (one line, naming it).
    """
    out = Path(os.path.abspath(out_dir))
    found: list[Path] = []
    seen: set[str] = set()
    skipped = 0
    for pattern in patterns:
        matches = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
        if not matches:
            raise InputError(f"--data {pattern!r}: no file matches")
        for m in matches:
            key = os.path.abspath(m)
            if Path(key).is_relative_to(out):
                skipped += 1
            elif key not in seen:
                seen.add(key)
                found.append(Path(m))
    notes = [f"left out {skipped} matching file(s) inside --out {out_dir}"] if skipped else []
    if not found:
        raise InputError(f"--data {' '.join(patterns)}: every matching file is inside --out")
    return found, notes


def folder_names(paths: Sequence[Path]) -> tuple[list[str], list[str]]:
    """One output folder name per file: its stem; files sharing a stem are named
    ``<parent folder>-<stem>`` instead, and a name still taken gets ``-2``, ``-3``, ... in file
    order. Returns the names and one note per file whose folder is not its stem."""
    stems = [p.stem for p in paths]
    names = [f"{p.parent.name or 'data'}-{p.stem}" if stems.count(p.stem) > 1 else p.stem
             for p in paths]  # fmt: skip
    used: set[str] = set()
    out: list[str] = []
    for name in names:
        unique, k = name, 2
        while unique in used:
            unique, k = f"{name}-{k}", k + 1
        used.add(unique)
        out.append(unique)
    notes = [f"{p}: written to folder {n}/ (its stem {p.stem!r} is not unique)"
             for p, n in zip(paths, out, strict=True) if n != p.stem]  # fmt: skip
    return out, notes


def _one_line(text: str) -> str:
    return " ".join(text.split())


def calibrate_campaign(item: BatchItem) -> CampaignSummary:
    """Calibrate one file and write its folder (``robcal calibrate --out``'s set); the summary.

    Runs in a worker: everything comes in ``item``, the answer is small. A robcal error gives
    status ``failed`` with its message; any other exception too, named as unexpected.
    """
    from robcal.report.calibration_report import write_calibration
    from robcal.report.interactive import SHARED_JS

    try:
        dataset = read_dataset(item.path, item.robot.n_joints, item.columns)
        res = run_calibration(item.robot, dataset, item.options)
        # the fleet's one plotly.js (write_fleet), not 4.8 MB inline in every report
        write_calibration(res, item.out, force=item.force, plotly_src=f"../{SHARED_JS}")
    except RobcalError as exc:
        return CampaignSummary(item.path, item.name, "failed", _one_line(str(exc)))
    except Exception as exc:
        reason = _one_line(f"unexpected error ({type(exc).__name__}): {exc}")
        return CampaignSummary(item.path, item.name, "failed", reason)
    v = res.validation
    instrument = {r.name for r in res.model.parameters()}
    params = tuple(
        ParameterEstimate(p.name, p.unit, p.nominal + p.error, p.std, p.name in instrument)
        for p in res.parameters
    )
    b, t, a = v.stats_before, v.stats_tool, v.stats_after
    helps, written = res.verdict.helps, res.writes_model
    refused = "; ".join(res.handout.refusals) if res.handout is not None else ""
    why = (res.verdict.reason if not helps else
           None if written else f"not handed out: {refused}")  # fmt: skip
    return CampaignSummary(
        item.path, item.name, "ok" if written else "kept-back",
        why, dataset.n_poses,
        b.rms, b.max, t.rms, t.max, a.rms, a.max, helps, written or item.force,
        tuple(x.name for x in res.trust.implausible), params,
    )  # fmt: skip


def campaign_drift(
    campaigns: Sequence[CampaignSummary],
    reference: str = "median",
    sigmas: float = DRIFT_SIGMAS,
) -> list[ParameterDrift]:
    """Every parameter identified in a calibrated campaign, with the campaigns where it moved
    from the reference by more than ``sigmas`` combined standard deviations (the rule in the
    module's docstring), in the order the parameters first appear.
    """
    if reference not in DRIFT_REFERENCES:
        raise InputError(f"--drift must be {' or '.join(DRIFT_REFERENCES)}, got {reference!r}")
    ok = [c for c in campaigns if c.status == "ok"]
    by_name: dict[str, list[tuple[str, ParameterEstimate]]] = {}
    for c in ok:
        for p in c.parameters:
            by_name.setdefault(p.name, []).append((c.name, p))
    out = []
    for name, entries in by_name.items():
        first = entries[0][1]
        estimates = {c: (p.value, p.std) for c, p in entries}
        if first.instrument:
            note = "an instrument parameter: it belongs to each campaign's set-up; not judged"
            out.append(ParameterDrift(name, first.unit, estimates, note=note))
            continue
        if reference == "median" and len(entries) < MIN_MEDIAN_CAMPAIGNS:
            note = (f"identified in {len(entries)} calibrated campaign(s); the median needs "
                    f"{MIN_MEDIAN_CAMPAIGNS}")  # fmt: skip
            out.append(ParameterDrift(name, first.unit, estimates, note=note))
            continue
        moves = tuple(_moves(entries, reference))
        flagged = tuple(m for m in moves if abs(m.move) > sigmas * m.sigma)
        out.append(ParameterDrift(name, first.unit, estimates, moves, flagged))
    return out


def _moves(entries: list[tuple[str, ParameterEstimate]], reference: str) -> list[Move]:
    """Each campaign's move from the reference, with the combined sigma."""
    values = np.array([p.value for _, p in entries])
    stds = np.array([p.std for _, p in entries])
    if reference == "median":
        ref = float(np.median(values))
        ref_std = math.sqrt(math.pi / 2) * float(np.median(stds)) / math.sqrt(values.size)
        return [Move(c, p.value, ref, p.value - ref, math.hypot(p.std, ref_std))
                for c, p in entries]  # fmt: skip
    return [
        Move(c, p.value, prev.value, p.value - prev.value, math.hypot(p.std, prev.std))
        for (_, prev), (c, p) in itertools.pairwise(entries)
    ]


def run_batch(
    robot: Robot,
    paths: Sequence[Path],
    columns: ColumnMap,
    options: CalibrationOptions,
    out_dir: str | Path,
    *,
    force: bool = False,
    reference: str = "median",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    notes: Sequence[str] = (),
    write: Callable[[BatchResult, Path], Mapping[str, Path]] | None = None,
) -> BatchResult:
    """Calibrate every file into ``out_dir/<name>/``; the fleet's result, its files written by
    ``write``.

    Parameters
    ----------
    robot : Robot
        The nominal model every file is calibrated against.
    paths : sequence of Path
        The measurement files (:func:`find_files`), in the fleet table's order.
    columns, options
        As for ``robcal calibrate``: the column map and the calibration options.
    out_dir : path
        The output folder: one folder per file (:func:`folder_names`) and :data:`FLEET_FILES`.
        Earlier results there are refused unless ``force``, which also writes a model whose fit
        did not help (as ``calibrate``).
    reference : {"median", "previous"}
        What a campaign's parameters are compared with (:func:`campaign_drift`).
    workers, scheduler
        :func:`robcal.fanout.run`'s: worker count (default one per core), or the address of a
        running dask scheduler (``tcp://HOST:PORT``).
    progress : callable ``(done, total) -> None``, optional
    notes : sequence of str
        Notes to keep with the result (e.g. from :func:`find_files`).
    write : callable ``(result, folder) -> {name: path}``, optional
        Writes the fleet files into the (temporary) output folder before it is moved into
        place, e.g. :func:`robcal.report.fleet_report.write_fleet`; their final paths are the
        result's ``files``. None: only the campaigns' folders are written.

    Returns
    -------
    BatchResult
    """
    if reference not in DRIFT_REFERENCES:
        raise InputError(f"--drift must be {' or '.join(DRIFT_REFERENCES)}, got {reference!r}")
    if not paths:
        raise InputError("no measurement files to calibrate")
    names, renamed = folder_names(paths)
    final = Path(out_dir)
    with output_dir(final, force, (*FLEET_FILES, *names)) as tmp:
        items = [BatchItem(str(p), n, str(tmp / n), robot, columns, options, force)
                 for p, n in zip(paths, names, strict=True)]  # fmt: skip
        outcomes = fanout.run(
            calibrate_campaign, items, scheduler=scheduler, workers=workers, progress=progress
        )
        campaigns = [
            o.value if o.value is not None else
            CampaignSummary(item.path, item.name, "failed", _one_line(o.error or "no result"))
            for item, o in zip(items, outcomes, strict=True)
        ]  # fmt: skip
        drift = campaign_drift(campaigns, reference)
        result = BatchResult(robot.name, campaigns, drift, reference, notes=[*notes, *renamed])
        written = write(result, tmp) if write is not None else {}
    files = {k: final / p.relative_to(tmp) for k, p in written.items()}
    return replace(result, files=files)
