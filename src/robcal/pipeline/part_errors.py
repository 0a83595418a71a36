"""One part's rows as errors: the per-row errors (mm) of a campaign part's data under a full
parameter vector of its instrument's problem, whatever the instrument (draw-wire distances,
tracker positions, 6D poses with their orientation errors, ballbar lengths, contacts)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.io.contact_file import ContactDataset
from robcal.io.pair_file import PairDataset
from robcal.io.pose_file import PoseDataset
from robcal.measurements.pair_distance import PairDistance
from robcal.pipeline.build import per_pose, pose_loads
from robcal.pipeline.contact import contact_errors
from robcal.pipeline.options import CalibrationOptions
from robcal.pipeline.part_runs import model_station
from robcal.pipeline.parts import Data, pair_temperatures
from robcal.problems import PairProblem, PoseProblem, Problem
from robcal.problems.base import ProblemBase
from robcal.problems.chain import JointBlock
from robcal.problems.contact import ContactProblem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def validation_errors(
    ref: ProblemBase | None,
    data: Data,
    full: FloatArray,
    robot: Robot,
    options: CalibrationOptions,
    blocks: Sequence[JointBlock],
) -> tuple[FloatArray, FloatArray | None]:
    """Per-row errors of ``data`` under the full vector ``full`` of its instrument's problem
    ``ref`` (None: a ballbar that only validates), and, for 6D poses, the orientation errors
    in deg."""
    if isinstance(data, PairDataset):
        model = ref.model if isinstance(ref, PairProblem) else PairDistance()
        names = list(ref.free) if ref is not None else []
        vp = PairProblem(robot, model, data.q, data.pairs, data.length, names, blocks=blocks,
                         pose_data=pair_temperatures([data]))  # fmt: skip
        return vp.raw_residuals(full, False)[0], None
    if isinstance(data, PoseDataset):
        assert isinstance(ref, PoseProblem)
        pp = PoseProblem(robot, ref.inst, data.q, data.positions, data.rotations, ref.sigma_mm,
                         ref.sigma_rad, ref.free, blocks=blocks,
                         pose_data=pair_temperatures([data]))  # fmt: skip
        r = pp.raw_residuals(full, False)[0].reshape(-1, 6)
        return np.linalg.norm(r[:, :3], axis=1), np.degrees(np.linalg.norm(r[:, 3:], axis=1))
    if isinstance(data, ContactDataset):
        assert isinstance(ref, ContactProblem)
        return contact_errors(ref, data, full), None
    assert isinstance(ref, Problem)
    station = model_station(ref.model, data)
    readings = data.distance if data.positions is None else data.positions.reshape(-1)
    predicted = ref.predict(full, data.q, station, pose_loads(data, options))
    return per_pose(ref, predicted - readings), None


def pose_errors(problem: ProblemBase, raw: FloatArray) -> FloatArray:
    """One error per pose (mm) of a part problem's raw residuals: a distance's own, a
    position's length, a 6D pose's position length, a seated ball's distance from its socket."""
    if isinstance(problem, PoseProblem):
        lengths: FloatArray = np.linalg.norm(raw.reshape(-1, 6)[:, :3], axis=1)
        return lengths
    if isinstance(problem, Problem | ContactProblem):
        k = problem.model.n_outputs
        return raw if k == 1 else np.asarray(np.linalg.norm(raw.reshape(-1, k), axis=1))
    return raw
