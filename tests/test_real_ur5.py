"""Distance-only calibration on real data nobody here wrote: the UR5 laser-tracker set.

The full set (../shared/datasets) is used when present, else the subset in tests/data/ur5
(every 4th grid pose, with its MIT licence). Either way 200 grid poses identify the robot and the
rest of the grid, and the 20 random poses, validate it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import ur5_distance_table
from robcal.calibration import CalibrationOptions, calibrate, start_model
from robcal.io import ColumnMap, load_robot, read_dataset
from robcal.kinematics import tool_points

HERE = Path(__file__).parent
FULL = HERE.parent.parent / "shared" / "datasets" / "ur5_wam_laser_tracker" / "UR5"
SUBSET = HERE / "data" / "ur5"


SOURCES = [
    ("subset", SUBSET / "grid_subset.csv", SUBSET / "random.csv"),
    ("full", FULL / "3D_UR5_uncalibrated_grid_cleaned.csv",
     FULL / "3D_UR5_uncalibrated_random_cleaned.csv"),
]  # fmt: skip


def test_the_subset_carries_its_licence() -> None:
    assert "MIT License" in (SUBSET / "LICENSE.txt").read_text()
    assert "Paul Jacobi" in (SUBSET / "LICENSE.txt").read_text()


@pytest.mark.slow
@pytest.mark.parametrize(("label", "grid", "random"), SOURCES, ids=["subset", "full"])
def test_ur5_distance_only_calibration(
    label: str, grid: Path, random: Path, tmp_path: Path
) -> None:
    if not grid.is_file():
        pytest.skip(f"{grid.parent} not found: the full UR5 set lives in ../shared/datasets")
    robot = load_robot("ur5").with_tool([0.0, 0.0, 31.0])
    grid_file, random_file = ur5_distance_table(str(grid), str(random), str(tmp_path))
    cmap = ColumnMap(tcp=("x_t", "y_t", "z_t"))
    data = read_dataset(grid_file, 6, cmap)
    holdout = 1.0 - 200 / data.n_poses
    res = calibrate(robot, data, CalibrationOptions(holdout=holdout, seed=0))
    assert res.calibration_rows.size == 200
    # The controller's nominal TCP agrees with robcal's UR5 model plus the 31 mm tool.
    assert res.tcp_flags == []
    before, after = res.validation.stats_before.rms, res.validation.stats_after.rms
    tool = res.validation.stats_tool.rms
    # Against the nominal robot with only the anchor fitted (robcal's figure before the
    # tool-fitted baseline existed) and against the nominal robot with the tool point fitted too.
    assert res.validation.reduction_nominal >= 0.80, (label, before, after)
    assert res.validation.reduction >= 0.70, (label, tool, after)
    # The 20 random poses, never seen: the same reduction.
    rnd = read_dataset(random_file, 6, cmap)
    pred_after = res.model.predict(tool_points(res.calibrated, rnd.q))
    # "Before": the nominal robot with the anchor fitted to the same 200 poses.
    fit_data = data.select(np.isin(data.rows, res.calibration_rows))
    pred_before = start_model(robot, fit_data, False).predict(tool_points(robot, rnd.q))

    def rms(e: np.ndarray) -> float:
        return float(np.sqrt(np.mean(e**2)))

    r_before, r_after = rms(pred_before - rnd.distance), rms(pred_after - rnd.distance)
    assert 1 - r_after / r_before >= 0.80, (label, r_before, r_after)
    print(f"{label}: held-out grid {before:.4f} (tool fitted {tool:.4f}) -> {after:.4f} mm RMS "
          f"({100 * res.validation.reduction:.1f}%), random {r_before:.4f} -> {r_after:.4f} mm "
          f"({100 * (1 - r_after / r_before):.1f}%)")  # fmt: skip
