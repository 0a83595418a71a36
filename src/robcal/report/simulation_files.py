"""What ``robcal simulate`` writes: the measurement file, the true robot and the truth."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robcal.io.dataset import write_dataset
from robcal.io.robot_file import robot_to_yaml
from robcal.simulation import SyntheticStations
from robcal.units import to_display


def write_simulation(
    sim: SyntheticStations,
    errors: Mapping[str, float],
    out_dir: str | Path,
    fmt: str = "csv",
    seed: int = 0,
    noise_mm: float = 0.02,
) -> tuple[Path, Path, Path]:
    """Write ``data.<fmt>``, ``true_robot.yaml`` and ``truth.json`` into ``out_dir``.

    Parameters
    ----------
    sim : SyntheticStations
        From :func:`robcal.simulation.simulate_stations` or
        :func:`robcal.simulation.trajectory_campaign`. Its unmodelled reading error, if any,
        becomes the data file's ``unmodelled_mm`` column (beside ``true_distance``, the true
        geometric distance) and its description (path, unmodelled error) joins ``truth.json``.
    errors : mapping of str to float
        The parameter errors of the true robot (mm or rad); ``truth.json`` shows angles in deg.
    out_dir : path of an existing folder.
    fmt : {"csv", "xlsx", "parquet"}
    seed : int
        The generator's seed, named in the true robot's description.
    noise_mm : float
        Half-width of the uniform noise (mm).

    Returns
    -------
    The paths of the data file, the true robot and the truth, in that order.
    """
    out = Path(out_dir)
    several = len(sim.labels) > 1
    extra = {"true_distance": sim.true}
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
            label: {"anchor": list(s.anchor), "offset": s.offset, "scale": s.scale}
            for label, s in zip(sim.labels, sim.sensors, strict=True)
        },
        "noise": {"kind": "uniform", "half_width_mm": noise_mm},
        **sim.description,
    }
    truth_path = out / "truth.json"
    truth_path.write_text(json.dumps(truth, indent=2))
    return data_path, robot_path, truth_path
