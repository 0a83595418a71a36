"""The instrument registry: one record per instrument, one name, one default sigma everywhere."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robcal import instruments
from robcal.calibration import INSTRUMENT_SIGMA
from robcal.campaign import INSTRUMENTS as CAMPAIGN_INSTRUMENTS
from robcal.campaign import load_campaign
from robcal.errors import InputError
from robcal.io.pair_file import PAIR_SIGMA
from robcal.measurements import FixedPoints, Planes, PointDistance, Position
from robcal.measurements.pair_distance import PairDistance
from robcal.planning.plan import INSTRUMENTS as PLAN_INSTRUMENTS
from robcal.planning.plan import make_setup
from robcal.robot import Robot

SHIPPED = ("drawwire", "tracker-position", "tracker-pose", "ballbar", "plane", "fixed-point")


def test_the_six_instruments_are_registered_once_each() -> None:
    assert instruments.names() == SHIPPED
    rows = instruments.rows()
    assert [r["name"] for r in rows] == list(SHIPPED)
    for r in rows:
        assert r["measures"] and r["columns"] and float(r["sigma_mm"]) > 0


@pytest.mark.parametrize(("alias", "name"), [("tracker", "tracker-position"),
                                             ("6D", "tracker-pose"), ("pose", "tracker-pose"),
                                             ("ballbar", "ballbar"), ("touch-probe", "plane"),
                                             ("Socket", "fixed-point"),
                                             ("ball-in-socket", "fixed-point")])  # fmt: skip
def test_aliases_read_as_the_one_name(alias: str, name: str) -> None:
    assert instruments.get(alias).name == name


def test_an_unknown_name_gets_a_suggestion() -> None:
    with pytest.raises(InputError, match=r"unknown 'balbar'; did you mean 'ballbar'\?"):
        instruments.get("balbar")


def test_every_path_uses_the_registry_sigma(tmp_path: Path, er20: Robot) -> None:
    sigma = {n: instruments.default_sigma(n) for n in SHIPPED}
    assert INSTRUMENT_SIGMA == {"distance": sigma["drawwire"],
                                "position": sigma["tracker-position"]}  # fmt: skip
    assert PointDistance((1.0, 2.0, 3.0)).sigma == sigma["drawwire"]
    assert Position().sigma == sigma["tracker-position"]
    assert PairDistance().sigma == PAIR_SIGMA == sigma["ballbar"]
    assert Planes(("t",), ((0.0, 0.0, 0.0),), ((0.0, 0.0, 1.0),)).sigma == sigma["plane"]
    assert FixedPoints(("A",), ((0.0, 0.0, 0.0),)).sigma == sigma["fixed-point"]
    for name in PLAN_INSTRUMENTS:
        assert make_setup(er20, name).sigma == sigma[name]
    assert make_setup(er20, "tracker").instrument == "tracker-position"
    # a campaign part that states no sigma gets the registry's
    (tmp_path / "a.csv").write_text("joint_1\n0\n")
    text = "parts:\n" + "".join(
        f"  - {{name: p{k}, instrument: {n}, file: a.csv}}\n"
        for k, n in enumerate(("drawwire", "tracker", "ballbar"))
    )
    (tmp_path / "c.yaml").write_text(text)
    parts = load_campaign(tmp_path / "c.yaml").parts
    assert [p.instrument for p in parts] == ["drawwire", "tracker-position", "ballbar"]
    assert [p.sigma for p in parts] == [sigma["drawwire"], sigma["tracker-position"],
                                        sigma["ballbar"]]  # fmt: skip


def test_campaign_and_plan_use_the_registry_names() -> None:
    assert CAMPAIGN_INSTRUMENTS == SHIPPED
    assert set(PLAN_INSTRUMENTS) <= set(SHIPPED)
    assert all(instruments.get(n).plannable for n in PLAN_INSTRUMENTS)


@pytest.mark.parametrize(
    "model",
    [PointDistance((1500.0, 200.0, 300.0), 1.0, 0.001),
     Position((10.0, -20.0, 30.0, 0.1, -0.2, 0.3)), PairDistance(0.1, 0.001)],
)  # fmt: skip
def test_frame_jacobians_match_finite_differences(model: object) -> None:
    """d(point in the instrument's frame) by the point and by the model's own parameters."""
    rng = np.random.default_rng(1)
    p = rng.normal(0, 500, (4, 3))

    def in_frame(m: object, pts: np.ndarray) -> np.ndarray:
        d_point, _ = m.frame_jacobians(pts)  # type: ignore[attr-defined]
        if isinstance(m, Position):
            return m.predict(pts).reshape(-1, 3)
        if isinstance(m, PointDistance):
            return pts - np.asarray(m.anchor)
        return pts @ np.asarray(d_point).T

    d_point, d_own = model.frame_jacobians(p)  # type: ignore[attr-defined]
    v = model.to_vector()  # type: ignore[attr-defined]
    h = 1e-6
    for i in range(v.size):
        step = np.zeros(v.size)
        step[i] = h
        up = in_frame(model.with_vector(v + step), p)  # type: ignore[attr-defined]
        down = in_frame(model.with_vector(v - step), p)  # type: ignore[attr-defined]
        np.testing.assert_allclose(d_own[:, :, i], (up - down) / (2 * h), atol=1e-5)
    for c in range(3):
        step = np.zeros(3)
        step[c] = h
        fd = (in_frame(model, p + step) - in_frame(model, p - step)) / (2 * h)
        np.testing.assert_allclose(fd, np.tile(d_point[:, c], (4, 1)), atol=1e-6)


def test_every_problem_is_an_estimation_problem(er20: Robot) -> None:
    """The narrow estimator protocol is a part of the full one: every shipped problem has it."""
    from robcal.calibration import station_problem
    from robcal.problems.protocols import CalibrationProblem, EstimationProblem

    p = station_problem(er20, (1500.0, 900.0, 300.0), 30)
    assert isinstance(p, CalibrationProblem) and isinstance(p, EstimationProblem)
    assert not isinstance(object(), EstimationProblem)


def test_contact_instruments_read_labels_and_are_planned(er20: Robot) -> None:
    """Planes and sockets read joints and a label column; the planner states robcal's default
    planes or sockets and makes its candidates with the record's ``plan_targets``."""
    for name, label, labels in (("plane", "plane", ("table", "wall", "side")),
                                ("fixed-point", "point", ("A", "B"))):  # fmt: skip
        record = instruments.get(name)
        assert [c.default for c in record.columns] == ["j1..jN", label]
        assert record.problem == "ContactProblem" and record.plannable
        setup = make_setup(er20, name)
        assert setup.labels == labels and setup.fixture is not None and setup.anchors is None


def test_robcal_instruments_lists_the_six_with_their_one_sigma() -> None:
    import json

    from typer.testing import CliRunner

    from robcal import instruments
    from robcal.cli import app

    res = CliRunner().invoke(app, ["instruments", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert [r["name"] for r in rows] == list(SHIPPED)
    for r in rows:
        assert float(r["sigma_mm"]) == instruments.default_sigma(r["name"])
    table = CliRunner().invoke(app, ["instruments"], env={"COLUMNS": "120"})
    assert table.exit_code == 0 and "tracker-position" in table.output
    assert "fixed-point" in table.output and "touch-probe" in table.output
