"""What ``robcal simulate`` writes: the measurement file, the true robot and the truth."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robcal.contact_simulation import ContactData
from robcal.io.contact_file import write_contact_file
from robcal.io.dataset import write_dataset
from robcal.io.robot_file import robot_to_yaml
from robcal.measurements.plane import Planes
from robcal.measurements.point_distance import PointDistance
from robcal.outputs import output_dir
from robcal.simulation import SyntheticStations
from robcal.units import to_display

#: Every file :func:`write_simulation` writes, in any ``--format``: a folder holding any of them
#: holds earlier results.
SIMULATION_FILES: tuple[str, ...] = (
    "data.csv",
    "data.xlsx",
    "data.parquet",
    "true_robot.yaml",
    "truth.json",
)


def write_simulation(
    sim: SyntheticStations | ContactData,
    errors: Mapping[str, float],
    out_dir: str | Path,
    fmt: str = "csv",
    seed: int = 0,
    noise_mm: float = 0.02,
    force: bool = False,
    station_column: bool | None = None,
) -> tuple[Path, Path, Path]:
    """Write ``data.<fmt>``, ``true_robot.yaml`` and ``truth.json`` into ``out_dir``, all or none.

    Parameters
    ----------
    sim : SyntheticStations or ContactData
        A contact simulation (:mod:`robcal.contact_simulation`) writes joints and a label
        column, its true planes or sockets in ``truth.json``. Readings from
        :func:`robcal.simulation.simulate_stations`,
        :func:`robcal.simulation.simulate_at_poses` or
        :func:`robcal.simulation.trajectory_campaign`. Its unmodelled reading error, if any,
        becomes the data file's ``unmodelled_mm`` column (beside ``true_distance``, the true
        geometric distance) and its description (path, unmodelled error) joins ``truth.json``.
    errors : mapping of str to float
        The parameter errors of the true robot (mm or rad); ``truth.json`` shows angles in deg.
    out_dir : path of the folder; created if missing.
    fmt : {"csv", "xlsx", "parquet"}
    seed : int
        The generator's seed, named in the true robot's description.
    noise_mm : float
        Half-width of the uniform noise (mm).
    force : bool
        Replace earlier results (:data:`SIMULATION_FILES`) in ``out_dir``; without it they are
        refused with an :class:`~robcal.errors.InputError`.
    station_column : bool, optional
        Write the data file's ``station`` column (each pose's station label); default only when
        there are several stations. True keeps the labels of a poses file with one station.

    Returns
    -------
    The final paths of the data file, the true robot and the truth, in that order.

    Notes
    -----
    The files are written through :func:`robcal.outputs.output_dir`: a failure, a full disk
    or Ctrl-C leaves ``out_dir`` as it was.
    """
    final = Path(out_dir)
    with output_dir(final, force, SIMULATION_FILES) as out:
        if isinstance(sim, ContactData):
            names = _write_contact(sim, errors, out, fmt, seed, noise_mm)
        else:
            names = _write(sim, errors, out, fmt, seed, noise_mm, station_column)
    data_path, robot_path, truth_path = (final / n for n in names)
    return data_path, robot_path, truth_path


def _write(
    sim: SyntheticStations,
    errors: Mapping[str, float],
    out: Path,
    fmt: str,
    seed: int,
    noise_mm: float,
    station_column: bool | None = None,
) -> tuple[str, str, str]:
    """Write the three files into ``out``; their names."""
    several = len(sim.labels) > 1 if station_column is None else station_column
    extra = {"true_distance": sim.true}
    if sim.payload_kg is not None:
        extra["payload_kg"] = sim.payload_kg
    if sim.temperature_c is not None:
        extra["temperature_c"] = sim.temperature_c
    if sim.unmodelled is not None:
        extra["unmodelled_mm"] = sim.unmodelled
    data_path = write_dataset(
        out / f"data.{fmt}",
        sim.q,
        sim.measured,
        [sim.labels[k] for k in sim.station] if several else None,
        extra=extra,
    )
    robot_path = out / "true_robot.yaml"
    robot_path.write_text(
        robot_to_yaml(sim.true_robot, f"true robot of a robcal simulation (seed {seed})")
    )
    units = {r.name: r.unit for r in sim.true_robot.parameters()}
    truth: dict[str, Any] = {
        "units": "mm, deg",
        "errors": {k: to_display(v, units[k]) for k, v in errors.items()},
        "stations": {
            label: _station_truth(s) for label, s in zip(sim.labels, sim.sensors, strict=True)
        },
        "noise": {"kind": "uniform", "half_width_mm": noise_mm},
        **sim.description,
    }
    truth_path = out / "truth.json"
    truth_path.write_text(json.dumps(truth, indent=2))
    return data_path.name, robot_path.name, truth_path.name


def _write_contact(
    sim: ContactData, errors: Mapping[str, float], out: Path, fmt: str, seed: int,
    noise_mm: float,
) -> tuple[str, str, str]:  # fmt: skip
    """A contact simulation's three files in ``out``: joints and the label column, the true
    robot, the truth (errors, the planes or sockets, the noise)."""
    truth_of: dict[str, Any]
    if isinstance(sim.truth, Planes):
        instrument, column = "plane", "plane"
        truth_of = {"planes": {lab: {"point": list(p), "normal": n.tolist()} for lab, p, n in
                               zip(sim.truth.labels, sim.truth.points, sim.truth.unit_normals(),
                                   strict=True)},
                    "probe_radius_mm": sim.truth.radius}  # fmt: skip
    else:
        instrument, column = "fixed-point", "point"
        pos = sim.truth.positions()[0]
        truth_of = {"sockets": {lab: pos[i].tolist() for i, lab in enumerate(sim.truth.labels)},
                    "distances": {f"{a}-{b}": d for a, b, d in sim.truth.distances}}  # fmt: skip
    data_path = write_contact_file(out / f"data.{fmt}", sim.q, column, sim.labels)
    robot_path = out / "true_robot.yaml"
    robot_path.write_text(
        robot_to_yaml(sim.true_robot, f"true robot of a robcal simulation (seed {seed})")
    )
    units = {r.name: r.unit for r in sim.true_robot.parameters()}
    along = "each plane's normal" if instrument == "plane" else "each coordinate of the ball"
    truth: dict[str, Any] = {
        "units": "mm, deg",
        "instrument": instrument,
        "errors": {k: to_display(v, units[k]) for k, v in errors.items()},
        **truth_of,
        "noise": {"kind": "uniform", "half_width_mm": noise_mm, "along": along},
    }
    truth_path = out / "truth.json"
    truth_path.write_text(json.dumps(truth, indent=2))
    return data_path.name, robot_path.name, truth_path.name


def _station_truth(sensor: PointDistance) -> dict[str, Any]:
    """A true station in ``truth.json``, named as its records (``sensor.quad`` ->
    ``quad``): anchor, offset and pulley radius (mm), scale (1), quadratic term (1/mm), and
    the pulley's swivel axis (a unit vector, not identified)."""
    return {
        "anchor": list(sensor.anchor),
        "offset": sensor.offset,
        "scale": sensor.scale,
        "quad": to_display(sensor.quad, "1/mm"),
        "radius": to_display(sensor.radius, "mm"),
        "pulley_axis": list(sensor.axis),
    }
