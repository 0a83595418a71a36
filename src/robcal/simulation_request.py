"""What ``robcal simulate`` makes, as one request the Python API can make too.

A :class:`SimulationRequest` says which synthetic campaign to draw: random poses read by one or
more draw-wire stations, a continuous trajectory read by one station (an ill-conditioned
campaign with an unmodelled error), or the poses of a given file (a plan's ``poses.csv``); the
true geometric errors (the paper's Table 2 or random ones), the noise, the sensor errors, and a
compliant robot bending under a payload. :func:`simulate_request` checks that the request's
parts fit together (one :class:`~robcal.errors.InputError` naming the option otherwise), reads
the poses file, chooses the stations' anchors (:func:`poses_file_stations`: ``anchor``, else the
``plan.json`` beside the poses file, else the default placement) and simulates with
:mod:`robcal.simulation`. Nothing here prints or writes: the result goes to
:func:`robcal.report.simulation_files.write_simulation`.

>>> from robcal.io import load_robot
>>> sim = simulate_request(load_robot("er20_c10"), SimulationRequest(poses=20, stations=2))
>>> sim.data.measured.shape, sim.description
((20,), '20 poses, 2 station(s)')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal import simulation
from robcal.contact_simulation import ContactData
from robcal.errors import DataError, InputError
from robcal.gravity import Payload
from robcal.joint_error_simulation import JointErrors, with_joint_errors
from robcal.measurements.fixed_point import FixedPoints
from robcal.pipeline.contact import CONTACT
from robcal.robot import Robot
from robcal.simulation import Loading, NoiseModel, SyntheticStations
from robcal.sizes import pose_bytes, require
from robcal.thermal_simulation import Warming, with_warming

#: Poses of a drawn campaign when the request names none.
DEFAULT_POSES = 100
#: The kinds of drawn campaign.
PATHS = ("random", "trajectory")
#: ``errors`` values that mean the paper's Table 2 (``seed`` kept for existing scripts).
PAPER_ERRORS = ("paper", "seed")
#: RMS (mm) of a trajectory's unmodelled reading error when the request names none.
DEFAULT_UNMODELLED_MM = 1.0


@dataclass(frozen=True)
class SimulationRequest:
    """One synthetic campaign, as ``robcal simulate``'s options describe it.

    Attributes
    ----------
    poses : int
        Poses to draw (not with ``poses_file``, which sets them).
    stations : int
        Draw-wire stations (``path="random"``; a poses file's station column sets them).
    errors : {"random", "paper", "seed"}
        The true geometric errors: random within the tolerances, or the paper's Table 2
        (er20_c10 only).
    noise_mm : float
        Half-width of the uniform noise on each reading (mm).
    offset_mm : float
        Zero offset of every station's sensor (mm; not along a trajectory).
    seed : int
        Seed of the generator (poses, errors, noise).
    path : {"random", "trajectory"}
        Poses uniform within the limits, or a continuous path in a small region.
    unmodelled_rms_mm : float, optional
        RMS of the trajectory's cable-direction reading error (trajectory only; default 1 mm).
    poses_file : Path, optional
        Read at these poses, in file order (:func:`robcal.io.dataset.read_poses`).
    anchor : (x, y, z), optional
        The one station's anchor of a poses file (mm).
    compliance : array (n_joints,), optional
        True joint compliance (rad/(N m)): the joints bend under gravity.
    payload : Payload, optional
        The payload that loads a compliant robot.
    second_payload_kg : float, optional
        Every other pose carries this payload mass instead (kg).
    pulley_mm, sensor_quad : float
        Every true station's guide-pulley radius (mm) and quadratic reading term (1/mm).
    instrument : {"drawwire", "plane", "fixed-point"}
        Draw-wire readings, or touches of planes (:func:`robcal.contact_simulation.
        simulate_planes`) or a ball seated in sockets (``simulate_sockets``): joints and a
        label only, the noise the contact's own.
    planes, points : int, optional
        How many of robcal's default planes (1 to 3; default 3) or sockets (1 to 3; default
        2, 300 mm apart) the contacts are on.
    joint_errors : JointErrors
        A latency (samples of row order), joint transmission errors and backlash
        (:mod:`robcal.joint_error_simulation`).
    rezero : tuple of (int, float)
        The sensors re-zeroed: from file row ``row`` on (header = row 1) every reading is
        ``mm`` more (:func:`robcal.simulation.rezeroed`), for each ``(row, mm)``.
    warming : Warming, optional
        The arm warms along the rows and its lengths expand (:mod:`robcal.thermal_simulation`):
        a ``temperature_c`` column.
    """

    poses: int = DEFAULT_POSES
    stations: int = 1
    errors: str = "random"
    noise_mm: float = 0.02
    offset_mm: float = 0.0
    seed: int = 0
    path: str = "random"
    unmodelled_rms_mm: float | None = None
    poses_file: Path | None = None
    anchor: tuple[float, float, float] | None = None
    compliance: NDArray[np.float64] | None = None
    payload: Payload | None = None
    second_payload_kg: float | None = None
    pulley_mm: float = 0.0
    sensor_quad: float = 0.0
    instrument: str = "drawwire"
    planes: int | None = None
    points: int | None = None
    joint_errors: JointErrors = field(default_factory=JointErrors)
    rezero: tuple[tuple[int, float], ...] = ()
    warming: Warming | None = None

    def check(self) -> None:
        """Refuse options that do not fit together, before anything is read or drawn."""
        self._check_contact()
        file, path = self.poses_file is not None, self.path
        refusals = (
            (self.poses < 1 or self.stations < 1, "--poses and --stations must be at least 1"),
            (path not in PATHS, f"--path must be 'random' or 'trajectory', got {path!r}"),
            (file and path != "random", "--poses-file sets the poses; drop --path trajectory"),
            (file and self.poses != DEFAULT_POSES, "--poses-file sets the poses; drop --poses"),
            (not file and self.anchor is not None, "--anchor applies to --poses-file only"),
            (path == "random" and self.unmodelled_rms_mm is not None,
             "--unmodelled applies to --path trajectory only"),
            (path == "trajectory" and self.stations != 1,
             f"--path trajectory reads one station, got --stations {self.stations}"),
            (path == "trajectory" and self.offset_mm != 0.0,
             "--offset applies to --path random only"),
            (path == "trajectory" and (self.pulley_mm != 0.0 or self.sensor_quad != 0.0),
             "--pulley and --sensor-quad apply to --path random or --poses-file"),
            (not (math.isfinite(self.pulley_mm) and self.pulley_mm >= 0.0),
             f"--pulley must be a radius of 0 or more mm, got {self.pulley_mm:g}"),
            (not math.isfinite(self.sensor_quad),
             f"--sensor-quad must be a number (1/mm), got {self.sensor_quad:g}"),
            (path == "trajectory" and self._loads(),
             "--compliance and --payload apply to --path random or --poses-file"),
            (path == "random" and not file and self.joint_errors.latency != 0.0,
             "--latency needs a continuous row order: --path trajectory or --poses-file"),
            (not math.isfinite(self.joint_errors.latency),
             "--latency must be a number of samples"),
        )  # fmt: skip
        for refused, message in refusals:
            if refused:
                raise InputError(message)
        self._check_rezero()

    def _check_rezero(self, n_poses: int | None = None) -> None:
        """Rows of ``rezero`` after the first data row (file row 2) and, given the poses, at
        most the last one; finite steps."""
        last = "" if n_poses is None else f"..{n_poses + 1}"
        for row, mm in self.rezero:
            if row <= 2 or (n_poses is not None and row > n_poses + 1):
                raise InputError(f"--rezero: row {row} is not among the data rows after the first "
                                 f"(file rows 3{last}; header = row 1)")  # fmt: skip
            if not math.isfinite(mm):
                raise InputError(f"--rezero: row {row}: the change must be a number of mm")

    def _check_contact(self) -> None:
        """Refuse draw-wire options with a contact instrument, and the reverse."""
        from robcal import instruments

        name = instruments.get(self.instrument, "--instrument").name
        if name not in ("drawwire", *CONTACT):
            raise InputError(f"--instrument {name}: simulate writes drawwire, plane or "
                             "fixed-point files")  # fmt: skip
        if self.planes is not None and name != "plane":
            raise InputError("--planes applies to --instrument plane")
        if self.points is not None and name != "fixed-point":
            raise InputError("--points applies to --instrument fixed-point")
        if name == "drawwire":
            return
        wire = [opt for opt, given in (
            ("--stations", self.stations != 1), ("--offset", self.offset_mm != 0.0),
            ("--path", self.path != "random"), ("--unmodelled", self.unmodelled_rms_mm is not None),
            ("--anchor", self.anchor is not None),
            ("--pulley", self.pulley_mm != 0.0), ("--sensor-quad", self.sensor_quad != 0.0),
            ("--compliance, --payload", self._loads()),
            ("--latency, --harmonics, --backlash", bool(self.joint_errors)),
            ("--rezero", bool(self.rezero)),
            ("--temperature", self.warming is not None)) if given]  # fmt: skip
        if wire:
            raise InputError(f"{', '.join(wire)}: draw-wire options; --instrument {name} "
                             "simulates contacts (joints and a label) at random poses or a "
                             "plan's (--poses-file)")  # fmt: skip
        if self.poses_file is not None and (self.planes or self.points) is not None:
            raise InputError(f"--poses-file's plan.json states the {name}s; drop "
                             f"{'--planes' if name == 'plane' else '--points'}")  # fmt: skip
        if self.poses < 1:
            raise InputError("--poses must be at least 1")

    def _loads(self) -> bool:
        return (self.compliance is not None or self.payload is not None
                or self.second_payload_kg is not None)  # fmt: skip


@dataclass(frozen=True)
class Simulation:
    """A simulated campaign and what made it.

    Attributes
    ----------
    data : SyntheticStations or ContactData
        True robot, stations (or planes, sockets), poses and readings.
    errors : dict
        The true geometric errors (parameter name -> value, internal units).
    description : str
        One line: poses, stations and the sensor and load errors simulated.
    notes : tuple of str
        Where the anchors came from, for a poses file.
    station_column : bool or None
        Whether the data file gets a station column (None: as the stations need).
    """

    data: SyntheticStations | ContactData
    errors: dict[str, float]
    description: str
    notes: tuple[str, ...] = ()
    station_column: bool | None = None


@dataclass(frozen=True)
class FileStations:
    """The stations of a poses file: labels, anchors, where the anchors came from, whether the
    file has a station column, and a note saying so."""

    labels: tuple[str, ...]
    anchors: tuple[tuple[float, float, float], ...]
    source: str
    station_column: bool
    note: str | None = None


def simulate_request(nominal: Robot, request: SimulationRequest) -> Simulation:
    """The campaign ``request`` asks for, simulated on ``nominal`` plus its true errors.

    Raises
    ------
    InputError
        Options that do not fit together (:meth:`SimulationRequest.check`), a load without a
        compliance, the paper's errors on another robot.
    DataError
        A poses file that cannot be read, or whose stations have no planned anchor.
    """
    from robcal.io.dataset import read_poses

    request.check()
    if request.instrument != "drawwire":
        return simulate_contact(nominal, request)
    given = (read_poses(request.poses_file, nominal.n_joints)
             if request.poses_file is not None else None)  # fmt: skip
    n_sim = given.n_poses if given is not None else request.poses
    loading = simulation_loading(nominal, request, n_sim)
    rng = np.random.default_rng(request.seed)
    errs = true_errors(nominal, request.errors, rng)
    noise = NoiseModel("uniform", request.noise_mm)
    sensors: dict[str, Any] = {"pulley": request.pulley_mm, "quad": request.sensor_quad}
    notes: tuple[str, ...] = ()
    station_column = None
    if given is not None:
        assert request.poses_file is not None
        st = poses_file_stations(request.poses_file, given, request.anchor, request.stations,
                                 nominal)  # fmt: skip
        sim = simulation.simulate_at_poses(
            nominal, errs, given.q, given.station, st.anchors, rng, noise=noise,
            offsets=(request.offset_mm,) * len(st.anchors), labels=st.labels,
            description={"path": {"kind": "poses_file", "file": str(request.poses_file),
                                  "poses": given.n_poses, "anchors": st.source}},
            loading=loading, **sensors,
        )  # fmt: skip
        what = f"{given.n_poses} poses from {request.poses_file}, {len(st.labels)} station(s)"
        notes, station_column = (st.note,) if st.note else (), st.station_column
    elif request.path == "trajectory":
        rms = (DEFAULT_UNMODELLED_MM if request.unmodelled_rms_mm is None
               else request.unmodelled_rms_mm)  # fmt: skip
        sim = simulation.trajectory_campaign(nominal, errs, rng, request.poses, noise=noise,
                                             unmodelled_rms_mm=rms)  # fmt: skip
        what = (f"{request.poses} poses along a trajectory, 1 station, unmodelled error {rms:g} "
                "mm RMS")  # fmt: skip
    else:
        sim = simulation.simulate_stations(
            nominal, errs, request.poses, rng, n_stations=request.stations, noise=noise,
            offsets=(request.offset_mm,) * request.stations, loading=loading, **sensors,
        )  # fmt: skip
        what = f"{request.poses} poses, {request.stations} station(s)"
    sim = with_joint_errors(sim, nominal, request.joint_errors, loading)
    sim = with_warming(sim, nominal, request.warming, request.joint_errors, loading)
    request._check_rezero(n_sim)
    sim = rezeroed(sim, request.rezero)
    what += _errors_text(request, loading)
    return Simulation(sim, errs, what, notes, station_column)


def rezeroed(sim: SyntheticStations, steps: Sequence[tuple[int, float]]) -> SyntheticStations:
    """``sim`` with its sensors re-zeroed: from file row ``row`` on (header = row 1, so the
    ``row - 1``-th reading), every reading is ``mm`` more than before, for each ``(row, mm)``
    of ``steps`` (what ``robcal calibrate --segments`` fits); ``true`` too (it is the noise-free
    reading), and the description says so for the truth file."""
    if not steps:
        return sim
    change = np.zeros(sim.measured.size)
    for row, mm in steps:
        change[row - 2 :] += mm
    rezero = {
        "rezero": [{"row": int(r), "mm": float(v)} for r, v in steps],
        "rezero_rows": "file rows (header = 1): from that row on each reading is mm more",
    }
    return replace(sim, measured=sim.measured + change, true=sim.true + change,
                   description={**sim.description, **rezero})  # fmt: skip


def simulate_contact(nominal: Robot, request: SimulationRequest) -> Simulation:
    """Touches of the default planes or a ball seated in the default sockets
    (:mod:`robcal.contact_simulation`) by ``nominal`` plus its true errors; the note names
    what ``calibrate`` is to be told (the known distance, the probe radius)."""
    from robcal import contact_simulation as cs
    from robcal import instruments

    request.check()
    require(request.poses, pose_bytes(nominal.n_joints), "--poses", "poses")
    name = instruments.get(request.instrument).name
    rng = np.random.default_rng(request.seed)
    errs = true_errors(nominal, request.errors, rng)
    noise = NoiseModel("uniform", request.noise_mm)
    n = request.poses
    if request.poses_file is not None:
        data, what = planned_contacts(nominal, request, name, errs, rng, noise)
        n = data.q.shape[0]
    elif name == "plane":
        planes, half = cs.default_planes(nominal, count=request.planes or 3)
        data = cs.simulate_planes(nominal, errs, n, rng, planes, half, noise)
        what = f"{n} touches of {len(planes.labels)} plane(s) ({', '.join(planes.labels)})"
    else:
        free, known = cs.default_sockets(nominal, request.points or 2)
        tied = tuple((a, b, d) for (a, b), d in known.items())
        sockets = FixedPoints(free.labels, free.start, tied)
        data = cs.simulate_sockets(nominal, errs, n, rng, sockets, noise)
        what = f"{n} poses in {len(free.labels)} socket(s) ({', '.join(free.labels)})"
    truth = data.truth
    if isinstance(truth, FixedPoints):
        note = "calibrate with --instrument fixed-point" + "".join(
            f" --distances {a}-{b}:{d:.6g}" for a, b, d in truth.distances)  # fmt: skip
    else:
        note = (f"the probe ball's radius is {truth.radius:g} mm: calibrate with "
                f"--instrument plane --probe-radius {truth.radius:g}")  # fmt: skip
    return Simulation(data, errs, what + _errors_text(request, None), (note,))


def planned_contacts(
    nominal: Robot,
    request: SimulationRequest,
    name: str,
    errors: dict[str, float],
    rng: np.random.Generator,
    noise: NoiseModel,
) -> tuple[ContactData, str]:
    """The contacts of a plan's ``poses.csv`` (joints and the plan's label column) on the
    planes or sockets its ``plan.json`` states, made by the true robot from each planned pose
    (:func:`robcal.contact_simulation.contacts_at`), and the description line."""
    from robcal.contact_simulation import contacts_at
    from robcal.io.contact_file import ContactColumns, read_contact_file
    from robcal.planning.contact import read_plan_fixture
    from robcal.problems.contact import label_indices

    assert request.poses_file is not None
    plan_path = request.poses_file.parent / "plan.json"
    if not plan_path.is_file():
        raise DataError(f"{request.poses_file}: no plan.json beside it to state the {name}s; "
                        f"plan the poses with robcal plan --instrument {name}")  # fmt: skip
    fixture = read_plan_fixture(plan_path, name)
    planned = read_contact_file(request.poses_file, nominal.n_joints, ContactColumns(name))
    try:
        _, index = label_indices(planned.labels, fixture.labels)
    except InputError as exc:
        raise DataError(f"{request.poses_file}: {exc} (from {plan_path})") from None
    data = contacts_at(nominal, errors, planned.q, index, fixture.model, rng, noise)
    kind = "plane" if name == "plane" else "socket"
    what = (f"{planned.n_poses} planned contacts from {request.poses_file} on "
            f"{len(fixture.labels)} {kind}(s) ({', '.join(fixture.labels)})")  # fmt: skip
    return data, what


def _errors_text(request: SimulationRequest, loading: Loading | None) -> str:
    """The sensor and load errors of the description line, each after a comma."""
    what = ""
    if request.pulley_mm or request.sensor_quad:
        what += (f", pulley radius {request.pulley_mm:g} mm, quadratic term "
                 f"{request.sensor_quad:g} /mm")  # fmt: skip
    if request.rezero:
        what += ", re-zeroed at row(s) " + ", ".join(f"{r} ({v:+g} mm)" for r, v in request.rezero)
    if loading is not None:
        what += (", compliance "
                 + ", ".join(f"c[{j + 1}] {v:g}" for j, v in enumerate(loading.compliance) if v)
                 + " rad/(N m)")  # fmt: skip
    joint = request.joint_errors
    if joint.latency:
        what += f", readings {joint.latency:g} sample(s) late"
    if joint.harmonics:
        what += f", {len(joint.harmonics)} transmission-error harmonic(s)"
    if joint.backlash is not None:
        what += ", backlash " + ", ".join(f"{np.degrees(b):g}" for b in joint.backlash) + " deg"
    warm = request.warming
    if warm is not None:
        what += (f", {warm.start_c:g} to {warm.end_c:g} deg C ({warm.profile}), expansion "
                 f"{warm.coefficient * 1e6:g} um/(m K)")  # fmt: skip
    return what


def true_errors(nominal: Robot, errors: str, rng: np.random.Generator) -> dict[str, float]:
    """The true geometric errors ``errors`` names: the paper's Table 2 (er20_c10 only) or
    random ones within the tolerances (:func:`robcal.simulation.random_errors`)."""
    if errors in PAPER_ERRORS:
        if nominal.name != "er20_c10":
            raise InputError(f"--errors {errors} applies to er20_c10 only; use --errors random")
        return dict(simulation.SEED_ERRORS)
    if errors == "random":
        return simulation.random_errors(nominal, rng)
    raise InputError(f"--errors must be 'paper', 'seed' or 'random', got {errors!r}")


def simulation_loading(nominal: Robot, request: SimulationRequest, n_poses: int) -> Loading | None:
    """What bends the true robot's joints (:class:`robcal.simulation.Loading`), or None
    without a compliance; a payload without one is refused (it would load nothing)."""
    pay, second = request.payload, request.second_payload_kg
    if request.compliance is None:
        if pay is not None or second is not None:
            raise InputError("--payload and --second-payload load a compliant robot: add "
                             "--compliance")  # fmt: skip
        return None
    if second is not None and not second >= 0:
        raise InputError(f"--second-payload must be 0 kg or more, got {second}")
    c = np.asarray(request.compliance, dtype=np.float64)
    if c.shape != (nominal.n_joints,):
        raise InputError(f"{c.size} compliances for a robot of {nominal.n_joints} joints")
    first = 0.0 if pay is None else pay.mass
    com = (0.0, 0.0, 0.0) if pay is None else (float(pay.com[0]), float(pay.com[1]),
                                               float(pay.com[2]))  # fmt: skip
    return Loading(c, simulation.alternating_payloads(n_poses, first, second), com)


def poses_file_stations(
    poses_file: Path,
    given: Any,
    anchor: tuple[float, float, float] | None,
    stations: int,
    nominal: Robot,
) -> FileStations:
    """The stations of a poses file (``given``, :func:`robcal.io.dataset.read_poses`'s):
    their labels, and anchors from ``anchor`` (one station), else from the ``plan.json``
    beside the file (its ``anchors_mm``, by station label), else the default placement
    (:func:`robcal.simulation.station_anchors`)."""
    from robcal.io.dataset import read_plan_anchors

    station_column = given.station_labels != ("",)  # the file has a station column
    labels = given.station_labels if station_column else ("A",)
    if stations not in (1, len(labels)):
        raise InputError(f"{poses_file} has {len(labels)} station(s); --poses-file sets "
                         "the stations, drop --stations")  # fmt: skip
    plan_path = poses_file.parent / "plan.json"
    if anchor is not None:
        if len(labels) > 1:
            raise InputError(f"--anchor places one station, but {poses_file} has "
                             f"{len(labels)} ({', '.join(labels)}); drop --anchor")  # fmt: skip
        return FileStations(labels, (anchor,), "--anchor", station_column)
    planned = read_plan_anchors(plan_path) if plan_path.is_file() else None
    if planned is None:
        return FileStations(labels, simulation.station_anchors(nominal, len(labels)),
                            "default placement", station_column,
                            f"anchors: the default placement (no --anchor, no anchors_mm in "
                            f"{plan_path})")  # fmt: skip
    if not station_column:
        if len(planned) != 1:
            raise DataError(f"{poses_file}: no station column, but {plan_path} plans "
                            f"{len(planned)} stations ({', '.join(planned)}); add a station "
                            "column")  # fmt: skip
        labels = tuple(planned)
    for k, name in enumerate(labels):
        if name not in planned:
            row = int(given.rows[given.station == k][0])
            raise DataError(f"{poses_file} row {row}, column 'station': station {name!r} has "
                            f"no anchor in {plan_path} (anchors_mm has "
                            f"{', '.join(planned)})")  # fmt: skip
    return FileStations(labels, tuple(planned[name] for name in labels), str(plan_path),
                        station_column, f"anchors from {plan_path}")  # fmt: skip
