"""The decisions ``robcal simulate`` and ``robcal plan`` make, made by the library: the Python
API refuses the same option mixes with the same words, and reads a plan beside a poses file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robcal.errors import DataError, InputError
from robcal.gravity import Payload
from robcal.io import load_robot
from robcal.planning.candidates import Constraints
from robcal.planning.request import PlanRequest
from robcal.simulation_request import (
    SimulationRequest,
    poses_file_stations,
    simulate_request,
    simulation_loading,
)


@pytest.mark.parametrize(
    ("request_", "words"),
    [
        (SimulationRequest(poses=0), "--poses and --stations must be at least 1"),
        (SimulationRequest(path="spiral"), "--path must be 'random' or 'trajectory'"),
        (SimulationRequest(poses_file=Path("p.csv"), path="trajectory"), "drop --path"),
        (SimulationRequest(poses_file=Path("p.csv"), poses=20), "drop --poses"),
        (SimulationRequest(anchor=(1.0, 2.0, 3.0)), "--anchor applies to --poses-file only"),
        (SimulationRequest(unmodelled_rms_mm=0.5), "--unmodelled applies to --path trajectory"),
        (SimulationRequest(path="trajectory", stations=2), "reads one station"),
        (SimulationRequest(path="trajectory", offset_mm=1.0), "--offset applies"),
        (SimulationRequest(path="trajectory", pulley_mm=5.0), "--pulley and --sensor-quad"),
        (SimulationRequest(pulley_mm=-1.0), "--pulley must be a radius of 0 or more"),
        (SimulationRequest(sensor_quad=float("nan")), "--sensor-quad must be a number"),
        (SimulationRequest(path="trajectory", second_payload_kg=3.0), "apply to --path random"),
    ],
)
def test_simulation_request_refuses_what_does_not_fit(
    request_: SimulationRequest, words: str
) -> None:
    with pytest.raises(InputError, match=words.replace("(", r"\(")):
        request_.check()


def test_simulation_loading_needs_a_compliance_and_alternates_the_payload() -> None:
    er20 = load_robot("er20_c10")
    with pytest.raises(InputError, match="add --compliance"):
        simulation_loading(er20, SimulationRequest(payload=Payload(5.0, np.zeros(3))), 4)
    c = np.zeros(6)
    c[1] = 2e-6
    req = SimulationRequest(compliance=c, payload=Payload(5.0, np.array([0, 0, 100.0])),
                            second_payload_kg=0.0)  # fmt: skip
    loading = simulation_loading(er20, req, 4)
    assert loading is not None
    assert list(loading.payloads(4)) == [5.0, 0.0, 5.0, 0.0]
    assert loading.payload_com == (0.0, 0.0, 100.0)


def test_simulate_request_draws_the_campaign_it_describes() -> None:
    er20 = load_robot("er20_c10")
    sim = simulate_request(er20, SimulationRequest(poses=12, stations=2, seed=3))
    assert sim.data.measured.shape == (12,) and sim.data.labels == ("A", "B")
    assert sim.description == "12 poses, 2 station(s)" and sim.notes == ()
    again = simulate_request(er20, SimulationRequest(poses=12, stations=2, seed=3))
    assert np.array_equal(sim.data.measured, again.data.measured)
    with pytest.raises(InputError, match="applies to er20_c10 only"):
        simulate_request(load_robot("ur5"), SimulationRequest(errors="paper"))


def test_poses_file_stations_reads_the_plan_beside_the_file(tmp_path: Path) -> None:
    from robcal.io.dataset import read_poses

    er20 = load_robot("er20_c10")
    poses = tmp_path / "poses.csv"
    rows = [f"{k},{10 + k},5,10,0,30,0,{'AB'[k % 2]}" for k in range(6)]
    poses.write_text("j1,j2,j3,j4,j5,j6,station\n" + "\n".join(rows) + "\n", encoding="utf-8")
    given = read_poses(poses, 6)
    default = poses_file_stations(poses, given, None, 1, er20)
    assert default.source == "default placement" and default.note is not None
    plan = {"anchors_mm": {"A": [1500.0, 0.0, 100.0], "B": [0.0, 1500.0, 100.0]}}
    (tmp_path / "plan.json").write_text(json.dumps(plan), encoding="utf-8")
    planned = poses_file_stations(poses, given, None, 1, er20)
    assert planned.labels == ("A", "B") and planned.station_column
    assert planned.anchors == ((1500.0, 0.0, 100.0), (0.0, 1500.0, 100.0))
    assert planned.note == f"anchors from {tmp_path / 'plan.json'}"
    with pytest.raises(InputError, match="drop --anchor"):
        poses_file_stations(poses, given, (1.0, 2.0, 3.0), 1, er20)
    with pytest.raises(InputError, match="drop --stations"):
        poses_file_stations(poses, given, None, 3, er20)
    (tmp_path / "plan.json").write_text(json.dumps({"anchors_mm": {"A": [1.0, 2, 3]}}))
    with pytest.raises(DataError, match="station 'B' has no anchor"):
        poses_file_stations(poses, given, None, 1, er20)


def test_plan_request_refuses_what_does_not_fit() -> None:
    er20 = load_robot("er20_c10")
    box = np.stack([er20.q_min, er20.q_max], axis=1)
    cons = Constraints(box)
    anchors = [(1500.0, 0.0, 100.0)]
    region = np.array([[1000.0, 2000.0], [-500.0, 500.0], [0.0, 500.0]])
    cases = [
        (PlanRequest(cons, candidates=99), "--candidates must be at least 100, got 99"),
        (PlanRequest(cons, anchors=anchors, audit=Path("x.csv")), "--audit takes the anchors"),
        (PlanRequest(Constraints(box, cable=(100.0, 3000.0)), instrument="tracker"),
         "--cable applies to --instrument drawwire only"),
        (PlanRequest(cons, anchors=anchors, anchor_region=region), "not both"),
        (PlanRequest(cons, anchors=anchors, stations=2), "--stations 2 but 1 anchor(s)"),
    ]  # fmt: skip
    for req, words in cases:
        with pytest.raises(InputError) as err:
            req.check()
        assert words in str(err.value)
    PlanRequest(cons, anchors=anchors * 2, stations=2).check()
