"""A touch probe on planes: every touch puts the probe's ball centre on one of a few planes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from robcal.instruments.record import Column, Instrument
from robcal.measurements.plane import DEFAULT_SIGMA_MM, Planes, frames
from robcal.problems.chain import JointBlock
from robcal.problems.contact import ContactProblem
from robcal.robot import Robot

FloatArray = NDArray[np.float64]


def plan_targets(
    planes: Planes, extent: FloatArray | None, n: int, rng: np.random.Generator
) -> tuple[FloatArray, NDArray[np.intp]]:
    """``n`` touches, the planes in turn: each ball centre uniform in its plane's square patch
    of half-size ``extent`` (K,, mm; default 250) about the stated point, lifted by the
    offset and the probe radius along the normal (as :func:`robcal.contact_simulation.
    simulate_planes` touches them)."""
    k = len(planes.labels)
    half = np.full(k, 250.0) if extent is None else np.asarray(extent, dtype=np.float64)
    label = rng.permutation(np.arange(n, dtype=np.intp) % k)
    fr = frames(np.asarray(planes.normals))[label]
    normal = planes.unit_normals()[label]
    off = np.asarray(planes.values).reshape(-1, 3)[label, 2]
    s = rng.uniform(-1.0, 1.0, (n, 2)) * half[label, None]
    c0 = np.asarray(planes.points)[label]
    p = c0 + s[:, :1] * fr[:, 1] + s[:, 1:] * fr[:, 2] + (off + planes.radius)[:, None] * normal
    return p, label


def plan_problem(
    robot: Robot,
    model: Planes,
    q: FloatArray,
    station: NDArray[np.intp],
    free: Sequence[str],
    blocks: Sequence[JointBlock],
) -> ContactProblem:
    """One touch per planned pose on its plane (``station`` the plane index), at exact contact:
    the problem ``robcal calibrate --instrument plane`` builds."""
    return ContactProblem(robot, model, q, station, tuple(free), blocks=blocks)


INSTRUMENT = Instrument(
    name="plane",
    aliases=("planes", "touch-probe", "touch"),
    measures="a touch of a flat surface: the probe's ball centre lies its radius from the "
    "plane (joint angles and a plane label only)",
    model="Planes: n . (p - c0) - offset - radius, each plane's two tilts and offset "
    "(plane[L].*) identified with the robot, the stated probe radius",
    model_class=Planes,
    columns=(
        Column("joints", "j1..jN", "deg"),
        Column("label", "plane", "label"),
    ),
    sigma=DEFAULT_SIGMA_MM,
    sigma_note="a touch-trigger probe's repeatability, about 0.01 mm",
    error="distance",
    problem="ContactProblem",
    words=Planes.instrument,
    frame="none: planes of unknown position do not fix a frame (the base is never seen)",
    plan_problem=plan_problem,
    plan_targets=plan_targets,
)
