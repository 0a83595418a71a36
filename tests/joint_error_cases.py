"""Simulated campaigns with joint errors (latency, transmission errors, backlash) calibrated
through the same stages as ``robcal calibrate``: what tests/test_latency.py,
tests/test_harmonics.py and tests/test_backlash.py share."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robcal.calibration import CalibrationOptions, calibrate
from robcal.io import load_robot, read_dataset
from robcal.report.simulation_files import write_simulation
from robcal.simulation_request import SimulationRequest, simulate_request

#: The noise floor of a reading: uniform +-0.02 mm has a standard deviation of 0.0115 mm.
NOISE_MM = 0.02
FLOOR_MM = NOISE_MM / np.sqrt(3.0)


@dataclass(frozen=True)
class Outcome:
    """Recovered values and standard deviations (internal units) by record name, the truth
    file, and the validation RMS (mm)."""

    value: dict[str, float]
    std: dict[str, float]
    truth: dict[str, Any]
    validation_rms: float
    result: Any


def run(folder: Path, extras: tuple[str, ...], **request: Any) -> Outcome:
    """Simulate ``request`` on the ER20-C10, write it as ``robcal simulate`` does, read it back
    and calibrate it with ``extras`` (no prior-strength curve)."""
    import json

    nominal = load_robot("er20_c10")
    sim = simulate_request(nominal, SimulationRequest(noise_mm=NOISE_MM, **request))
    data_path, _, truth_path = write_simulation(sim.data, sim.errors, folder, seed=0,
                                                noise_mm=NOISE_MM)  # fmt: skip
    dataset = read_dataset(data_path, nominal.n_joints)
    result = calibrate(nominal, dataset, CalibrationOptions(extras=extras, curve=False))
    est = result.estimate
    value = {n: float(v) for n, v in zip(est.names, est.delta, strict=True)}
    std = {n: float(s) for n, s in zip(est.names, est.std, strict=True)}
    rms = float(np.sqrt(np.mean(np.square(result.validation.after))))
    return Outcome(value, std, json.loads(truth_path.read_text()), rms, result)
