"""The calibration report's 3D view of the tool points, the scatter cap, and the report as a real
headless browser renders it (Debian's chromium; the test skips, saying why, without one)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import plotly.offline
import pytest

from robcal.calibration import CalibrationOptions, CalibrationResult, calibrate
from robcal.contact_simulation import (
    default_planes,
    default_sockets,
    simulate_planes,
    simulate_sockets,
)
from robcal.io import load_robot, read_dataset, write_dataset
from robcal.kinematics import forward, tool_points
from robcal.report import interactive, plots
from robcal.report.calibration_report import (
    instrument_positions,
    interactive_figures,
    validation_index,
    validation_points,
    write_outputs,
)
from robcal.simulation import SEED_ERRORS, NoiseModel, simulate_stations
from robcal.units import display_factor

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
    js = plotly.offline.get_plotlyjs()
    assert text.count(js) == 1  # plotly.js inline, once
    assert len(text.encode()) - len(js.encode()) < 3_000_000  # the rest stays small
    # nothing fetched: no script, style sheet or image from elsewhere (plotly.js itself holds
    # URLs in strings, so the test looks at the tags, outside the inline script)
    page = text.replace(js, "")
    assert re.search(r"<script[^>]*\bsrc\s*=", page, re.I) is None
    assert (
        re.search(r"<(link|img|iframe)[^>]*(href|src)\s*=\s*[\"']?(https?:)?//", page, re.I) is None
    )
    assert "http://" not in page and "https://" not in page
    for stem in ("tool_points_3d", "residual_structure"):  # each interactive, its PNG kept
        block = re.search(rf'<figure id="{stem}">(.*?)</figure>', page, re.S)
        assert block is not None
        assert f'<div id="{stem}_view" class="plotly-graph-div"' in block.group(1)
        assert re.search(r"<details>.*<img [^>]*src=\"data:image/png;base64,", block.group(1),
                         re.S)  # fmt: skip
    assert page.count("Plotly.newPlot(") == 2


@pytest.mark.slow
def test_the_3d_view_shows_each_validation_pose_coloured_by_its_error(
    report: tuple[CalibrationResult, Path],
) -> None:
    """The figure the report draws: one point per validation pose, its colour |error| before
    (first trace) and after (second), its hover naming the pose's file row and joints."""
    res, _ = report
    v = res.validation
    figures = interactive_figures(res)
    view = figures["tool_points_3d"]
    before, after, stations, origin = view.data
    assert before.type == after.type == "scatter3d"
    assert len(before.x) == len(after.x) == v.rows.size > 0
    np.testing.assert_array_equal(before.marker.color, np.abs(v.before))
    np.testing.assert_array_equal(after.marker.color, np.abs(v.after))
    assert not np.allclose(before.marker.color, after.marker.color)  # the fit changed them
    assert before.marker.coloraxis == after.marker.coloraxis == "coloraxis"
    assert view.layout.coloraxis.cmin == 0.0
    assert view.layout.coloraxis.cmax == plots.colour_top([np.abs(v.before), np.abs(v.after)])
    assert view.layout.coloraxis.colorbar.title.text.startswith("|error| (mm)")
    assert "99th percentile" in view.layout.coloraxis.colorbar.title.text
    np.testing.assert_array_equal(np.asarray(before.x), validation_points(res)[:, 0]
                                  .astype(np.float32))  # fmt: skip
    custom = np.asarray(before.customdata)
    np.testing.assert_array_equal(custom[:, 0], v.rows)  # the pose's row in the data file
    q = np.degrees(res.dataset.q[validation_index(res)])
    np.testing.assert_allclose(custom[:, 1:7], q, atol=1e-4)  # deg, float32
    np.testing.assert_allclose(custom[:, 7], v.before, rtol=1e-6)
    assert "pose: row %{customdata[0]:.0f} of the data file" in before.hovertemplate
    assert "joints (deg): %{customdata[1]:.2f}," in before.hovertemplate
    assert "distance error after: %{customdata[8]:+.4f} mm" in before.hovertemplate
    anchors, _ = instrument_positions(res)
    np.testing.assert_array_equal(np.column_stack([stations.x, stations.y, stations.z]), anchors)
    assert stations.name == "draw-wire anchors" and origin.name == "robot base origin"
    assert (before.visible, after.visible) == (True, False)
    buttons = view.layout.updatemenus[0].buttons
    assert [b.args[0]["visible"] for b in buttons] == [[True, False, True, True],
                                                       [False, True, True, True]]  # fmt: skip
    structure = figures["residual_structure"]
    assert len(structure.data) == 2 * len(res.trust.structure)
    for k, s in enumerate(res.trust.structure):  # the residuals and their trend, per variable
        points, trend = structure.data[2 * k], structure.data[2 * k + 1]
        np.testing.assert_array_equal(points.y, s.r.astype(np.float32))
        np.testing.assert_array_equal(trend.y, s.trend)
        np.testing.assert_array_equal(points.x, (s.x * display_factor(s.unit)).astype(np.float32))


def test_the_interactive_3d_view_is_capped_as_the_png() -> None:
    rng = np.random.default_rng(1)
    n = 30_000
    before, after = rng.normal(0, 1, n), rng.normal(0, 0.1, n)
    fig = interactive.tool_points_figure(rng.normal(0, 500, (n, 3)), np.arange(2, n + 2),
                                         rng.normal(0, 90, (n, 6)), before, after,
                                         np.array([[1000.0, 0, 0]]), "laser tracker")  # fmt: skip
    keep = plots.subsample(n)
    assert len(fig.data[0].x) == keep.size == plots.MAX_POINTS
    np.testing.assert_array_equal(fig.data[0].marker.color, np.abs(before[keep]))
    np.testing.assert_array_equal(np.asarray(fig.data[1].customdata)[:, 0], keep + 2)
    assert "(20,000 of 30,000 poses shown, evenly spaced)" in fig.layout.title.text


def test_the_interactive_contact_view_has_the_planes_and_the_sockets() -> None:
    er20 = load_robot("er20_c10")
    planes, half = default_planes(er20)
    data = simulate_planes(er20, {}, 45, np.random.default_rng(0), planes, half)
    points = tool_points(er20, data.q)
    fig = interactive.contact_figure(planes, points, data.label)
    meshes = [t for t in fig.data if t.type == "mesh3d"]
    assert [m.name for m in meshes] == [f"plane {n}" for n in planes.labels]
    for k, m in enumerate(meshes):  # each surface is the PNG's patch over its touches
        corners = plots.plane_patch(planes, k, points[data.label == k])
        np.testing.assert_allclose(np.column_stack([m.x, m.y, m.z]), corners)
    shown = sum(len(t.x) for t in fig.data if t.type == "scatter3d" and t.mode == "markers")
    assert shown == data.q.shape[0] + 1  # every touch and the base origin
    sockets, _ = default_sockets(er20, 3)
    data = simulate_sockets(er20, {}, 30, np.random.default_rng(1), sockets)
    axes = forward(er20, data.q)[:, :3, 2]
    fig = interactive.contact_figure(sockets, tool_points(er20, data.q), data.label,
                                     axes=axes, rows=np.arange(2, 32))  # fmt: skip
    marks = [t for t in fig.data if t.name.startswith("socket ")]
    assert [t.text[0] for t in marks] == ["socket A", "socket B", "socket C"]
    np.testing.assert_allclose(np.array([[t.x[0], t.y[0], t.z[0]] for t in marks]),
                               sockets.positions()[0])  # fmt: skip
    stems = [t for t in fig.data if t.mode == "lines"]
    ends = np.concatenate([np.column_stack([t.x, t.y, t.z]).reshape(-1, 3, 3)[:, :2]
                           for t in stems])  # fmt: skip
    assert ends.shape[0] == 30
    np.testing.assert_allclose(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1), plots.STEM_MM)


#: Run after the page's load event: marks every image with its decoded width and the page as
#: checked, for ``--dump-dom`` to show.
_PROBE = """<script>
window.addEventListener("load", () => {
  for (const img of document.images) img.setAttribute("data-natural-width", img.naturalWidth);
  document.body.setAttribute("data-probed", String(document.images.length));
});
</script></body>"""

#: First in ``<head>``: every script error of the page (a missing ``Plotly`` among them).
_ERRORS = """<head><script>window.robcalErrors = [];
addEventListener("error", e => window.robcalErrors.push(String(e.message)));</script>"""

#: Run 3 s (virtual) after the load event: what plotly drew in each figure div, the resources
#: the page fetched, the 3D view's colours and rows as the browser holds them, and the 3D
#: scene's own pixels (read back from its WebGL context) that are coloured like the viridis
#: scale, with the "before" trace shown, the "after" trace shown, and neither: points that were
#: drawn, not a blank or a failed canvas. Written as JSON into ``data-views``.
_VIEWS = """<script>
function robcalPixels(scene) {
  scene.glplot.redraw();
  const gl = scene.glplot.gl, w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let coloured = 0;  // saturated and not the anchors' red
  for (let i = 0; i < px.length; i += 4) {
    const r = px[i], g = px[i + 1], b = px[i + 2];
    if (Math.max(r, g, b) - Math.min(r, g, b) > 80 && !(r > 1.5 * g && r > 1.5 * b)) coloured++;
  }
  return coloured;
}
window.addEventListener("load", () => setTimeout(() => {
  const out = {errors: window.robcalErrors || ["no error catcher"],
               plotly: typeof Plotly === "undefined" ? null : Plotly.version,
               fetched: performance.getEntriesByType("resource").map(r => r.name), views: {}};
  for (const gd of document.querySelectorAll(".plotly-graph-div")) {
    const v = {traces: (gd._fullData || []).length, types: (gd._fullData || []).map(t => t.type),
               svg: gd.querySelectorAll(".main-svg").length,
               canvas: gd.querySelectorAll(".gl-container canvas").length,
               nowebgl: gd.innerText.includes("WebGL is not supported")};
    try {
      const scene = gd._fullLayout && gd._fullLayout.scene && gd._fullLayout.scene._scene;
      if (scene) {
        v.glplot = !!scene.glplot;
        v.rows = Array.from(gd._fullData[0].customdata, c => c[0]);
        v.before = Array.from(gd._fullData[0].marker.color);
        v.pixels_before = robcalPixels(scene);
        Plotly.restyle(gd, {visible: [false, true]}, [0, 1]);
        v.after = Array.from(gd._fullData[1].marker.color);
        v.pixels_after = robcalPixels(scene);
        Plotly.restyle(gd, {visible: false}, [0, 1]);
        v.pixels_none = robcalPixels(scene);
      }
    } catch (err) { v.error = String(err); }
    out.views[gd.id] = v;
  }
  document.body.setAttribute("data-views", JSON.stringify(out));
}, 3000));
</script></body>"""


def _chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """Headless chromium offline (every host unresolvable, a dead proxy), WebGL in software
    (SwiftShader: plotly's 3D scatter needs WebGL), the page's virtual clock run 15 s."""
    assert CHROMIUM is not None
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-quic", "--proxy-server=127.0.0.1:9",
           "--host-resolver-rules=MAP * ~NOTFOUND", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}",
           "--virtual-time-budget=15000", "--window-size=1200,900", *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=240)


_NO_CHROMIUM = ("no chromium on this machine (Debian: apt-get install chromium; .ci/run installs "
                "it where apt is available)")  # fmt: skip


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason=_NO_CHROMIUM)
def test_the_report_renders_in_headless_chromium(
    report: tuple[CalibrationResult, Path], tmp_path: Path
) -> None:
    """Chromium loads the report from disk with the network off; every figure's PNG decodes
    (its natural width is the PNG's), the 3D view's among them, and the page is not blank."""
    _, path = report
    page = tmp_path / "report.html"
    page.write_text(path.read_text(encoding="utf-8").replace("</body>", _PROBE), encoding="utf-8")
    dom = _chromium(tmp_path, "--dump-dom", page.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    probed = re.search(r'data-probed="(\d+)"', dom.stdout)
    assert probed is not None, dom.stderr[-2000:]
    widths = [int(w) for w in re.findall(r'data-natural-width="(\d+)"', dom.stdout)]
    assert len(widths) == int(probed.group(1)) == 6  # the report's six figures
    assert all(w > 0 for w in widths), widths
    view = re.search(r'<figure id="tool_points_3d">.*?<img [^>]*data-natural-width="(\d+)"',
                     dom.stdout, re.S)  # fmt: skip
    assert view is not None and int(view.group(1)) == 1100  # 11 in at 100 dpi
    shot = tmp_path / "shot.png"
    res = _chromium(tmp_path, f"--screenshot={shot}", page.as_uri())
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] == 900 and pixels.shape[1] == 1200
    assert float(pixels[..., :3].std()) > 0.05  # text and tables, not a blank page


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason=_NO_CHROMIUM)
def test_the_interactive_views_render_offline_in_headless_chromium(
    report: tuple[CalibrationResult, Path], tmp_path: Path
) -> None:
    """With the network off, plotly (inline) draws both interactive figures without a script
    error or a fetch; the 3D view's WebGL scene holds coloured points for "before" and for
    "after" and none with both hidden; the browser's colours are |error| of each validation
    pose and its rows the poses' file rows."""
    res, path = report
    page = tmp_path / "report.html"
    page.write_text(path.read_text(encoding="utf-8"), encoding="utf-8")
    probe = _views(tmp_path, page)
    assert probe["errors"] == [] and probe["plotly"], probe
    assert not [u for u in probe["fetched"] if not u.startswith(("data:", "file:"))], probe
    views = probe["views"]
    assert set(views) == {"tool_points_3d_view", "residual_structure_view"}, views
    structure = views["residual_structure_view"]
    assert structure["traces"] == 2 * len(res.trust.structure) and structure["svg"] > 0
    view = views["tool_points_3d_view"]
    assert "error" not in view, view["error"]
    assert view["traces"] == 4 and view["svg"] > 0 and view["canvas"] == 1
    assert view["glplot"] and not view["nowebgl"]
    v = res.validation
    assert view["rows"] == v.rows.tolist()
    assert view["before"] == np.abs(v.before).tolist()
    assert view["after"] == np.abs(v.after).tolist()
    n = v.rows.size
    assert view["pixels_before"] > 5 * n and view["pixels_after"] > 5 * n, view
    assert view["pixels_none"] == 0, view


def _views(tmp_path: Path, page: Path) -> dict[str, Any]:
    """The ``_VIEWS`` probe of ``page`` (with ``_ERRORS`` in its head) in offline chromium."""
    text = page.read_text(encoding="utf-8")
    page.write_text(text.replace("<head>", _ERRORS, 1).replace("</body>", _VIEWS),
                    encoding="utf-8")  # fmt: skip
    dom = _chromium(tmp_path, "--dump-dom", page.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    found = re.search(r'data-views="([^"]*)"', dom.stdout)
    assert found is not None, dom.stderr[-2000:]
    probe: dict[str, Any] = json.loads(html.unescape(found.group(1)))
    probe["dom"] = dom.stdout
    return probe


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason=_NO_CHROMIUM)
def test_a_fleet_report_draws_from_the_fleets_plotly_js_or_shows_its_pngs(
    report: tuple[CalibrationResult, Path], tmp_path: Path
) -> None:
    """A batch campaign's report loads ``../plotly.min.js`` (one copy for the fleet): beside
    it the 3D view draws; copied out alone its PNGs are shown open instead."""
    res, _ = report
    fleet = tmp_path / "fleet"
    fleet.mkdir()
    files = write_outputs(res, fleet / "week00", plotly_src=f"../{interactive.SHARED_JS}")
    interactive.write_plotly_js(fleet)
    text = files["report"].read_text(encoding="utf-8")
    assert '<script src="../plotly.min.js"></script>' in text
    assert plotly.offline.get_plotlyjs()[:2000] not in text and len(text) < 3_000_000
    probe = _views(tmp_path, files["report"])
    assert probe["errors"] == [] and probe["plotly"], probe["errors"]
    assert not [u for u in probe["fetched"] if not u.startswith("file:")], probe["fetched"]
    view = probe["views"]["tool_points_3d_view"]
    assert view["glplot"] and view["pixels_before"] > 0 and view["pixels_none"] == 0, view
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "report.html").write_text(text, encoding="utf-8")
    probe = _views(tmp_path, alone / "report.html")
    assert probe["plotly"] is None
    dom = re.sub(r"<script.*?</script>", "", str(probe["dom"]), flags=re.S)
    assert dom.count("<details open") == 2  # the two interactive figures' PNGs, shown
    assert dom.count('<div class="interactive" hidden') == 2


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason=_NO_CHROMIUM)
def test_a_plane_calibrations_3d_view_renders_offline_with_its_planes(tmp_path: Path) -> None:
    """A contact calibration (the campaign report): its 3D view draws in offline chromium, a
    surface per identified plane, and its residual structure beside it."""
    from typer.testing import CliRunner

    from robcal.cli import app

    runner = CliRunner()
    sim = ["simulate", "--errors", "paper", "--poses", "60", "--instrument", "plane"]
    res = runner.invoke(app, [*sim, "--planes", "3", "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--instrument", "plane",
                              "--probe-radius", "3", "--data", str(tmp_path / "sim" / "data.csv"),
                              "--no-curve", "--out", str(tmp_path / "cal")])  # fmt: skip
    assert res.exit_code == 0, res.output
    page = tmp_path / "cal" / "report.html"
    text = page.read_text(encoding="utf-8")
    js = plotly.offline.get_plotlyjs()
    assert text.count(js) == 1
    assert re.search(r"<script[^>]*\bsrc\s*=", text.replace(js, ""), re.I) is None
    for stem in ("contact_3d_data", "residual_structure_data"):
        block = re.search(rf'<figure id="{stem}">(.*?)</figure>', text, re.S)
        assert block is not None and f'<div id="{stem}_view"' in block.group(1)
        assert "<details><summary>Static image" in block.group(1)
    probe = _views(tmp_path, page)
    assert probe["errors"] == [] and probe["plotly"], probe["errors"]
    view = probe["views"]["contact_3d_data_view"]
    assert view["types"].count("mesh3d") == 3, view["types"]  # the three planes
    assert view["glplot"] and not view["nowebgl"] and view["pixels_before"] > 0, view
    assert probe["views"]["residual_structure_data_view"]["svg"] > 0
