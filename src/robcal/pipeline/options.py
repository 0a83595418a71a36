"""How a calibration runs: its options, the extra candidates, the constants every stage shares."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robcal.errors import InputError
from robcal.estimators import METHODS
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
)
from robcal.problems.chain import JOINT_BLOCKS, JointBlock, joint_block
from robcal.robot import Robot
from robcal.segments import parse_segments
from robcal.splits import parse_split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Model = PointDistance | DistanceStations


#: Candidates a user may add beyond the MDH parameters and anchors (``--extras``): ``tool``
#: (tool.x/y/z), ``offset`` and ``scale`` (each station's zero and linear scale error),
#: ``sensor-poly`` (each station's quadratic term ``sensor.quad``, also spelt
#: ``sensor-poly:2``), ``pulley`` (each station's guide-pulley radius ``sensor.radius``),
#: ``beta`` (Hayati's tilt of every joint nominally parallel to the one before).
EXTRAS = ("tool", "offset", "scale", "sensor-poly", "pulley", "beta")


#: The sensor term of a station (:data:`robcal.measurements.point_distance.TERMS`) each
#: sensor extra frees.
SENSOR_EXTRAS = {"offset": "offset", "scale": "scale", "sensor-poly": "quad", "pulley": "radius"}


CORRELATION_LIMIT = 0.95


#: Stated accuracy of one reading (mm, 1 sigma) when neither ``--sigma`` nor the column map gives
#: one: a draw-wire sensor as in the paper (R = 1e-4 mm^2), a laser tracker's point at a few
#: metres (about +-(15 um + 6 um/m) maximum permissible error).
INSTRUMENT_SIGMA = {"distance": 0.01, "position": 0.02}


#: ``--prior`` values.
PRIORS = ("tolerance", "none")


#: The column ``calibrate`` reads the payload of each pose from (kg), with ``--extras compliance``.
PAYLOAD_COLUMN = "payload_kg"


#: Tolerance scalings of the prior-strength curve (then no prior), and its blocked folds.
CURVE_FACTORS = (0.5, 1.0, 2.0, 4.0)


CURVE_FOLDS = 5


#: Poses a streamed fit's prior-strength curve uses at most (every k-th in row order).
CURVE_POSES = 20_000


#: The unconstrained fit "much better" than the default: below this share of its RMS.
CURVE_MUCH_BETTER = 0.8


#: The residual RMS above this many stated sigmas: the model does not explain the data.
ADEQUACY_LIMIT = 3.0


#: Configurations sampled for the predicted accuracy inside the campaign and over the limits.
OUTSIDE_SAMPLES = 2000


#: ``solver`` values: the streamed fits apply to the default ``lm`` method.
SOLVERS = ("streamed", "dense")


#: The calibrated model must beat the better baseline on more validation poses than chance
#: would give: a one-sided sign test at this level.
HELPS_P = 0.05


#: A suspect this many robust sigma off (and beyond 20 stated sigmas) is a gross error: no fit
#: but a robust one survives it, so it stops the run unless left out or fitted robustly.
GROSS_Z = 1000.0


def known_extras() -> tuple[str, ...]:
    """:data:`EXTRAS` and every registered joint block (:mod:`robcal.problems.chain`)."""
    return EXTRAS + tuple(n for n in JOINT_BLOCKS if n not in EXTRAS)


def joint_blocks(robot: Robot, extras: Sequence[str]) -> tuple[JointBlock, ...]:
    return tuple(joint_block(e, robot) for e in extras if e.partition(":")[0] in JOINT_BLOCKS)


def block_names(robot: Robot, blocks: Sequence[JointBlock]) -> list[str]:
    return [r.name for b in blocks for r in b.parameters(robot)]


def parse_extras(text: str) -> tuple[str, ...]:
    """The extra candidates named in ``text`` (comma-separated), each once, in the order given.

    ``sensor-poly:2`` is read as ``sensor-poly`` (the quadratic term); another degree is refused.
    ``harmonics:K`` is kept as given (``K`` harmonics per joint, checked here), ``harmonics:2``
    as ``harmonics``; ``thermal:T0`` (the reference temperature, deg C) likewise,
    ``thermal:20`` as ``thermal``.

    Raises
    ------
    InputError
        Naming the first unknown value and listing :func:`known_extras`.
    """
    given = [t.strip() for t in text.split(",") if t.strip()]
    for k, name in enumerate(given):
        head, sep, degree = name.partition(":")
        if head == "sensor-poly" and sep:
            if degree.strip() != "2":
                raise InputError(
                    f"--extras: {name!r}: the sensor polynomial has degree 2 only (sensor.quad, "
                    "the L**2 term); the linear term is --extras scale, the zero --extras offset"
                )
            given[k] = head
        if head == "harmonics" and sep:
            from robcal.problems.harmonics import DEFAULT_ORDER, parse_order

            order = parse_order(degree)
            given[k] = head if order == DEFAULT_ORDER else f"{head}:{order}"
        if head == "thermal" and sep:
            from robcal.problems.thermal import DEFAULT_REFERENCE_C, parse_reference

            t0 = parse_reference(degree)
            given[k] = head if t0 == DEFAULT_REFERENCE_C else f"{head}:{t0:g}"
    for head in ("harmonics", "thermal"):
        if len({g for g in given if g.partition(":")[0] == head}) > 1:
            raise InputError(f"--extras: name {head} once ({head} or {head}:"
                             f"{'K' if head == 'harmonics' else 'T0'})")  # fmt: skip
    names = tuple(dict.fromkeys(given))
    known = known_extras()
    for name in names:
        if name.partition(":")[0] not in known:
            near = difflib.get_close_matches(name.partition(":")[0], known, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise InputError(f"--extras: unknown {name!r}{hint}; expected {', '.join(known)}")
    return names


@dataclass(frozen=True)
class CalibrationOptions:
    """How :func:`calibrate` runs.

    Attributes
    ----------
    method : str
        An estimator of :data:`robcal.estimators.METHODS`.
    holdout : float
        Fraction of poses kept out of the fit for validation (ignored when ``kfold > 1``).
    kfold : int
        k-fold cross-validation when greater than 1.
    extras : tuple of str
        Candidates beyond the MDH parameters and anchors: ``tool`` (tool.x/y/z), ``offset``
        (each station's zero), ``scale`` (each station's scale error) and ``beta`` (Hayati's
        tilt for every joint whose nominal axis is parallel to the previous one).
    subset : tuple of str, optional
        Identify exactly these parameters (checked for full rank).
    drop_outliers : bool
        Leave out suspected outliers and TCP contradictions (listed either way).
    seed : int
        Seed of the hold-out split and of any estimator that draws.
    min_move_mm : float, optional
        ``None`` (default): consecutive poses closer than :data:`robcal.checks.MIN_MOVE_MM`
        are counted in a warning and kept. A number: poses closer than that to the last kept
        one are left out and listed; 0 keeps all without a word.
    tcp_tol_mm : float
        Tolerance of the controller-TCP consistency check (mm).
    prior : {"tolerance", "none"}
        A maximum a posteriori fit with the tolerances as prior, or the unregularized fit.
    tolerance : str
        ``--tolerance`` text overriding the robot's tolerances (``"a=1,alpha=0.1"``, mm and deg).
    split : str
        ``random``, ``blocked`` or ``column:NAME`` (:func:`robcal.splits.parse_split`).
    sigma : float, optional
        Stated accuracy of one reading (mm); default the column map's, else
        :data:`INSTRUMENT_SIGMA`.
    curve : bool
        Compute the prior-strength curve (blocked 5-fold validation at several tolerances).
    payload_column : str
        The column of the payload's mass at each pose (kg), read when ``extras`` holds
        ``compliance`` and the file has it; without it the robot's payload holds for every pose.
    solver : {"streamed", "dense"}
        With the default ``lm`` method, ``streamed`` reduces the readings a chunk of poses at a
        time (:mod:`robcal.streamed_calibration`: memory independent of the Jacobian, no work
        done twice); ``dense`` builds the whole Jacobian, as every other method does.
    segments : str
        ``""`` (one run), ``"auto"`` (find where the residual steps) or a comma list of file
        rows (header = 1) where a new run starts: each later run gets its own reading offset
        (draw-wire) or tracker pose (:mod:`robcal.segments`).
    """

    method: str = "lm"
    holdout: float = 0.2
    kfold: int = 0
    extras: tuple[str, ...] = ()
    subset: tuple[str, ...] | None = None
    drop_outliers: bool = False
    seed: int = 0
    min_move_mm: float | None = None
    tcp_tol_mm: float = 1.0
    prior: str = "tolerance"
    tolerance: str = ""
    split: str = "random"
    sigma: float | None = None
    curve: bool = True
    payload_column: str = PAYLOAD_COLUMN
    solver: str = "streamed"
    segments: str = ""

    def __post_init__(self) -> None:
        parse_segments(self.segments)
        if self.solver not in SOLVERS:
            raise InputError(f"--solver: unknown {self.solver!r}; expected "
                             f"{' or '.join(SOLVERS)}")  # fmt: skip
        if self.prior not in PRIORS:
            raise InputError(f"--prior: unknown {self.prior!r}; expected {' or '.join(PRIORS)}")
        parse_split(self.split)
        if self.sigma is not None and not (np.isfinite(self.sigma) and self.sigma > 0):
            raise InputError(f"--sigma must be a positive number of mm, got {self.sigma}")
        if self.min_move_mm is not None and not self.min_move_mm >= 0:
            raise InputError(f"--min-move must be 0 or more mm, got {self.min_move_mm}")
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r}; known: {', '.join(METHODS)}")
        bad = [e for e in self.extras if e.partition(":")[0] not in known_extras()]
        if bad:
            raise InputError(
                f"unknown extra candidate(s) {bad}; expected {', '.join(known_extras())}"
            )
        if self.kfold == 1 or self.kfold < 0:
            raise InputError(f"--kfold must be 0 (a hold-out) or at least 2 folds, got "
                             f"{self.kfold}")  # fmt: skip
        if self.kfold <= 1 and not 0.0 < self.holdout < 1.0:
            raise InputError(f"the hold-out fraction must lie in (0, 1), got {self.holdout}")
