"""Contact instruments through the command line: ``robcal simulate --instrument plane|fixed-point``
then ``robcal calibrate --instrument ... --data``, a campaign mixing draw-wire and planes, and
bad input (one line, exit 2).

The simulated ER20-C10 carries the paper's Table 2 errors; the noise is uniform +-0.02 mm (std
0.0115 mm) on every contact: along a plane's normal, on each coordinate of a seated ball.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robcal.cli import app

runner = CliRunner()


def _simulate(out: Path, *args: str) -> Path:
    res = runner.invoke(app, ["simulate", "--errors", "paper", "--noise", "0.02", "--poses",
                              "150", "--out", str(out), *args])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out / "data.csv"


def _calibrate(out: Path, *args: str) -> tuple[int, str, dict | None]:
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--no-curve", "--out",
                              str(out), *args])  # fmt: skip
    doc = json.loads((out / "result.json").read_text()) if (out / "result.json").is_file() else None
    return res.exit_code, res.output, doc


@pytest.mark.slow
def test_planes_simulated_then_calibrated_reach_the_noise_floor(tmp_path: Path) -> None:
    """3 planes, 150 touches: the 30 held-out touches at the noise floor, the model written,
    one link length held (nothing fixes the size), the base never seen."""
    data = _simulate(tmp_path / "sim", "--instrument", "plane", "--planes", "3")
    truth = json.loads((tmp_path / "sim" / "truth.json").read_text())
    assert truth["instrument"] == "plane" and set(truth["planes"]) == {"table", "wall", "side"}
    assert set(pd.read_csv(data).columns) == {"j1", "j2", "j3", "j4", "j5", "j6", "plane"}
    code, output, doc = _calibrate(tmp_path / "cal", "--instrument", "touch-probe",
                                   "--probe-radius", "3", "--data", str(data))  # fmt: skip
    assert code == 0, output
    assert doc is not None
    ((name, part),) = doc["parts"].items()
    v = part["validation"]
    assert doc["input"] == "data" and name == data.stem
    assert part["instrument"] == "plane" and v["n"] == 30 and part["verdict"]["helps"]
    assert v["before_tool"]["rms"] > 0.1  # the tool point alone leaves the Table 2 errors
    assert v["after"]["rms"] <= 0.016
    assert (tmp_path / "cal" / "calibrated_robot.yaml").is_file()
    assert "a[2]" not in doc["identifiability"]["chosen"]
    assert any(w.startswith("a[2] is held at its drawing") for w in doc["warnings"])
    reasons = {e["name"]: e["reason"] for e in doc["identifiability"]["eliminated"]}
    assert "the base is never seen" in reasons["d[1]"]


@pytest.mark.slow
def test_sockets_simulated_then_calibrated_reach_the_noise_floor(tmp_path: Path) -> None:
    """2 sockets 300 mm apart, 150 poses: the known distance fixes the size (no length held);
    a pose's validation error is the length of its 3-vector, so the RMS per coordinate is that
    RMS over sqrt(3)."""
    data = _simulate(tmp_path / "sim", "--instrument", "fixed-point", "--points", "2")
    truth = json.loads((tmp_path / "sim" / "truth.json").read_text())
    assert truth["distances"] == {"A-B": pytest.approx(300.0)}
    code, output, doc = _calibrate(tmp_path / "cal", "--instrument", "socket", "--distances",
                                   "A-B:300", "--data", str(data))  # fmt: skip
    assert code == 0, output
    assert doc is not None
    (part,) = doc["parts"].values()
    v = part["validation"]
    assert v["error"] == "position" and v["n"] == 30 and part["verdict"]["helps"]
    assert v["before_tool"]["rms"] > 0.1
    assert v["after"]["rms"] / np.sqrt(3.0) <= 0.016
    assert "a[2]" in doc["identifiability"]["chosen"]
    assert not any("held at its drawing" in w for w in doc["warnings"])
    assert {p["name"] for p in doc["parameters"]} >= {"point[A].x", "point[B].tilt_u"}


def _one_line_exit_2(out: Path, *args: str) -> str:
    code, output, doc = _calibrate(out, *args)
    assert code == 2, output
    assert doc is None and not out.exists()
    text = output.strip()
    assert len(text.splitlines()) == 1 and text.startswith("robcal: error: "), text
    return text


@pytest.fixture(scope="module")
def touches(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    folder = tmp_path_factory.mktemp("touches")
    return pd.read_csv(_simulate(folder, "--instrument", "plane"))


def test_an_unknown_label_column_is_one_line(tmp_path: Path, touches: pd.DataFrame) -> None:
    touches.to_csv(tmp_path / "t.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--label", "surface",
                            "--data", str(tmp_path / "t.csv"))  # fmt: skip
    assert "no label column 'surface' (the plane each touch is on)" in text
    assert "name it with --label" in text
    touches.rename(columns={"plane": "Plane"}).to_csv(tmp_path / "u.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--data",
                            str(tmp_path / "u.csv"))  # fmt: skip
    assert "no label column 'plane'" in text and "did you mean 'Plane'?" in text


def test_a_plane_with_too_few_touches_is_one_line(tmp_path: Path, touches: pd.DataFrame) -> None:
    few = touches.copy()
    few.loc[[4, 40], "plane"] = "fixture"
    few.to_csv(tmp_path / "few.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--data",
                            str(tmp_path / "few.csv"))  # fmt: skip
    assert "plane 'fixture' has 2 touches" in text and "touch it at least 3 times" in text


def test_planes_all_parallel_are_one_line(tmp_path: Path, touches: pd.DataFrame) -> None:
    """The table's touches split between two labels: two parallel planes, and one plane alone."""
    table = touches[touches["plane"] == "table"].copy()
    table.loc[table.index[::2], "plane"] = "table-2"
    table.to_csv(tmp_path / "par.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--data",
                            str(tmp_path / "par.csv"))  # fmt: skip
    assert "all 2 planes are parallel" in text and "touch three planes of different" in text
    touches[touches["plane"] == "wall"].to_csv(tmp_path / "one.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--data",
                            str(tmp_path / "one.csv"))  # fmt: skip
    assert "the one plane sees the probe only along one direction" in text


def test_contact_options_that_do_not_fit_are_one_line(tmp_path: Path,
                                                      touches: pd.DataFrame) -> None:  # fmt: skip
    touches.to_csv(tmp_path / "t.csv", index=False)
    data = ["--data", str(tmp_path / "t.csv")]
    out = tmp_path / "out"
    assert "add --instrument plane" in _one_line_exit_2(out, "--probe-radius", "3", *data)
    assert "between sockets" in _one_line_exit_2(out, "--instrument", "plane", "--distances",
                                                 "A-B:300", *data)  # fmt: skip
    assert "--distance: for a file of readings" in _one_line_exit_2(
        out, "--instrument", "plane", "--distance", "wire", *data)  # fmt: skip
    assert "--drop-outliers: for a file of readings" in _one_line_exit_2(
        out, "--instrument", "plane", "--drop-outliers", *data)  # fmt: skip
    assert "goes in a campaign file" in _one_line_exit_2(out, "--instrument", "ballbar", *data)
    text = _one_line_exit_2(out, "--instrument", "fixed-point", "--distances", "A-B", *data)
    assert "'A-B' is not A-B:MM" in text
    res = runner.invoke(app, ["simulate", "--instrument", "plane", "--stations", "2", "--out",
                              str(tmp_path / "sim")])  # fmt: skip
    assert res.exit_code == 2 and "--stations: draw-wire options" in res.output
    res = runner.invoke(app, ["simulate", "--instrument", "plane", "--planes", "4", "--out",
                              str(tmp_path / "sim")])  # fmt: skip
    assert res.exit_code == 2 and "--planes takes 1 to 3" in res.output


@pytest.mark.slow
def test_a_draw_wire_and_plane_campaign_validates_both_parts(tmp_path: Path) -> None:
    """The same true robot read by a draw-wire station and touching three planes: the wire
    fixes the size the planes cannot, so no length is held and a[2] is identified; each part's
    held-out rows are at the noise floor."""
    wire = _simulate(tmp_path / "wire")
    touch = _simulate(tmp_path / "touch", "--instrument", "plane")
    text = ("parts:\n"
            f"  - {{name: wire, instrument: drawwire, file: {wire}}}\n"
            f"  - {{name: touches, instrument: plane, file: {touch}, radius: 3.0}}\n")  # fmt: skip
    (tmp_path / "c.yaml").write_text(text)
    code, output, doc = _calibrate(tmp_path / "cal", "--campaign", str(tmp_path / "c.yaml"))
    assert code == 0, output
    assert doc is not None and doc["verdict"]["helps"]
    parts = {n: p for n, p in doc["parts"].items() if p["validation"]}
    assert set(parts) == {"wire", "touches"}
    for p in parts.values():
        assert p["verdict"]["helps"] and p["validation"]["after"]["rms"] <= 0.016, p
    assert "a[2]" in doc["identifiability"]["chosen"]
    assert not any("held at its drawing" in w for w in doc["warnings"])
    assert (tmp_path / "cal" / "calibrated_robot.urdf").is_file()


PANDA = Path(__file__).parent / "data" / "mukca_panda_2"


@pytest.mark.slow
def test_the_panda_sockets_through_the_cli(tmp_path: Path) -> None:
    """The MUKCa Panda's ``front_center`` placement (two sockets 50 mm apart, joints in rad):
    joint 4's offset moves by about 1.27 deg, 4x the default 0.3 deg tolerance, so the model is
    not handed out (exit 1); the upstream tool's calibrated URDF moved it by as much. With that
    tolerance widened the model is written, and its joint 4 offset agrees with upstream's."""
    from robcal.io import load_robot, robot_from_urdf

    args = ["--robot", str(PANDA / "panda.urdf"), "--instrument", "fixed-point", "--distances",
            "A-B:50", "--joint-unit", "rad", "--sigma", "0.1", "--data",
            str(PANDA / "panda_2_front_center.csv")]  # fmt: skip
    res = runner.invoke(app, ["calibrate", "--no-curve", "--out", str(tmp_path / "a"), *args])
    assert res.exit_code == 1, res.output
    doc = json.loads((tmp_path / "a" / "result.json").read_text())
    assert doc["implausible"] == ["theta[4]"]
    assert not (tmp_path / "a" / "calibrated_robot.yaml").exists()
    ((_, part),) = [(n, p) for n, p in doc["parts"].items() if p["validation"]]
    v = part["validation"]
    assert part["verdict"]["helps"] and v["before_tool"]["rms"] > 5.0 > 0.5 > v["after"]["rms"]
    res = runner.invoke(app, ["calibrate", "--no-curve", "--out", str(tmp_path / "b"), *args,
                              "--tolerance", "theta[4]=1.5"])  # fmt: skip
    assert res.exit_code == 0, res.output
    nominal = robot_from_urdf(PANDA / "panda.urdf")
    upstream = robot_from_urdf(PANDA / "panda_mukca_calibrated.urdf")
    ours = load_robot(tmp_path / "b" / "calibrated_robot.yaml")
    moved = np.degrees(np.array([ours.theta[3], upstream.theta[3]]) - nominal.theta[3])
    assert moved[1] == pytest.approx(-1.26, abs=0.01)
    assert moved[0] == pytest.approx(moved[1], abs=0.05)


def test_campaign_contact_parts_read_their_keys(tmp_path: Path) -> None:
    """A campaign's fixed-point part takes ``distances`` and a label column of its own; a
    plane's ``radius`` on it, or a distance that is not A-B: MM, is refused naming the field."""
    from robcal.campaign import load_campaign
    from robcal.errors import DataError
    from robcal.io.contact_file import ContactColumns

    (tmp_path / "s.csv").write_text("j1,j2,j3,j4,j5,j6,socket\n" + "0,0,0,0,0,0,A\n" * 3)
    good = ("parts:\n  - {name: s, instrument: ball-in-socket, file: s.csv, "
            "columns: {label: socket}, distances: {A-B: 50}}\n")  # fmt: skip
    (tmp_path / "c.yaml").write_text(good)
    (part,) = load_campaign(tmp_path / "c.yaml").parts
    assert part.instrument == "fixed-point" and part.sigma == 0.02
    assert isinstance(part.columns, ContactColumns)
    assert part.columns.label == "socket" and part.columns.distances == (("A", "B", 50.0),)
    for bad, message in (("radius: 3", r"field 'parts\[0\].radius' is for plane parts"),
                         ("distances: {A-B: -5}", r"distance A-B must be a positive number"),
                         ("distances: {A-B-C: 5}", r"two sockets joined by one '-'")):  # fmt: skip
        (tmp_path / "c.yaml").write_text(good.replace("distances: {A-B: 50}", bad))
        with pytest.raises(DataError, match=message):
            load_campaign(tmp_path / "c.yaml")


@pytest.mark.slow
def test_a_socket_part_that_only_validates_is_a_placement_of_its_own(tmp_path: Path) -> None:
    """Calibrated on every pose of ``front_center``, validated on ``front_left`` with its
    sockets re-identified under each model: the table's mean is the MUKCa tool's "mean distance
    to the socket mean" (the nominal robot's exactly), and the calibrated robot's matches the
    upstream URDF's on that placement within 5%."""
    from robcal.contact_study import socket_spread
    from robcal.io import robot_from_urdf

    csv = {name: PANDA / f"panda_2_{name}.csv" for name in ("front_center", "front_left")}
    (tmp_path / "c.yaml").write_text(
        "parts:\n"
        f"  - {{name: center, instrument: fixed-point, file: {csv['front_center']}, "
        "units: {joints: rad}, sigma: 0.1, distances: {A-B: 50}, use: identify}\n"
        f"  - {{name: left, instrument: fixed-point, file: {csv['front_left']}, "
        "units: {joints: rad}, sigma: 0.1, use: validate}\n"
    )  # fmt: skip
    res = runner.invoke(app, ["calibrate", "--robot", str(PANDA / "panda.urdf"), "--campaign",
                              str(tmp_path / "c.yaml"), "--tolerance", "theta[4]=1.5",
                              "--no-curve", "--out", str(tmp_path / "out")])  # fmt: skip
    assert res.exit_code == 0, res.output
    parts = json.loads((tmp_path / "out" / "result.json").read_text())["parts"]
    ((name, part),) = [(n, p) for n, p in parts.items() if p["validation"]]
    v = part["validation"]
    df = pd.read_csv(csv["front_left"])
    q, labels = df[[f"j{i}" for i in range(1, 8)]].to_numpy(), df["point"].astype(str).tolist()
    nominal = robot_from_urdf(PANDA / "panda.urdf")
    upstream = robot_from_urdf(PANDA / "panda_mukca_calibrated.urdf")
    assert name == "left" and v["n"] == 60 and part["verdict"]["helps"]
    assert v["before"]["mean"] == pytest.approx(socket_spread(nominal, q, labels), rel=1e-9)
    assert v["after"]["mean"] <= 1.05 * socket_spread(upstream, q, labels)


def test_joints_in_radians_read_as_degrees_are_one_line(tmp_path: Path,
                                                        touches: pd.DataFrame) -> None:  # fmt: skip
    """Read as degrees, radians barely move the robot, and a plane fit would still 'help':
    the joint-unit check of a measurement file refuses the contact file first."""
    rad = touches.copy()
    joints = [f"j{i}" for i in range(1, 7)]
    rad[joints] = np.radians(rad[joints])
    rad.to_csv(tmp_path / "rad.csv", index=False)
    text = _one_line_exit_2(tmp_path / "out", "--instrument", "plane", "--data",
                            str(tmp_path / "rad.csv"))  # fmt: skip
    assert "they look like radians; add --joint-unit rad" in text
