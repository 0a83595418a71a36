"""Measurement files: formats, columns, units, and every bad-input case with its message."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.errors import DataError
from robcal.io import ColumnMap, read_dataset, write_dataset
from robcal.robot import Robot
from robcal.simulation import random_errors, simulate_stations

runner = CliRunner()


def _campaign(er20: Robot, n: int = 60, stations: int = 1, seed: int = 0):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    return simulate_stations(er20, random_errors(er20, rng), n, rng, n_stations=stations)


def _write(tmp_path: Path, er20: Robot, name: str = "data.csv", **kw) -> Path:  # type: ignore[no-untyped-def]
    sim = _campaign(er20, **kw)
    labels = [sim.labels[k] for k in sim.station] if len(sim.labels) > 1 else None
    return write_dataset(tmp_path / name, sim.q, sim.measured, labels)


@pytest.mark.parametrize("suffix", [".csv", ".xlsx", ".parquet"])
def test_formats_round_trip(suffix: str, tmp_path: Path, er20: Robot) -> None:
    sim = _campaign(er20, stations=2)
    path = write_dataset(tmp_path / f"d{suffix}", sim.q, sim.measured,
                         [sim.labels[k] for k in sim.station])  # fmt: skip
    data = read_dataset(path, 6)
    np.testing.assert_allclose(data.q, sim.q, atol=1e-9)
    np.testing.assert_allclose(data.distance, sim.measured, atol=1e-6)
    assert data.station_labels == ("A", "B")
    np.testing.assert_array_equal(data.station, sim.station)
    assert data.rows[0] == 2  # the header is row 1


def test_named_columns_and_units(tmp_path: Path, er20: Robot) -> None:
    sim = _campaign(er20)
    lines = ["A1,A2,A3,A4,A5,A6,wire_m,operator"]
    for qi, d in zip(sim.q, sim.measured, strict=True):
        lines.append(",".join(f"{v:.12g}" for v in qi) + f",{d / 1000:.12g},me")
    path = tmp_path / "named.csv"
    path.write_text("\n".join(lines))
    cmap = ColumnMap(joints=("A1", "A2", "A3", "A4", "A5", "A6"), distance="wire_m",
                     joint_unit="rad", length_unit="m")  # fmt: skip
    data = read_dataset(path, 6, cmap)
    np.testing.assert_allclose(data.q, sim.q, atol=1e-9)
    np.testing.assert_allclose(data.distance, sim.measured, atol=1e-6)
    assert data.ignored == ("operator",)


def _edit(path: Path, row: int, col: int, value: str) -> None:
    lines = path.read_text().splitlines()
    cells = lines[row - 1].split(",")
    cells[col] = value
    lines[row - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


_RUNS = itertools.count()


def _cli(path: Path, *extra: str) -> tuple[int, str]:
    """``robcal calibrate`` on ``path``, each run into a fresh output folder."""
    out = path.parent / f"out{next(_RUNS)}"
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--data", str(path),
                              "--out", str(out), *extra])  # fmt: skip
    return res.exit_code, res.output


@pytest.mark.parametrize(
    ("row", "col", "value", "message"),
    [
        (5, 2, "", "data.csv row 5, column 'j3': missing value; expected a number in deg"),
        (5, 2, "nan", "data.csv row 5, column 'j3': missing value"),
        (7, 6, "12,5", None),  # a decimal comma shifts the columns: caught below as non-numeric
        (7, 6, "abc", "data.csv row 7, column 'distance': 'abc' is not a number"),
        (9, 1, "75", "data.csv row 9, column 'j2': 75 deg is outside joint 2's limits [-50, 50]"),
        (11, 6, "-3", "data.csv row 11, column 'distance': distance -3 mm; a distance must be "
                      "greater than 0"),
    ],
)  # fmt: skip
def test_bad_values_name_file_row_and_column(
    row: int, col: int, value: str, message: str | None, tmp_path: Path, er20: Robot
) -> None:
    path = _write(tmp_path, er20)
    _edit(path, row, col, value)
    code, output = _cli(path)
    assert code == 2, output
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robcal: error:")
    if message is not None:
        assert message in output.replace("\n", "")


def test_wrong_number_of_joint_columns(tmp_path: Path, er20: Robot) -> None:
    sim = _campaign(er20)
    path = write_dataset(tmp_path / "five.csv", sim.q[:, :5], sim.measured)
    code, output = _cli(path)
    assert code == 2
    assert "found 5 joint columns (j1, j2, j3, j4, j5) but the robot has 6 joints" in output


def test_duplicate_rows(tmp_path: Path, er20: Robot) -> None:
    path = _write(tmp_path, er20)
    lines = path.read_text().splitlines()
    lines.insert(20, lines[3])  # row 4 again, as row 21
    path.write_text("\n".join(lines) + "\n")
    code, output = _cli(path, "--min-move", "0")
    assert code == 2 and "row 21: duplicates row 4" in output


def test_too_few_poses_says_how_many(tmp_path: Path, er20: Robot) -> None:
    sim = _campaign(er20, n=22)
    path = write_dataset(tmp_path / "few.csv", sim.q, sim.measured)
    code, output = _cli(path)
    assert code == 2
    text = output.replace("\n", "")
    assert "18 distances for 19 identifiable parameters; at least 20 are needed" in text


@pytest.mark.slow
def test_poses_too_close(tmp_path: Path, er20: Robot) -> None:
    path = _write(tmp_path, er20)
    lines = path.read_text().splitlines()
    cells = lines[9].split(",")  # row 10
    cells[5] = f"{float(cells[5]) + 0.5:.10g}"  # a tiny wrist move of row 10 as a new row 11
    lines.insert(10, ",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    code, output = _cli(path)  # counted and kept by default
    assert code == 0 and "1 pose(s) lie closer than 10 mm" in output, output
    code, output = _cli(path, "--min-move", "10")  # an explicit limit leaves it out, by row
    assert code == 0 and "left out (--min-move): rows 11" in output, output
    code, output = _cli(path, "--min-move", "0")  # 0: no word
    assert code == 0 and "closer than" not in output


def test_unknown_format_and_missing_file(tmp_path: Path) -> None:
    (tmp_path / "d.json").write_text("{}")
    code, output = _cli(tmp_path / "d.json")
    assert code == 2 and "unknown file type '.json'" in output
    code, output = _cli(tmp_path / "nope.csv")
    assert code == 2 and "no such file" in output


def test_missing_column_lists_what_the_file_has(tmp_path: Path, er20: Robot) -> None:
    path = _write(tmp_path, er20)
    code, output = _cli(path, "--distance", "wire")
    assert code == 2 and "missing column(s) wire" in output and "distance" in output


def test_read_errors_are_data_errors(tmp_path: Path, er20: Robot) -> None:
    path = _write(tmp_path, er20)
    with pytest.raises(DataError, match="joint unit 'grad' is unknown"):
        read_dataset(path, 6, ColumnMap(joint_unit="grad"))


@pytest.mark.slow
def test_column_map_file(tmp_path: Path, er20: Robot) -> None:
    from robcal.io import load_column_map

    sim = _campaign(er20)
    lines = ["A1,A2,A3,A4,A5,A6,wire"]
    for qi, d in zip(sim.q, sim.measured, strict=True):
        lines.append(",".join(f"{v:.12g}" for v in np.degrees(qi)) + f",{d:.10g}")
    data = tmp_path / "kuka.csv"
    data.write_text("\n".join(lines))
    cfg = tmp_path / "columns.yaml"
    cfg.write_text("columns: {joints: [A1, A2, A3, A4, A5, A6], distance: wire}\n"
                   "units: {joints: deg, length: mm}\n")  # fmt: skip
    assert load_column_map(cfg).distance == "wire"
    code, output = _cli(data, "--config", str(cfg))
    assert code == 0, output
    cfg.write_text("columns: {tcp: [X, Y]}\n")
    code, output = _cli(data, "--config", str(cfg))
    assert code == 2 and "must list three column names" in output
