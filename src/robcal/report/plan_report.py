"""What ``robcal plan`` writes: the poses to measure, the plan's figures, and two plots."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robcal.outputs import output_dir
from robcal.planning.contact import LABEL_COLUMN, VALIDATION_WORDS
from robcal.planning.plan import Plan, Prediction
from robcal.report.against import against_measured, against_true, components, with_noise
from robcal.units import display_unit, to_display

FloatArray = NDArray[np.float64]

#: Every file :func:`write_plan` writes: a folder holding any of them holds an earlier plan.
PLAN_FILES: tuple[str, ...] = ("poses.csv", "plan.json", "rms_vs_poses.png", "plan_3d.png")

#: Weight of a joint's travel when the poses are put in a travel order (the first three joints
#: move the most mass).
_TRAVEL_WEIGHTS = (3.0, 3.0, 2.0, 1.0, 1.0, 1.0)


def travel_order(q: FloatArray, station: NDArray[np.intp]) -> NDArray[np.intp]:
    """An order to measure the poses in: station by station, each a nearest-neighbour tour in
    (weighted) joint space from the pose nearest the middle of the set, so the robot does not
    cross its workspace between neighbouring poses. The plan does not depend on the order."""
    w = np.array([_TRAVEL_WEIGHTS[j] if j < len(_TRAVEL_WEIGHTS) else 1.0
                  for j in range(q.shape[1])])  # fmt: skip
    order: list[int] = []
    for k in np.unique(station):
        left = [int(i) for i in np.flatnonzero(station == k)]
        mid = np.median(q[left], axis=0)
        cur = left[int(np.argmin(np.sum(w * np.abs(q[left] - mid), axis=1)))]
        while True:
            order.append(cur)
            left.remove(cur)
            if not left:
                break
            d = np.sum(w * np.abs(q[left] - q[cur]), axis=1)
            cur = left[int(np.argmin(d))]
    return np.asarray(order, dtype=np.intp)


def _parameters(plan: Plan, pred: Prediction) -> list[dict[str, Any]]:
    rows = []
    for rec, f in zip(plan_records(plan), pred.found, strict=True):
        unit = rec.unit
        rows.append({
            "name": f.name,
            "unit": display_unit(unit),
            "tolerance": None if rec.tolerance is None else to_display(rec.tolerance, unit),
            "predicted_std": to_display(f.std, unit) if np.isfinite(f.std) else None,
            "std_over_tolerance": f.ratio if np.isfinite(f.ratio) else None,
            "status": f.status,
        })  # fmt: skip
    return rows


def plan_records(plan: Plan) -> list[Any]:
    """The free parameters' records of the plan, in order."""
    return list(plan.records)


def _prediction(plan: Plan, pred: Prediction) -> dict[str, Any]:
    s = plan.setup
    measured = with_noise(pred.validation_rms, s.sigma, components(s.instrument))
    return {
        "n_poses": pred.n_poses,
        "predicted_validation_rms_mm": pred.validation_rms,
        "predicted_validation_rms_measured_mm": measured,
        "predicted_position_rms_mm": pred.position_rms,
        "criteria": {k: (v if np.isfinite(v) else None) for k, v in pred.criteria.items()},
        "parameters": _parameters(plan, pred),
    }


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """``plan.json``: what was planned, under which constraints, and what it is predicted to give.

    Lengths in mm, angles in deg; ``criteria`` are of the scaled information matrix
    (``D``: log det, ``E``: smallest eigenvalue, ``O1``: Borm and Menq's index, ``I``: mean
    predicted tool-point variance, mm^2).
    """
    s = plan.setup
    out: dict[str, Any] = {
        "robot": plan.robot.name,
        "instrument": s.instrument,
        "sigma_mm": s.sigma,
        "bar_length_mm": s.bar_length,
        "criterion": plan.criterion,
        "n_poses": int(plan.q.shape[0]),
        "anchors_mm": (
            {lab: [float(v) for v in a] for lab, a in zip(s.labels, s.anchors, strict=True)}
            if s.anchors is not None
            else None
        ),
        "constraints": plan.constraints.to_dict(),
        "pool": {
            "candidates": int(plan.pool.q.shape[0]),
            "drawn": int(plan.pool.drawn),
            "rejected": dict(plan.pool.rejected),
            "measurable_pose_station_pairs": plan.n_units,
        },
        "identified": list(plan.free),
        "not_identifiable": [{"name": n, "reason": r} for n, r in plan.eliminated],
        "exchanges": plan.design.exchanges,
        "planned": _prediction(plan, plan.planned),
        "random": _prediction(plan, plan.random),
        "curve": [
            {"n_poses": c.n_poses, "planned_rms_mm": c.planned, "random_rms_mm": c.random}
            for c in plan.curve
        ],
        "sentence": plan.sentence,
        "warnings": list(plan.warnings),
        "predicted_validation_rms_against": {
            "predicted_validation_rms_mm": against_true(s.instrument),
            "predicted_validation_rms_measured_mm": against_measured(s.instrument),
        },
    }
    a = plan.anchor_search
    if a is not None:
        out["anchor_search"] = {
            "region_mm": a.region.tolist(),
            "centre_anchors_mm": a.centre_anchors.tolist(),
            "criterion_at_centre": a.centre_value,
            "criterion_chosen": a.chosen_value,
            "centre_predicted_validation_rms_mm": a.centre_prediction.validation_rms,
            "centre_predicted_position_rms_mm": a.centre_prediction.position_rms,
            "anchors_evaluated": a.evaluated,
        }
    if s.fixture is not None:
        out["fixture"] = s.fixture.to_dict()
        out["predicted_validation_rms_is"] = VALIDATION_WORDS[s.instrument]
    if plan.audit is not None:
        m = plan.audit["measured"]
        out["audit"] = {
            "file": plan.audit.get("file"),
            "n_measured": plan.audit["n_measured"],
            "criterion_measured": plan.audit["measured_value"],
            "measured": _prediction(plan, m),
            "measured_sentence": plan.audit["measured_sentence"],
            "extra_poses": int(plan.q.shape[0]),
        }
        fit = plan.audit.get("fit")
        if fit is not None:
            out["audit"]["measured_fit"] = {
                "residual_rms_mm": fit.rms,
                "residual_over_sigma": fit.ratio,
                "readings": fit.n_readings,
                "model_explains_data": fit.explained,
                "sentence": fit.sentence(),
            }
    return out


def write_poses(plan: Plan, path: Path) -> Path:
    """``poses.csv``: pose number, joints in deg, the station, and the nominal tool point and
    cable length (mm) for checking on the robot. Add a ``distance`` column with the readings and
    ``robcal calibrate`` reads it. A contact plan's has the label column instead (``plane`` or
    ``point``): ``robcal calibrate --instrument plane|fixed-point`` reads it as it is."""
    import pandas as pd

    n = plan.robot.n_joints
    order = travel_order(plan.q[:, :n], plan.station)
    q = np.degrees(plan.q[order])
    data: dict[str, Any] = {"pose": np.arange(1, q.shape[0] + 1)}
    s = plan.setup
    if s.pairs:
        return _write_pairs(plan, order, data, path)
    for j in range(q.shape[1]):
        data[f"j{j + 1}"] = q[:, j]
    st = plan.station[order]
    if s.anchors is not None:
        data["station"] = [s.labels[k] for k in st]
    if s.fixture is not None:  # the plane or socket of each contact, as calibrate reads it
        data[LABEL_COLUMN[s.instrument]] = [s.labels[k] for k in st]
    pts = plan.points[order]
    for i, axis in enumerate("xyz"):
        data[f"{axis}_mm"] = pts[:, i]
    if s.anchors is not None:
        data["cable_mm"] = np.linalg.norm(pts - s.anchors[st], axis=1)
    pd.DataFrame(data).to_csv(path, index=False, float_format="%.6f")
    return path


def _write_pairs(plan: Plan, order: NDArray[np.intp], data: dict[str, Any], path: Path) -> Path:
    """``poses.csv`` of a ballbar plan: one row per pair, ``a_j1..`` and ``b_j1..`` (deg), both
    nominal tool points and their distance (mm)."""
    import pandas as pd

    from robcal.kinematics import tool_points

    n = plan.robot.n_joints
    q = plan.q[order]
    data = {"pair": data["pose"]}
    points = {}
    for end, cols in (("a", slice(0, n)), ("b", slice(n, 2 * n))):
        for j in range(n):
            data[f"{end}_j{j + 1}"] = np.degrees(q[:, cols][:, j])
        points[end] = tool_points(plan.robot, q[:, cols])
    for end, pts in points.items():
        for i, axis in enumerate("xyz"):
            data[f"{end}_{axis}_mm"] = pts[:, i]
    data["length_mm"] = np.linalg.norm(points["b"] - points["a"], axis=1)
    pd.DataFrame(data).to_csv(path, index=False, float_format="%.6f")
    return path


def write_plan(plan: Plan, out_dir: str | Path, force: bool = False) -> dict[str, Path]:
    """Write :data:`PLAN_FILES` into ``out_dir`` (all or none); the final paths by name."""
    import json

    from robcal.kinematics import forward
    from robcal.report import plots

    final = Path(out_dir)
    with output_dir(final, force, PLAN_FILES) as out:
        write_poses(plan, out / "poses.csv")
        (out / "plan.json").write_text(json.dumps(plan_to_dict(plan), indent=2) + "\n")
        if plan.curve:
            plots.plan_curve(
                [c.n_poses for c in plan.curve],
                [c.planned for c in plan.curve],
                [c.random for c in plan.curve],
                int(plan.q.shape[0]),
                plan.setup.sigma,
                out / "rms_vs_poses.png",
            )
        if plan.setup.fixture is not None:  # the planes (patches) or sockets (stars) too
            axes = forward(plan.robot, plan.q)[:, :3, 2]
            plots.contact_3d(plan.setup.fixture.model, plan.points, plan.station,
                             out / "plan_3d.png", "planned", axes)  # fmt: skip
        else:
            plots.plan_points(plan.points, plan.station, plan.setup.anchors, plan.setup.labels,
                              out / "plan_3d.png")  # fmt: skip
    names = [n for n in PLAN_FILES if n != "rms_vs_poses.png" or plan.curve]
    return {n: final / n for n in names}
