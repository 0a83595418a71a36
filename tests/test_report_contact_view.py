"""The report's 3D view of a contact calibration: each identified plane a translucent patch over
the extent of its touches, each socket a marker with its label."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robcal.cli import app
from robcal.contact_simulation import (
    default_planes,
    default_sockets,
    simulate_planes,
    simulate_sockets,
)
from robcal.io import load_robot
from robcal.kinematics import tool_points
from robcal.report import plots

runner = CliRunner()


def _texts(fig: object) -> list[str]:
    ax = fig.axes[0]  # type: ignore[attr-defined]
    return [t.get_text().strip() for t in ax.texts]


def test_the_planes_are_patches_over_their_touches() -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    er20 = load_robot("er20_c10")
    planes, half = default_planes(er20)
    data = simulate_planes(er20, {}, 60, np.random.default_rng(0), planes, half)
    points = tool_points(er20, data.q)
    fig = plots.contact_figure(planes, points, data.label)
    patches = [c for c in fig.axes[0].collections if isinstance(c, Poly3DCollection)]
    assert len(patches) == 3
    assert _texts(fig) == ["plane table", "plane wall", "plane side"]
    for k in range(3):  # each patch lies on its plane and spans its touches
        corners = plots.plane_patch(planes, k, points[data.label == k])
        n = planes.unit_normals()[k]
        dist = (corners - np.asarray(planes.points[k])) @ n
        np.testing.assert_allclose(dist, 0.0, atol=1e-6)
        mine = points[data.label == k]
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        reach = planes.radius + 0.05  # the ball centre, +-0.02 mm of noise
        assert np.all(mine >= lo - reach) and np.all(mine <= hi + reach)


def test_the_sockets_are_marked_with_their_labels(tmp_path: Path) -> None:
    er20 = load_robot("er20_c10")
    sockets, _ = default_sockets(er20, 3)
    data = simulate_sockets(er20, {}, 30, np.random.default_rng(1), sockets)
    fig = plots.contact_figure(sockets, tool_points(er20, data.q), data.label)
    assert _texts(fig) == ["socket A", "socket B", "socket C"]
    assert fig.axes[0].get_title().startswith("Calibrated tool points and the identified sockets")
    from robcal.kinematics import forward

    axes = forward(er20, data.q)[:, :3, 2]
    planned = plots.contact_figure(sockets, tool_points(er20, data.q), data.label, "planned",
                                   axes)  # fmt: skip
    assert planned.axes[0].get_title().startswith("Planned tool points (nominal robot)")
    stems = planned.axes[0].lines  # one stem per pose, against its flange z axis
    assert len(stems) == 30 and not fig.axes[0].lines
    ends = np.array([np.asarray(line.get_data_3d())[:, 1] for line in stems])
    starts = np.array([np.asarray(line.get_data_3d())[:, 0] for line in stems])
    np.testing.assert_allclose(np.linalg.norm(ends - starts, axis=1), plots.STEM_MM)
    stars = [c for c in fig.axes[0].collections if (c.get_offsets().shape[0] == 1
             and c.get_label() == "_nolegend_") or c.get_label().startswith("_child")]  # fmt: skip
    assert len(stars) >= 3
    path = plots.contact_3d(sockets, tool_points(er20, data.q), data.label, tmp_path / "s.png")
    assert path.stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "args"), [
    ("plane", ["--instrument", "plane", "--planes", "3"]),
    ("fixed-point", ["--instrument", "fixed-point", "--points", "2"]),
])  # fmt: skip
def test_a_contact_calibration_writes_the_3d_view(tmp_path: Path, kind: str,
                                                  args: list[str]) -> None:  # fmt: skip
    res = runner.invoke(app, ["simulate", "--errors", "paper", "--poses", "80", "--out",
                              str(tmp_path / "sim"), *args])  # fmt: skip
    assert res.exit_code == 0, res.output
    told = ["--probe-radius", "3"] if kind == "plane" else ["--distances", "A-B:300"]
    res = runner.invoke(app, ["calibrate", "--robot", "er20_c10", "--instrument", kind, *told,
                              "--data", str(tmp_path / "sim" / "data.csv"), "--no-curve",
                              "--out", str(tmp_path / "cal")])  # fmt: skip
    assert res.exit_code == 0, res.output
    view = tmp_path / "cal" / "contact_3d_data.png"
    assert view.is_file() and view.stat().st_size > 10_000
    html = (tmp_path / "cal" / "report.html").read_text()
    assert ("identified planes" if kind == "plane" else "identified sockets") in html
