"""6D pose files: every convention read back to the rotations written, and a PoseProblem from
them that the nominal robot explains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from robcal.errors import DataError, InputError
from robcal.io import load_robot
from robcal.io.pose_file import PoseColumns, load_pose_map, read_pose_file
from robcal.kinematics import forward
from robcal.orientation import from_matrix, parse_convention
from robcal.problems import PoseProblem


def _campaign(n: int = 12) -> tuple[object, np.ndarray, np.ndarray, np.ndarray]:
    robot = load_robot("ur5")
    rng = np.random.default_rng(0)
    q = rng.uniform(-2.0, 2.0, size=(n, robot.n_joints))
    T = forward(robot, q)
    return robot, q, T[:, :3, 3], T[:, :3, :3]


def _write(path: Path, q: np.ndarray, p: np.ndarray, R: np.ndarray, convention: str,
           names: tuple[str, ...] | None = None) -> Path:  # fmt: skip
    conv = parse_convention(convention)
    data = {f"j{k + 1}": np.degrees(q[:, k]) for k in range(q.shape[1])}
    data |= {"x_mm": p[:, 0], "y_mm": p[:, 1], "z_mm": p[:, 2]}
    for name, values in zip(names or conv.components, from_matrix(R, conv).T, strict=True):
        data[name] = values
    data["note"] = ["a"] * q.shape[0]
    pd.DataFrame(data).to_csv(path, index=False, float_format="%.17g")
    return path


@pytest.mark.parametrize(
    "convention", ["quat-wxyz", "quat-xyzw", "rotvec-rad", "rotvec-deg", "rpy-xyz-deg",
                   "euler-ZYX-rad", "euler-zyz-deg"],
)  # fmt: skip
def test_every_convention_reads_back_the_rotations_and_the_nominal_robot_explains_them(
    tmp_path: Path, convention: str
) -> None:
    robot, q, p, R = _campaign()
    path = _write(tmp_path / "poses.csv", q, p, R, convention)
    data = read_pose_file(path, 6, PoseColumns(convention, sigma_mm=0.02, sigma_deg=0.01))
    np.testing.assert_allclose(data.rotations, R, atol=1e-12)
    np.testing.assert_allclose(data.positions, p, atol=1e-9)
    np.testing.assert_allclose(data.q, q, atol=1e-12)
    assert data.sigma_rad == pytest.approx(np.radians(0.01))
    assert data.ignored == ("note",)
    assert data.rows.tolist() == list(range(2, 14))
    problem = PoseProblem(robot, np.zeros(9), data.q, data.positions, data.rotations,
                          data.sigma_mm, data.sigma_rad, ())  # fmt: skip
    assert np.max(np.abs(problem.residuals(np.zeros(0)))) < 1e-6


def test_a_column_map_names_columns_units_convention_and_sigmas(tmp_path: Path) -> None:
    _, q, p, R = _campaign()
    path = _write(tmp_path / "poses.csv", q, p, R, "euler-ZYX-deg", ("yaw", "pitch", "roll"))
    (tmp_path / "map.yaml").write_text(
        "columns: {orientation: [yaw, pitch, roll]}\norientation: euler-ZYX-deg\n"
        "sigma: {position: 0.05, orientation: 0.02}\nunits: {joints: deg, length: mm}\n"
    )
    cols = load_pose_map(tmp_path / "map.yaml")
    data = read_pose_file(path, 6, cols)
    np.testing.assert_allclose(data.rotations, R, atol=1e-12)
    assert (data.sigma_mm, data.columns.orientation) == (0.05, ("yaw", "pitch", "roll"))
    assert "intrinsic" in data.convention.describe()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("sigma: {position: 0.02, orientation: 0.01}\n", "field 'orientation' is missing"),
        ("orientation: quat-wxyz\nsigma: {position: 0.02}\n", "'sigma.orientation' must be"),
        (
            "orientation: quat-wxyz\nsigma: {position: 0.02, orientation: 0.01}\nunit: {}\n",
            "field 'unit' is unknown; did you mean 'units'",
        ),
        (
            "orientation: quat-abcd\nsigma: {position: 0.02, orientation: 0.01}\n",
            "unknown orientation convention 'quat-abcd'; expected quat-wxyz",
        ),
        (
            "orientation: rotvec-rad\ncolumns: {orientation: [a, b]}\n"
            "sigma: {position: 0.02, orientation: 0.01}\n",
            "needs 3 columns",
        ),
    ],
)
def test_a_bad_column_map_is_refused_in_one_line(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "map.yaml").write_text(text)
    with pytest.raises(DataError, match=message) as err:
        load_pose_map(tmp_path / "map.yaml")
    assert str(err.value).startswith(str(tmp_path / "map.yaml"))


def test_bad_cells_name_the_row_and_the_column(tmp_path: Path) -> None:
    _, q, p, R = _campaign()
    path = _write(tmp_path / "poses.csv", q, p, R, "quat-wxyz")
    frame = pd.read_csv(path)
    frame.loc[3, "qw"] = 2.0
    frame.to_csv(path, index=False)
    cols = PoseColumns("quat-wxyz", sigma_mm=0.02, sigma_deg=0.01)
    with pytest.raises(DataError, match=r"poses.csv row 5: the quaternion .* has norm"):
        read_pose_file(path, 6, cols)
    frame.drop(columns="qz").to_csv(path, index=False)
    with pytest.raises(DataError, match=r"missing column.*qz"):
        read_pose_file(path, 6, cols)
    with pytest.raises(InputError, match="orientation sigma must be a positive number of deg"):
        PoseColumns("quat-wxyz", sigma_mm=0.02, sigma_deg=0.0)
