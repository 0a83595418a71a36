"""Every read path with metres and radians against the same data in mm and deg.

Each file is written twice from one set of values: once in mm and deg, once in m and rad (the
numbers divided by 1000 and converted to radians, 17 significant digits). Reading the second
with its units declared must give what the first gives, to round-off, on every path: a single
measurement file (options and a column-map file), a pair file (inline joints and a poses file),
a pose file (a pose map), a targets file, and a campaign whose parts declare ``units:``, through
to the calibration result. A path that ignored a declared unit reads m as mm or rad as deg and
is off by 1000 or 57.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.calibration import CalibrationOptions
from robcal.campaign import CampaignResult, calibrate_campaign, load_campaign
from robcal.io import load_robot
from robcal.io.dataset import ColumnMap, load_column_map, read_dataset, read_targets
from robcal.io.pair_file import PairColumns, read_pair_file
from robcal.io.pose_file import PoseColumns, load_pose_map, read_pose_file
from robcal.kinematics import forward, tool_points
from robcal.measurements import Position
from robcal.robot import Robot
from robcal.rotations import rpy_matrix
from robcal.simulation import SEED_ERRORS

ANCHORS = {"A": (1600.0, 900.0, 300.0), "B": (-400.0, 1700.0, 250.0)}
TRACKER = (100.0, -2000.0, 0.0, 0.0, 0.0, 0.5)
EXACT = {"rtol": 1e-12, "atol": 1e-9}  # mm and rad: what a unit conversion leaves


def _robot() -> Robot:
    return load_robot("er20_c10").with_tool([0.0, 0.0, 100.0])


def _q(rng: np.random.Generator, robot: Robot, n: int) -> np.ndarray:
    lo, hi = np.maximum(robot.q_min, -np.pi) * 0.8, np.minimum(robot.q_max, np.pi) * 0.8
    return rng.uniform(lo, hi, (n, 6))


def _joints(q: np.ndarray, unit: str, prefix: str = "j") -> dict[str, np.ndarray]:
    values = np.degrees(q) if unit == "deg" else q
    return {f"{prefix}{k + 1}": values[:, k] for k in range(q.shape[1])}


def _length(v: np.ndarray, unit: str) -> np.ndarray:
    return v if unit == "mm" else v / 1000.0


def _write(path: Path, table: dict[str, object]) -> Path:
    pd.DataFrame(table).to_csv(path, index=False, float_format="%.17g")
    return path


UNITS = [("deg", "mm"), ("rad", "m")]


# --- single measurement files -----------------------------------------------------------------


def _measurement_files(tmp_path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:  # type: ignore[type-arg]
    rng = np.random.default_rng(1)
    robot = _robot()
    q = _q(rng, robot, 12)
    points = tool_points(robot, q)
    dist = np.linalg.norm(points - ANCHORS["A"], axis=1)
    pos = Position(TRACKER).predict(points).reshape(-1, 3)
    files = {}
    for ju, lu in UNITS:
        t = {**_joints(q, ju), "distance": _length(dist, lu)}
        t |= {f"tcp_{c}": _length(points[:, k], lu) for k, c in enumerate("xyz")}
        t |= {f"{c}_t": _length(pos[:, k], lu) for k, c in enumerate("xyz")}
        files[lu] = _write(tmp_path / f"data_{lu}.csv", t)
    return q, dist, pos, files


def test_a_measurement_file_in_m_and_rad_reads_as_in_mm_and_deg(tmp_path: Path) -> None:
    q, dist, pos, files = _measurement_files(tmp_path)
    tcp = ("tcp_x", "tcp_y", "tcp_z")
    ref = read_dataset(files["mm"], 6, ColumnMap(tcp=tcp))
    si = read_dataset(files["m"], 6, ColumnMap(tcp=tcp, joint_unit="rad", length_unit="m"))
    np.testing.assert_allclose(ref.q, q, **EXACT)
    np.testing.assert_allclose(si.q, ref.q, **EXACT)
    np.testing.assert_allclose(si.distance, ref.distance, **EXACT)
    np.testing.assert_allclose(ref.distance, dist, **EXACT)
    assert si.tcp is not None and ref.tcp is not None
    np.testing.assert_allclose(si.tcp, ref.tcp, **EXACT)
    # positions: the same file read as a tracker's
    position = ("x_t", "y_t", "z_t")
    ref_p = read_dataset(files["mm"], 6, ColumnMap(position=position))
    si_p = read_dataset(files["m"], 6, ColumnMap(position=position, joint_unit="rad",
                                                 length_unit="m"))  # fmt: skip
    assert si_p.positions is not None and ref_p.positions is not None
    np.testing.assert_allclose(si_p.positions, ref_p.positions, **EXACT)
    np.testing.assert_allclose(ref_p.positions, pos, **EXACT)


def test_a_column_map_files_units_are_applied(tmp_path: Path) -> None:
    _, _, _, files = _measurement_files(tmp_path)
    (tmp_path / "map.yaml").write_text("units: {joints: rad, length: m}\n")
    cmap = load_column_map(tmp_path / "map.yaml")
    assert (cmap.joint_unit, cmap.length_unit) == ("rad", "m")
    si = read_dataset(files["m"], 6, cmap)
    ref = read_dataset(files["mm"], 6)
    np.testing.assert_allclose(si.q, ref.q, **EXACT)
    np.testing.assert_allclose(si.distance, ref.distance, **EXACT)


@pytest.mark.parametrize(("ju", "lu"), UNITS)
def test_targets_in_m_and_rad(tmp_path: Path, ju: str, lu: str) -> None:
    rng = np.random.default_rng(2)
    robot = _robot()
    q = _q(rng, robot, 5)
    p = tool_points(robot, q)
    t = {**_joints(q, ju), **{c: _length(p[:, k], lu) for k, c in enumerate("xyz")}}
    path = _write(tmp_path / "targets.csv", t)
    targets = read_targets(path, 6, joint_unit=ju, length_unit=lu)
    assert targets.q is not None and targets.positions is not None
    np.testing.assert_allclose(targets.q, q, **EXACT)
    np.testing.assert_allclose(targets.positions, p, **EXACT)


# --- pair files -------------------------------------------------------------------------------


def _pairs(tmp_path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    robot = _robot()
    qa, qb = _q(rng, robot, 8), _q(rng, robot, 8)
    length = np.linalg.norm(tool_points(robot, qa) - tool_points(robot, qb), axis=1)
    for ju, lu in UNITS:
        _write(tmp_path / f"bar_{lu}.csv", {**_joints(qa, ju, "a_j"), **_joints(qb, ju, "b_j"),
                                             "length_mm": _length(length, lu)})  # fmt: skip
        numbers = {"pose": np.arange(1, 17), **_joints(np.concatenate([qa, qb]), ju)}
        _write(tmp_path / f"poses_{lu}.csv", numbers)
        _write(tmp_path / f"bypose_{lu}.csv", {"a_pose": np.arange(1, 9),
                                               "b_pose": np.arange(9, 17),
                                               "length": _length(length, lu)})  # fmt: skip
    return qa, qb, length


def test_a_pair_file_in_m_and_rad_reads_as_in_mm_and_deg(tmp_path: Path) -> None:
    qa, qb, length = _pairs(tmp_path)
    ref = read_pair_file(tmp_path / "bar_mm.csv", 6)
    si = read_pair_file(tmp_path / "bar_m.csv", 6, PairColumns(joint_unit="rad", length_unit="m"))
    np.testing.assert_allclose(ref.q[ref.pairs[:, 0]], qa, **EXACT)
    np.testing.assert_allclose(ref.q[ref.pairs[:, 1]], qb, **EXACT)
    np.testing.assert_allclose(si.q, ref.q, **EXACT)
    np.testing.assert_allclose(si.length, ref.length, **EXACT)
    np.testing.assert_allclose(ref.length, length, **EXACT)


def test_a_pair_file_by_pose_number_reads_its_poses_file_in_the_declared_unit(
    tmp_path: Path,
) -> None:
    qa, qb, length = _pairs(tmp_path)
    ref = read_pair_file(tmp_path / "bypose_mm.csv", 6,
                         PairColumns(poses=tmp_path / "poses_mm.csv", length="length"))  # fmt: skip
    si = read_pair_file(tmp_path / "bypose_m.csv", 6,
                        PairColumns(poses=tmp_path / "poses_m.csv", length="length",
                                    joint_unit="rad", length_unit="m"))  # fmt: skip
    for data in (ref, si):
        np.testing.assert_allclose(data.q[data.pairs[:, 0]], qa, **EXACT)
        np.testing.assert_allclose(data.q[data.pairs[:, 1]], qb, **EXACT)
        np.testing.assert_allclose(data.length, length, **EXACT)


# --- pose files -------------------------------------------------------------------------------


def _poses(tmp_path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(4)
    robot = _robot()
    q = _q(rng, robot, 10)
    p = Position(TRACKER).predict(tool_points(robot, q)).reshape(-1, 3)
    R = rpy_matrix(*TRACKER[3:]) @ forward(robot, q)[:, :3, :3]
    quat = Rotation.from_matrix(R).as_quat()  # x, y, z, w
    for ju, lu in UNITS:
        t = {**_joints(q, ju), **{f"{c}_mm": _length(p[:, k], lu) for k, c in enumerate("xyz")}}
        t |= {f"q{c}": quat[:, k] for k, c in enumerate("xyzw")}
        _write(tmp_path / f"pose_{lu}.csv", t)
    return q, p, R


def test_a_pose_file_in_m_and_rad_reads_as_in_mm_and_deg(tmp_path: Path) -> None:
    q, p, R = _poses(tmp_path)
    ref = read_pose_file(tmp_path / "pose_mm.csv", 6, PoseColumns("quat-xyzw", 0.02, 0.005))
    si_cols = PoseColumns("quat-xyzw", 0.02, 0.005, joint_unit="rad", length_unit="m")
    si = read_pose_file(tmp_path / "pose_m.csv", 6, si_cols)
    for data in (ref, si):
        np.testing.assert_allclose(data.q, q, **EXACT)
        np.testing.assert_allclose(data.positions, p, **EXACT)
        np.testing.assert_allclose(data.rotations, R, atol=1e-12)
    (tmp_path / "map.yaml").write_text("orientation: quat-xyzw\nunits: {joints: rad, length: m}\n"
                                       "sigma: {position: 0.02, orientation: 0.005}\n")  # fmt: skip
    mapped = read_pose_file(tmp_path / "pose_m.csv", 6, load_pose_map(tmp_path / "map.yaml"))
    np.testing.assert_allclose(mapped.q, q, **EXACT)
    np.testing.assert_allclose(mapped.positions, p, **EXACT)


# --- a campaign whose parts declare their units -----------------------------------------------


def _campaign_files(tmp_path: Path) -> None:
    """One set of values, written as four parts in mm/deg and in m/rad: draw-wires to two
    anchors, tracker positions recorded as nominal point and deviation (``subtract``), a 6D
    tracker-pose part and a ballbar by pose number."""
    rng = np.random.default_rng(7)
    nominal = _robot()
    true = nominal.with_errors({k: v for k, v in SEED_ERRORS.items() if k != "d[6]"})
    qw, qt, qp = _q(rng, nominal, 50), _q(rng, nominal, 30), _q(rng, nominal, 20)
    station = np.array(["A", "B"] * 25)
    pw = tool_points(true, qw)
    dist = np.array([np.linalg.norm(pw[i] - ANCHORS[s]) for i, s in enumerate(station)])
    dist += rng.normal(0, 0.01, dist.size)
    measured = Position(TRACKER).predict(tool_points(true, qt)).reshape(-1, 3)
    measured += rng.normal(0, 0.02, measured.shape)
    nominal_pts = Position(TRACKER).predict(tool_points(nominal, qt)).reshape(-1, 3)
    dev = nominal_pts - measured  # "nominal minus measured", as trackers' exports record it
    pp = Position(TRACKER).predict(tool_points(true, qp)).reshape(-1, 3)
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(rpy_matrix(*TRACKER[3:]) @ forward(true, qp)[:, :3, :3]).as_quat()
    qa, qb = qw[:20], qw[20:40]
    bar = np.linalg.norm(tool_points(true, qa) - tool_points(true, qb), axis=1)
    for ju, lu in UNITS:
        _write(tmp_path / f"wire_{lu}.csv", {**_joints(qw, ju), "distance": _length(dist, lu),
                                             "station": station})  # fmt: skip
        t = {**_joints(qt, ju)}
        t |= {f"{c}_t": _length(nominal_pts[:, k], lu) for k, c in enumerate("xyz")}
        t |= {f"{c}_dif": _length(dev[:, k], lu) for k, c in enumerate("xyz")}
        _write(tmp_path / f"tracker_{lu}.csv", t)
        t = {**_joints(qp, ju), **{f"{c}_mm": _length(pp[:, k], lu) for k, c in enumerate("xyz")}}
        _write(tmp_path / f"pose_{lu}.csv", t | {f"q{c}": quat[:, k] for k, c in enumerate("xyzw")})
        _write(tmp_path / f"poses_{lu}.csv", {"pose": np.arange(1, 41),
                                              **_joints(np.concatenate([qa, qb]), ju)})  # fmt: skip
        _write(tmp_path / f"bar_{lu}.csv", {"a_pose": np.arange(1, 21), "b_pose": np.arange(21, 41),
                                            "length_mm": _length(bar, lu)})  # fmt: skip
        units = f"units: {{joints: {ju}, length: {lu}}}"
        (tmp_path / f"campaign_{lu}.yaml").write_text(
            "parts:\n"
            f"  - {{name: wires, instrument: drawwire, file: wire_{lu}.csv, sigma: 0.01, {units},"
            ' validate_rows: "42-51"}\n'
            f"  - {{name: tracker, instrument: tracker-position, file: tracker_{lu}.csv,"
            f" sigma: 0.02, {units}, columns: {{position: [x_t, y_t, z_t],"
            ' subtract: [x_dif, y_dif, z_dif]}, identify_rows: "2-26"}\n'
            f"  - {{name: bar, instrument: ballbar, file: bar_{lu}.csv, poses: poses_{lu}.csv,"
            f' sigma: 0.01, {units}, validate_rows: "17-21"}}\n',
            encoding="utf-8",
        )
        # a tracker-pose part is its own tracker set-up: a campaign of its own, with the wires
        (tmp_path / f"pose_campaign_{lu}.yaml").write_text(
            "parts:\n"
            f"  - {{name: wires, instrument: drawwire, file: wire_{lu}.csv, sigma: 0.01, {units},"
            ' validate_rows: "42-51"}\n'
            f"  - {{name: probe, instrument: tracker-pose, file: pose_{lu}.csv, {units},"
            " orientation: quat-xyzw, sigma: {position: 0.02, orientation: 0.005},"
            ' validate_rows: "12-21"}\n',
            encoding="utf-8",
        )


def _same_result(ref: CampaignResult, si: CampaignResult) -> None:
    assert [p.name for p in si.parameters] == [p.name for p in ref.parameters]
    assert len(ref.parameters) >= 20 and ref.verdict.helps, ref.verdict.reason
    for a, b in zip(ref.parameters, si.parameters, strict=True):
        assert abs(a.error - b.error) <= 1e-6 * a.std, (a.name, a.error, b.error)
    assert [v.name for v in si.validations] == [v.name for v in ref.validations]
    for va, vb in zip(ref.validations, si.validations, strict=True):
        np.testing.assert_allclose(vb.validation.after, va.validation.after, atol=1e-7)
        np.testing.assert_allclose(vb.validation.before, va.validation.before, atol=1e-7)
        # the validation errors are at the noise, not at 1000x or a wrong joint unit's
        assert va.validation.stats_after.rms < 0.1
    assert si.counts == ref.counts


@pytest.mark.parametrize("solver", ["dense", "streamed"])
@pytest.mark.parametrize("name", ["campaign", "pose_campaign"])
def test_a_campaign_in_m_and_rad_calibrates_as_in_mm_and_deg(
    tmp_path: Path, name: str, solver: str
) -> None:
    _campaign_files(tmp_path)
    nominal = _robot()
    opts = CalibrationOptions(curve=False, solver=solver)
    ref = calibrate_campaign(nominal, load_campaign(tmp_path / f"{name}_mm.yaml"), opts)
    si = calibrate_campaign(nominal, load_campaign(tmp_path / f"{name}_m.yaml"), opts)
    _same_result(ref, si)
