"""The calibration report's 3D view of the tool points, the scatter cap, and the report as a real
headless browser renders it (Debian's chromium; the test skips, saying why, without one)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from robcal.calibration import CalibrationOptions, CalibrationResult, calibrate
from robcal.io import load_robot, read_dataset, write_dataset
from robcal.report import plots
from robcal.report.calibration_report import instrument_positions, write_outputs
from robcal.simulation import SEED_ERRORS, NoiseModel, simulate_stations

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[CalibrationResult, Path]:
    tmp = tmp_path_factory.mktemp("report")
    er20 = load_robot("er20_c10")
    rng = np.random.default_rng(3)
    sim = simulate_stations(er20, SEED_ERRORS, 120, rng, n_stations=2,
                            noise=NoiseModel("uniform", 0.02))  # fmt: skip
    labels = [sim.labels[k] for k in sim.station]
    path = write_dataset(tmp / "data.csv", sim.q, sim.measured, station_labels=labels)
    res = calibrate(er20, read_dataset(path, 6), CalibrationOptions(seed=0, curve=False))
    files = write_outputs(res, tmp / "out")
    return res, files["report"]


def test_subsample_is_even_and_capped() -> None:
    idx = plots.subsample(1_000_000)
    assert idx.size == plots.MAX_POINTS and idx[0] == 0 and idx[-1] == 999_999
    assert np.ptp(np.diff(idx)) <= 1  # evenly spaced
    assert plots.subsample(50).tolist() == list(range(50))
    assert plots.sample_note(50) == ""
    assert plots.sample_note(1_000_000) == " (20,000 of 1,000,000 poses shown, evenly spaced)"


@pytest.mark.slow
def test_a_million_points_plot_as_a_subsample(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 1_000_000
    points = rng.normal(0, 500, (n, 3))
    out = plots.tool_points_3d(points, rng.normal(0, 1, n), rng.normal(0, 0.1, n),
                               np.array([[1000.0, 0, 0]]), "draw-wire anchor",
                               tmp_path / "view.png")  # fmt: skip
    assert out.stat().st_size < 1_000_000
    rows = np.arange(2, n + 2)
    plots.error_per_pose(rows, rng.normal(0, 1, n), rng.normal(0, 0.1, n), tmp_path / "e.png")


@pytest.mark.slow
def test_the_report_has_the_3d_view_with_the_anchors(
    report: tuple[CalibrationResult, Path],
) -> None:
    res, path = report
    text = path.read_text(encoding="utf-8")
    assert '<figure id="tool_points_3d">' in text
    n = res.validation.rows.size
    assert f"Tool points of the {n} validation poses in 3D" in text
    anchors, name = instrument_positions(res)
    assert name == "draw-wire anchors" and anchors.shape == (2, 3)
    assert path.stat().st_size < 3_000_000  # self-contained and small
    assert "http://" not in text and "https://" not in text  # nothing fetched


#: Run after the page's load event: marks every image with its decoded width and the page as
#: checked, for ``--dump-dom`` to show.
_PROBE = """<script>
window.addEventListener("load", () => {
  for (const img of document.images) img.setAttribute("data-natural-width", img.naturalWidth);
  document.body.setAttribute("data-probed", String(document.images.length));
});
</script></body>"""


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (Debian: apt-get "
                    "install chromium; .ci/run installs it where apt is available)")  # fmt: skip
def test_the_report_renders_in_headless_chromium(
    report: tuple[CalibrationResult, Path], tmp_path: Path
) -> None:
    """Chromium loads the report from disk with the network off; every figure decodes (its
    natural width is the PNG's), the 3D view among them, and the page is not blank."""
    _, path = report
    page = tmp_path / "report.html"
    page.write_text(path.read_text(encoding="utf-8").replace("</body>", _PROBE), encoding="utf-8")
    assert CHROMIUM is not None
    base = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}",
            "--virtual-time-budget=10000", "--window-size=1200,900"]  # fmt: skip
    dom = subprocess.run([*base, "--dump-dom", page.as_uri()], capture_output=True, text=True,
                         timeout=180)  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    probed = re.search(r'data-probed="(\d+)"', dom.stdout)
    assert probed is not None, dom.stdout[:2000]
    widths = [int(w) for w in re.findall(r'data-natural-width="(\d+)"', dom.stdout)]
    assert len(widths) == int(probed.group(1)) == 6  # the report's six figures
    assert all(w > 0 for w in widths), widths
    view = re.search(r'<figure id="tool_points_3d"><img [^>]*data-natural-width="(\d+)"',
                     dom.stdout)  # fmt: skip
    assert view is not None and int(view.group(1)) == 1100  # 11 in at 100 dpi
    shot = tmp_path / "shot.png"
    res = subprocess.run([*base, f"--screenshot={shot}", page.as_uri()], capture_output=True,
                         text=True, timeout=180)  # fmt: skip
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] == 900 and pixels.shape[1] == 1200
    assert float(pixels[..., :3].std()) > 0.05  # text and tables, not a blank page
