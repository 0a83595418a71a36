"""What ``robcal plan --mix`` writes: one single-instrument plan folder per instrument (its
``poses.csv`` and ``plan.json``, as ``robcal plan --instrument`` writes them, so ``robcal
simulate --poses-file NAME/poses.csv`` reads it), the mix's ``plan.json`` and a
``campaign.yaml`` skeleton naming the parts."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from robcal.outputs import output_dir
from robcal.planning.contact import LABEL_COLUMN, VALIDATION_WORDS
from robcal.planning.mix import MixPlan
from robcal.planning.plan import INSTRUMENTS, Plan, Prediction
from robcal.report.plan_report import PLAN_FILES, plan_to_dict, write_poses
from robcal.units import display_unit, to_display

#: Files and folders of a mixed plan: a folder holding any of them holds an earlier plan.
MIX_FILES: tuple[str, ...] = ("plan.json", "campaign.yaml", *INSTRUMENTS, *PLAN_FILES)
#: The file of each part that ``campaign.yaml`` names: the poses file with its readings.
MEASURED = "measured.csv"


def validation_words(plan: Plan) -> str:
    """What a part's predicted validation RMS is of, in the words a single plan uses."""
    s = plan.setup
    if s.fixture is not None:
        return VALIDATION_WORDS[s.instrument]
    if s.pairs:
        return "a ballbar reading (the bar's length between the pair's poses)"
    if s.anchors is not None:
        return "a draw-wire reading (the cable length to its station's anchor)"
    return "a tracker position coordinate (the tool point in the tracker's frame)"


def _summary(pred: Prediction) -> dict[str, Any]:
    return {
        "n_units": pred.n_poses,
        "predicted_validation_rms_mm": pred.validation_rms,
        "predicted_position_rms_mm": pred.position_rms,
    }


def mix_to_dict(mix: MixPlan) -> dict[str, Any]:
    """The mix's ``plan.json``: the shared parameters, the joint and separate criteria, and per
    instrument its units and its prediction planned jointly, planned alone, planned alone and
    calibrated together, and random (lengths mm, angles deg)."""
    joint_std = {}
    for part in mix.parts:
        for rec, f in zip(part.records, part.planned.found, strict=True):
            joint_std[rec.name] = (rec, f)
    params = []
    for rec in mix.records:
        r, f = joint_std[rec.name]
        params.append({"name": rec.name, "unit": display_unit(r.unit),
                       "predicted_std": to_display(f.std, r.unit), "status": f.status})  # fmt: skip
    parts = {}
    for part, alone in zip(mix.parts, mix.alone, strict=True):
        name = part.setup.instrument
        parts[name] = {
            "folder": name,
            "poses_file": f"{name}/poses.csv",
            "n_units": int(part.q.shape[0]),
            "predicted_validation_rms_is": validation_words(part),
            "joint": _summary(mix.joint[name]),
            "alone": _summary(alone),
            "separate": _summary(mix.separate[name]),
            "random": _summary(mix.random[name]),
        }
    return {
        "robot": mix.robot.name,
        "mix": {p.setup.instrument: int(p.q.shape[0]) for p in mix.parts},
        "criterion": mix.criterion,
        "criterion_joint": mix.joint_value,
        "criterion_separate": mix.separate_value,
        "rounds": mix.rounds,
        "identified": list(mix.free),
        "parameters": params,
        "parts": parts,
        "notes": (
            "joint: the rows of every instrument chosen in one information matrix; alone: the "
            "instrument planned and calibrated by itself (robcal plan --instrument); separate: "
            "each instrument planned alone, then calibrated together; random: random units of "
            "the same counts, calibrated together"
        ),
    }


def campaign_text(mix: MixPlan) -> str:
    """A ``campaign.yaml`` skeleton: one part per instrument, reading ``NAME/measured.csv``
    (its ``poses.csv`` with the readings added) with the columns the poses file names."""
    n = mix.robot.n_joints
    joints = ", ".join(f"j{j + 1}" for j in range(n))
    lines = [
        f"# robcal plan --mix for {mix.robot.name}: measure each folder's poses.csv, save it",
        f"# with its readings as NAME/{MEASURED} and run: robcal calibrate --campaign "
        "campaign.yaml",
        f"description: planned mix ({', '.join(p.setup.instrument for p in mix.parts)})",
        "parts:",
    ]
    for plan in mix.parts:
        s = plan.setup
        lines += [f"  - name: {s.instrument}", f"    instrument: {s.instrument}",
                  f"    file: {s.instrument}/{MEASURED}"]  # fmt: skip
        if s.pairs:
            a = ", ".join(f"a_j{j + 1}" for j in range(n))
            b = ", ".join(f"b_j{j + 1}" for j in range(n))
            lines += ["    # length_mm: replace the nominal length by the bar's reading (mm)",
                      f"    columns: {{a_joints: [{a}], b_joints: [{b}],",
                      "              length: length_mm}"]  # fmt: skip
        elif s.fixture is not None:
            lines.append(f"    columns: {{joints: [{joints}], label: "
                         f"{LABEL_COLUMN[s.instrument]}}}")  # fmt: skip
            model = s.fixture.model
            distances = getattr(model, "distances", ())
            if s.instrument == "plane":
                lines.append(f"    radius: {getattr(model, 'radius', 0.0):g}")
            elif distances:
                d = ", ".join(f"{a}-{b}: {v:.6g}" for a, b, v in distances)
                lines.append(f"    distances: {{{d}}}")
        elif s.anchors is not None:
            lines += ["    # add a 'distance' column: the cable reading (mm)",
                      f"    columns: {{joints: [{joints}], distance: distance, station: "
                      "station}"]  # fmt: skip
        else:
            lines += ["    # x_mm, y_mm, z_mm: replace the nominal point by the tracker's (mm)",
                      f"    columns: {{joints: [{joints}],",
                      "              position: [x_mm, y_mm, z_mm]}"]  # fmt: skip
        lines += ["    units: {joints: deg, length: mm}", f"    sigma: {s.sigma:g}"]
    return "\n".join(lines) + "\n"


def write_mix(mix: MixPlan, out_dir: str | Path, force: bool = False) -> dict[str, Path]:
    """Write the mixed plan into ``out_dir`` (all or none); the final paths by name
    (``NAME/poses.csv`` per instrument, ``plan.json``, ``campaign.yaml``)."""
    final = Path(out_dir)
    names = []
    with output_dir(final, force, MIX_FILES) as out:
        for plan in mix.parts:
            sub = out / plan.setup.instrument
            sub.mkdir()
            write_poses(plan, sub / "poses.csv")
            doc = plan_to_dict(plan)
            doc["predicted_validation_rms_is"] = validation_words(plan)
            doc["mix"] = "planned jointly with the other instruments of ../plan.json"
            (sub / "plan.json").write_text(json.dumps(doc, indent=2) + "\n")
            names += [f"{plan.setup.instrument}/poses.csv", f"{plan.setup.instrument}/plan.json"]
        (out / "plan.json").write_text(json.dumps(mix_to_dict(mix), indent=2) + "\n")
        (out / "campaign.yaml").write_text(campaign_text(mix))
    return {n: final / n for n in [*names, "plan.json", "campaign.yaml"]}
