"""Simulated calibration scenarios: a true robot, sampled poses, noisy distance readings.

The seed's scenario (its Section 4): the true ER20-C10 is the nominal model plus the Table 2
errors; 100 configurations are drawn uniformly in the seed's joint ranges; the first 50 identify,
the last 50 validate; each distance carries bounded uniform noise of +-0.02 mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robcal.errors import InputError
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import PointDistance
from robcal.robot import Robot
from robcal.sizes import pose_bytes, require

FloatArray = NDArray[np.float64]

_D = np.pi / 180.0

#: The seed's Table 2, in robcal's names (MDH indexing: row i holds alpha[i-1], a[i-1], theta[i],
#: d[i]); rad and mm.
SEED_ERRORS: dict[str, float] = {
    "alpha[1]": 0.02 * _D, "a[1]": 1.0, "theta[2]": 0.03 * _D, "d[2]": -0.3,
    "alpha[2]": -0.01 * _D, "a[2]": 0.5, "theta[3]": 0.04 * _D,
    "alpha[3]": 0.015 * _D, "a[3]": -0.4, "theta[4]": 0.06 * _D, "d[4]": 0.85,
    "alpha[4]": -0.01 * _D, "a[4]": -0.3, "theta[5]": 0.05 * _D,
    "alpha[5]": -0.06 * _D, "d[6]": -0.4,
}  # fmt: skip

#: The seed's eq. 28 subset: alpha_1..alpha_5, a_1..a_4, theta_2..theta_5, d_2, d_4, d_6 and P0.
SEED_SUBSET: tuple[str, ...] = (
    *(f"alpha[{i}]" for i in range(1, 6)),
    *(f"a[{i}]" for i in range(1, 5)),
    *(f"theta[{i}]" for i in range(2, 6)),
    "d[2]", "d[4]", "d[6]",
    "anchor.x", "anchor.y", "anchor.z",
)  # fmt: skip

#: Joint ranges the seed samples from (deg).
SEED_JOINT_RANGES_DEG: tuple[tuple[float, float], ...] = (
    (-30, 90), (-50, 50), (-45, 90), (-100, 100), (-90, 90), (-360, 360),
)  # fmt: skip

#: robcal's default anchor for the seed scenario (mm, robot base frame); the seed gives none.
#: A draw-wire sensor on a stand in front of the robot: 1.9 m out along the middle of joint 1's
#: range (30 deg), 0.3 m above the base. It lies outside the sampled workspace, off every joint
#: axis and off the base frame's planes, so no parameter of the nominal model becomes special
#: (an anchor on axis 1 or at the base origin loses two identifiable directions).
DEFAULT_ANCHOR: tuple[float, float, float] = (1645.0, 950.0, 300.0)

#: Reach-like length of the ER20-C10 (sum of |a| and |d|, mm), to scale the default anchor.
_ER20_LENGTH = 2478.051


def default_anchor(robot: Robot) -> tuple[float, float, float]:
    """:data:`DEFAULT_ANCHOR`, scaled by the robot's size (the sum of its ``|a|`` and ``|d|``)."""
    k = (np.sum(np.abs(robot.a)) + np.sum(np.abs(robot.d))) / _ER20_LENGTH
    x, y, z = (float(round(k * v, 3)) for v in DEFAULT_ANCHOR)
    return x, y, z


NOISE_KINDS = ("uniform", "gaussian", "laplace", "gaussian_outliers")


@dataclass(frozen=True)
class NoiseModel:
    """Additive measurement noise (mm).

    Parameters
    ----------
    kind : {"uniform", "gaussian", "laplace", "gaussian_outliers"}
    scale : float
        Half-width for uniform; standard deviation for gaussian and gaussian_outliers; scale
        ``b`` (variance ``2 b^2``) for laplace. mm.
    outlier_fraction : float
        Fraction of readings that get an extra error of ``+-outlier_amplitude`` (random sign).
    outlier_amplitude : float
        mm.
    """

    kind: str = "uniform"
    scale: float = 0.02
    outlier_fraction: float = 0.0
    outlier_amplitude: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in NOISE_KINDS:
            raise InputError(f"unknown noise kind {self.kind!r}; expected one of {NOISE_KINDS}")
        if self.scale < 0 or not 0.0 <= self.outlier_fraction <= 1.0:
            raise InputError("noise scale must be >= 0 and the outlier fraction in [0, 1]")

    @property
    def std(self) -> float:
        """Standard deviation of the noise without outliers (mm)."""
        if self.kind == "uniform":
            return float(self.scale / np.sqrt(3.0))
        if self.kind == "laplace":
            return float(self.scale * np.sqrt(2.0))
        return self.scale

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        """``n`` noise values (mm)."""
        if self.kind == "uniform":
            e = rng.uniform(-self.scale, self.scale, n)
        elif self.kind == "laplace":
            e = rng.laplace(0.0, self.scale, n)
        else:
            e = rng.normal(0.0, self.scale, n)
        if self.kind == "gaussian_outliers" or self.outlier_fraction > 0:
            hit = rng.random(n) < self.outlier_fraction
            sign = rng.choice([-1.0, 1.0], n)
            e = e + hit * sign * self.outlier_amplitude
        return np.asarray(e)


def matched_noise(kind: str, std: float) -> NoiseModel:
    """A noise model of ``kind`` whose standard deviation (without outliers) is ``std`` mm."""
    if kind == "uniform":
        return NoiseModel("uniform", std * np.sqrt(3.0))
    if kind == "laplace":
        return NoiseModel("laplace", std / np.sqrt(2.0))
    if kind == "gaussian_outliers":
        return NoiseModel("gaussian_outliers", std, outlier_fraction=0.05, outlier_amplitude=0.5)
    return NoiseModel(kind, std)


def sample_configurations(rng: np.random.Generator, ranges: FloatArray, n: int) -> FloatArray:
    """``n`` configurations uniform in ``ranges`` (n_joints, 2), rad; shape (n, n_joints)."""
    r = np.asarray(ranges, dtype=np.float64)
    require(n, pose_bytes(r.shape[0]), "--poses", "poses")
    return np.asarray(rng.uniform(r[:, 0], r[:, 1], (n, r.shape[0])))


@dataclass(frozen=True)
class Scenario:
    """A simulated distance calibration.

    Parameters
    ----------
    nominal : Robot
        The model the controller has.
    errors : dict of str to float
        Parameter errors (rad, mm): the true robot is ``nominal.with_errors(errors)``.
    joint_ranges : array of shape (n_joints, 2)
        Sampling ranges (rad).
    anchor : tuple of 3 floats
        True anchor (mm, base frame).
    noise : NoiseModel
    n_identify, n_validate : int
        Poses used to identify and to validate.
    """

    nominal: Robot
    errors: dict[str, float]
    joint_ranges: FloatArray
    anchor: tuple[float, float, float] = DEFAULT_ANCHOR
    noise: NoiseModel = field(default_factory=NoiseModel)
    n_identify: int = 50
    n_validate: int = 50

    @property
    def true_robot(self) -> Robot:
        """The robot that produces the measurements."""
        return self.nominal.with_errors(self.errors)

    @property
    def sensor(self) -> PointDistance:
        """The true distance sensor."""
        return PointDistance(self.anchor)


@dataclass(frozen=True)
class SimulatedData:
    """Configurations and readings of one run of a :class:`Scenario`.

    Attributes
    ----------
    q : array of shape (n_poses, n_joints)
        rad; the first ``n_identify`` rows identify, the rest validate.
    measured : array of shape (n_poses,)
        Noisy readings (mm).
    true : array of shape (n_poses,)
        Noise-free readings of the true robot (mm).
    n_identify : int
    """

    q: FloatArray
    measured: FloatArray
    true: FloatArray
    n_identify: int

    @property
    def identify(self) -> slice:
        """Rows used to identify."""
        return slice(0, self.n_identify)

    @property
    def validate(self) -> slice:
        """Rows used to validate."""
        return slice(self.n_identify, None)


def true_distances(scenario: Scenario, q: FloatArray) -> FloatArray:
    """Noise-free readings of the true robot at ``q`` (mm)."""
    return scenario.sensor.predict(tool_points(scenario.true_robot, q))


def simulate(scenario: Scenario, rng: np.random.Generator) -> SimulatedData:
    """Draw configurations and noisy readings for ``scenario`` from ``rng``."""
    n = scenario.n_identify + scenario.n_validate
    q = sample_configurations(rng, scenario.joint_ranges, n)
    true = true_distances(scenario, q)
    measured = true + scenario.noise.sample(rng, n)
    return SimulatedData(q, measured, true, scenario.n_identify)


def seed_scenario(
    nominal: Robot,
    anchor: tuple[float, float, float] = DEFAULT_ANCHOR,
    noise: NoiseModel | None = None,
    n_identify: int = 50,
    n_validate: int = 50,
) -> Scenario:
    """The seed's Section 4 scenario on ``nominal`` (the built-in ``er20_c10``)."""
    ranges = np.radians(np.array(SEED_JOINT_RANGES_DEG, dtype=np.float64))
    return Scenario(
        nominal=nominal,
        errors=dict(SEED_ERRORS),
        joint_ranges=ranges,
        anchor=anchor,
        noise=noise or NoiseModel("uniform", 0.02),
        n_identify=n_identify,
        n_validate=n_validate,
    )


def random_errors(
    robot: Robot, rng: np.random.Generator, length_mm: float = 0.5, angle_deg: float = 0.02
) -> dict[str, float]:
    """Gaussian errors on every MDH parameter: ``length_mm`` (mm) and ``angle_deg`` (deg) std."""
    out: dict[str, float] = {}
    for rec in robot.parameters():
        if rec.block in ("alpha", "a", "theta", "d"):
            std = length_mm if rec.kind == "length" else np.radians(angle_deg)
            out[rec.name] = float(rng.normal(0.0, std))
    return out


@dataclass(frozen=True)
class Loading:
    """What bends the true robot's joints in a simulation: compliance under gravity.

    Attributes
    ----------
    compliance : array (n_joints,)
        True compliance of each joint (rad/(N m)): joint ``j`` turns by ``c_j tau_j(q)``
        (:class:`robcal.problems.compliance.Compliance`, torques from the nominal geometry, its
        link masses and the payload).
    payload_kg : array (n_poses,) or float
        The payload's mass at each pose (kg).
    payload_com : tuple of 3 floats
        Its centre of mass in the flange frame (mm).
    """

    compliance: FloatArray
    payload_kg: FloatArray | float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def payloads(self, n_poses: int) -> FloatArray:
        """The payload's mass at each of ``n_poses`` poses (kg)."""
        m = np.asarray(self.payload_kg, dtype=np.float64)
        return np.full(n_poses, float(m)) if m.ndim == 0 else m

    def deflection(self, nominal: Robot, q: FloatArray) -> FloatArray:
        """The joints' deflection ``c tau(q)`` (n_poses, n_joints), rad."""
        from robcal.problems.compliance import PAYLOAD_COM_MM, PAYLOAD_KG, Compliance

        block = Compliance(self.compliance, nominal)
        data = {PAYLOAD_KG: self.payloads(q.shape[0]),
                PAYLOAD_COM_MM: np.tile(self.payload_com, (q.shape[0], 1))}  # fmt: skip
        dq, _ = block.deflection(nominal, q, data)
        return np.asarray(dq)


def alternating_payloads(n_poses: int, first: float, second: float | None) -> FloatArray:
    """``first`` kg at every pose, or ``first`` and ``second`` on alternate poses."""
    out = np.full(n_poses, float(first))
    if second is not None:
        out[1::2] = float(second)
    return out


@dataclass(frozen=True)
class SyntheticStations:
    """A simulated measurement campaign: true robot and stations, and what they read.

    Attributes
    ----------
    true_robot : Robot
    sensors : tuple of PointDistance
        The true stations (anchor, offset, scale).
    labels : tuple of str
    q : array (n_poses, n_joints), rad
    station : array (n_poses,) of station indices
    measured, true : arrays (n_poses,), mm
        ``true`` is the true geometric distance; ``measured`` adds the noise and, if any, the
        unmodelled reading error.
    unmodelled : array (n_poses,) or None, mm
        The smooth reading error the geometric model cannot represent (already in ``measured``),
        or None if the campaign has none.
    description : dict
        What the campaign was, for the truth file: ``path`` and ``unmodelled`` entries, in mm and
        deg (empty for :func:`simulate_stations`).
    """

    true_robot: Robot
    sensors: tuple[PointDistance, ...]
    labels: tuple[str, ...]
    q: FloatArray
    station: NDArray[np.intp]
    measured: FloatArray
    true: FloatArray
    unmodelled: FloatArray | None = None
    description: dict[str, Any] = field(default_factory=dict)
    payload_kg: FloatArray | None = None
    #: Each row's temperature (deg C) of a warming arm (:mod:`robcal.thermal_simulation`).
    temperature_c: FloatArray | None = None


def simulate_stations(
    nominal: Robot,
    errors: dict[str, float],
    n_poses: int,
    rng: np.random.Generator,
    n_stations: int = 1,
    noise: NoiseModel | None = None,
    offsets: tuple[float, ...] | None = None,
    joint_ranges: FloatArray | None = None,
    loading: Loading | None = None,
    *,
    pulley: float | Sequence[float] = 0.0,
    quad: float | Sequence[float] = 0.0,
) -> SyntheticStations:
    """Poses uniform in ``joint_ranges`` (default: the limits, 5% inside), read by stations placed
    around :func:`default_anchor` and turned by 120 deg about z from one to the next; with
    ``loading``, the true joints bend under gravity (:class:`Loading`).

    The true stations' sensor errors: ``offsets`` (mm, one per station), ``pulley`` the radius
    of each station's guide pulley (mm; swivel axis the base z axis) and ``quad`` the quadratic
    term of each station's reading (1/mm), each one number for every station or one per
    station (:class:`robcal.measurements.PointDistance`); ``sensors`` of the result holds them.
    """
    true_robot = nominal.with_errors(errors)
    if joint_ranges is None:
        span = nominal.q_max - nominal.q_min
        joint_ranges = np.stack([nominal.q_min + 0.05 * span, nominal.q_max - 0.05 * span], axis=1)
    labels = station_labels(n_stations)
    sensors = _sensors(station_anchors(nominal, n_stations), offsets, pulley, quad)
    q = sample_configurations(rng, joint_ranges, n_poses)
    station = np.arange(n_poses, dtype=np.intp) % n_stations
    true = _station_readings(true_robot, sensors, _bent(nominal, q, loading), station)
    measured = true + (noise or NoiseModel("uniform", 0.02)).sample(rng, n_poses)
    return SyntheticStations(true_robot, sensors, labels, q, station, measured, true,
                             payload_kg=None if loading is None else loading.payloads(n_poses),
                             description=_loading_description(loading))  # fmt: skip


def campaign_series(
    nominal: Robot,
    errors: dict[str, float],
    n_campaigns: int,
    n_poses: int,
    seed: int = 0,
    drifts: dict[int, dict[str, float]] | None = None,
    noise: NoiseModel | None = None,
) -> list[tuple[SyntheticStations, dict[str, float]]]:
    """One robot measured again and again (what ``robcal batch`` takes): campaign ``k`` reads
    the true robot ``nominal + errors``, plus ``drifts[k]`` (parameter name -> change, mm or
    rad) if given, at its own poses and noise (:func:`simulate_stations`, one station,
    generator seeded ``seed + k``). Returns each campaign with its true errors."""
    out = []
    for k in range(n_campaigns):
        errs = dict(errors)
        for name, change in (drifts or {}).get(k, {}).items():
            errs[name] = errs.get(name, 0.0) + change
        rng = np.random.default_rng(seed + k)
        out.append((simulate_stations(nominal, errs, n_poses, rng, noise=noise), errs))
    return out


def _bent(nominal: Robot, q: FloatArray, loading: Loading | None) -> FloatArray:
    """The joint angles the true geometry sees: ``q`` plus the loading's deflection."""
    return q if loading is None else q + loading.deflection(nominal, q)


def _loading_description(loading: Loading | None) -> dict[str, Any]:
    if loading is None:
        return {}
    return {"compliance_rad_per_Nm": [float(v) for v in loading.compliance],
            "payload_com_mm": list(loading.payload_com)}  # fmt: skip


def station_labels(n_stations: int) -> tuple[str, ...]:
    """The labels of ``n_stations`` simulated stations: ``A``, ``B``, ..."""
    return tuple(chr(ord("A") + k) for k in range(n_stations))


def station_anchors(nominal: Robot, n_stations: int) -> tuple[tuple[float, float, float], ...]:
    """Where :func:`simulate_stations` places its stations: :func:`default_anchor`, turned by
    120 deg about the base z axis from one station to the next (mm, base frame)."""
    base = np.array(default_anchor(nominal))
    anchors = []
    for k in range(n_stations):
        c, s = np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3)
        a = (c * base[0] - s * base[1], s * base[0] + c * base[1], base[2])
        anchors.append((float(a[0]), float(a[1]), float(a[2])))
    return tuple(anchors)


def _per_station(value: float | Sequence[float], n: int, what: str) -> tuple[float, ...]:
    """``value`` for each of ``n`` stations: one number for all, or one per station."""
    given = np.asarray(value, dtype=np.float64)
    if given.ndim == 0:
        return (float(given),) * n
    values = tuple(float(v) for v in given.reshape(-1))
    if len(values) != n:
        raise InputError(f"{n} station(s) need one {what} each (or one for all), got "
                         f"{len(values)}")  # fmt: skip
    return values


def _sensors(
    anchors: Sequence[tuple[float, float, float]],
    offsets: Sequence[float] | None,
    pulley: float | Sequence[float] = 0.0,
    quad: float | Sequence[float] = 0.0,
) -> tuple[PointDistance, ...]:
    """One true draw-wire sensor per anchor, with its zero offset (mm; default 0), its guide
    pulley's radius (mm; swivel axis the base z axis) and its quadratic term (1/mm)."""
    n = len(anchors)
    radii = _per_station(pulley, n, "pulley radius")
    quads = _per_station(quad, n, "quadratic term")
    for r in radii:
        if not (np.isfinite(r) and r >= 0.0):
            raise InputError(f"a pulley radius must be 0 or more mm, got {r:g}")
    if not all(np.isfinite(quads)):
        raise InputError(f"a sensor's quadratic term must be a finite number (1/mm), got {quads}")
    return tuple(
        PointDistance(a, offset=offsets[k] if offsets is not None else 0.0, radius=radii[k],
                      quad=quads[k])
        for k, a in enumerate(anchors)
    )  # fmt: skip


def _station_readings(
    true_robot: Robot,
    sensors: Sequence[PointDistance],
    q: FloatArray,
    station: NDArray[np.intp],
) -> FloatArray:
    """Noise-free readings of the true robot at ``q`` (n_poses, n_joints), each pose read by
    its ``station`` (index into ``sensors``); mm, shape (n_poses,)."""
    points = tool_points(true_robot, q)
    true = np.empty(q.shape[0])
    for k, sensor in enumerate(sensors):
        rows = station == k
        true[rows] = sensor.predict(points[rows])
    return true


def _checked_poses(
    nominal: Robot,
    q: FloatArray,
    station: ArrayLike,
    anchors: Sequence[tuple[float, float, float]],
    offsets: Sequence[float] | None,
    labels: Sequence[str] | None,
) -> tuple[FloatArray, NDArray[np.intp], tuple[str, ...]]:
    """:func:`simulate_at_poses`'s inputs checked: the poses, each pose's station index and
    the stations' labels."""
    q = np.asarray(q, dtype=np.float64)
    index = np.asarray(station).reshape(-1)
    n = q.shape[0] if q.ndim == 2 else 0
    if q.ndim != 2 or q.shape[1] != nominal.n_joints or n == 0:
        raise InputError(f"q must have shape (n_poses >= 1, {nominal.n_joints}), got {q.shape}")
    if index.shape != (n,) or not np.issubdtype(index.dtype, np.integer):
        raise InputError(f"station must hold {n} integer station indices, got {index.shape}")
    if not anchors or index.min() < 0 or index.max() >= len(anchors):
        raise InputError(f"station indices must lie in 0..{len(anchors) - 1} (one anchor per "
                         f"station), got {index.min()}..{index.max()}")  # fmt: skip
    names = tuple(labels) if labels is not None else station_labels(len(anchors))
    if len(names) != len(anchors):
        raise InputError(f"{len(anchors)} anchors need {len(anchors)} labels, got {len(names)}")
    if offsets is not None and len(offsets) != len(anchors):
        raise InputError(f"{len(anchors)} anchors need {len(anchors)} offsets, got "
                         f"{len(offsets)}")  # fmt: skip
    return q, index.astype(np.intp), names


def simulate_at_poses(
    nominal: Robot,
    errors: dict[str, float],
    q: FloatArray,
    station: ArrayLike,
    anchors: Sequence[tuple[float, float, float]],
    rng: np.random.Generator,
    noise: NoiseModel | None = None,
    offsets: Sequence[float] | None = None,
    labels: Sequence[str] | None = None,
    description: dict[str, Any] | None = None,
    loading: Loading | None = None,
    *,
    pulley: float | Sequence[float] = 0.0,
    quad: float | Sequence[float] = 0.0,
) -> SyntheticStations:
    """Readings of the true robot at given poses (a plan's), each read by its station; with
    ``loading``, the true joints bend under gravity (:class:`Loading`).

    Parameters
    ----------
    nominal : Robot
    errors : dict of str to float
        Parameter errors of the true robot (rad, mm).
    q : array of shape (n_poses, n_joints)
        Joint angles (rad), kept in this order.
    station : array of shape (n_poses,)
        Index into ``anchors`` of the station that reads each pose.
    anchors : sequence of 3 floats
        The true anchor of each station (mm, base frame); :func:`station_anchors` places them as
        :func:`simulate_stations` does.
    rng : numpy.random.Generator
        Draws the noise only.
    noise : NoiseModel, optional
        Default uniform +-0.02 mm.
    offsets : sequence of float, optional
        Zero offset of each station (mm); default 0.
    labels : sequence of str, optional
        Label of each station; default ``A``, ``B``, ...
    description : dict, optional
        What the campaign was, for the truth file (:attr:`SyntheticStations.description`).
    loading : Loading, optional
        What bends the true joints.
    pulley : float or sequence of float, keyword only
        Radius of each station's guide pulley (mm; swivel axis the base z axis); one number
        for every station or one per station; default 0 (a point exit).
    quad : float or sequence of float, keyword only
        Quadratic term of each station's reading (1/mm), likewise; default 0.

    Returns
    -------
    SyntheticStations
        ``q`` and ``station`` as given; ``true`` the true stations' noise-free readings
        (geometric distances plus the sensor errors), ``measured`` with the noise.
    """
    q, index, names = _checked_poses(nominal, q, station, anchors, offsets, labels)
    n = q.shape[0]
    true_robot = nominal.with_errors(errors)
    sensors = _sensors(anchors, offsets, pulley, quad)
    true = _station_readings(true_robot, sensors, _bent(nominal, q, loading), index)
    measured = true + (noise or NoiseModel("uniform", 0.02)).sample(rng, n)
    return SyntheticStations(
        true_robot, sensors, names, q, index, measured, true, None,
        {**dict(description or {}), **_loading_description(loading)},
        None if loading is None else loading.payloads(n),
    )  # fmt: skip


# --- a trajectory campaign: a continuous path in a small region, with an unmodelled error -----

#: Home pose of :func:`trajectory_campaign` on the ER20-C10 (deg): the arm leans forward and down
#: (joint 2 -20, joint 3 -10), the wrist is bent (joint 5 50, well away from the straight wrist
#: at 0), joint 1 points the arm along x. The tool point is then about (1280, 0, 1021) mm, 1.25 m
#: from :data:`DEFAULT_ANCHOR`; home +-12 deg on joints 1-3 and +-4 deg on joints 4-5 stays well
#: inside the limits.
ER20_TRAJECTORY_HOME_DEG: tuple[float, ...] = (0.0, -20.0, -10.0, 0.0, 50.0, 0.0)

#: Default half-spans of :func:`trajectory_campaign` (deg): joints 1-3 +-12, joints 4-5 +-4,
#: joint 6 its whole range (None).
TRAJECTORY_SPANS_DEG: tuple[float | None, ...] = (12.0, 12.0, 12.0, 4.0, 4.0, None)

#: Period of the :func:`cable_direction_error` ripple in each exit angle (deg).
CABLE_RIPPLE_PERIOD_DEG = 4.0

#: Cycles per campaign of the sinusoids a :func:`smooth_path` sums, per joint (low, high).
_PATH_CYCLES = (0.5, 4.0)


def smooth_path(
    rng: np.random.Generator,
    n_poses: int,
    lower: FloatArray,
    upper: FloatArray,
    n_terms: int = 3,
) -> FloatArray:
    """A smooth joint path sampled at a fixed rate, each joint sweeping exactly its range.

    Per joint, the sum of ``n_terms`` sinusoids of random frequency (0.5 to 4 cycles over the
    path), amplitude (0.5 to 1) and phase, mapped affinely onto ``[lower, upper]``: the path
    reaches both ends of every range and never leaves it.

    Parameters
    ----------
    rng : numpy.random.Generator
    n_poses : int
        Samples along the path (at least 2).
    lower, upper : arrays of shape (n_joints,)
        The range of each joint (rad); ``lower == upper`` holds the joint still.
    n_terms : int
        Sinusoids per joint.

    Returns
    -------
    array of shape (n_poses, n_joints)
        Joint angles (rad), consecutive rows one sampling period apart.
    """
    if n_poses < 2:
        raise InputError(f"a trajectory needs at least 2 poses, got {n_poses}")
    require(n_poses, pose_bytes(np.size(lower)), "--poses", "poses")
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    t = np.linspace(0.0, 1.0, n_poses)
    q = np.empty((n_poses, lo.shape[0]))
    for j in range(lo.shape[0]):
        cycles = rng.uniform(*_PATH_CYCLES, n_terms)
        amplitude = rng.uniform(0.5, 1.0, n_terms)
        phase = rng.uniform(0.0, 2.0 * np.pi, n_terms)
        s = amplitude @ np.sin(2.0 * np.pi * cycles[:, None] * t + phase[:, None])
        width = float(np.ptp(s))
        unit = (s - s.min()) / width if width > 0.0 else np.full(n_poses, 0.5)
        q[:, j] = lo[j] + (hi[j] - lo[j]) * unit
    return q


def mean_cable_direction(points: FloatArray, anchor: ArrayLike) -> FloatArray:
    """The unit mean of the cable directions ``(p - anchor) / |p - anchor|``, shape (3,)."""
    d = np.asarray(points, dtype=np.float64) - np.asarray(anchor, dtype=np.float64)
    w = (d / np.linalg.norm(d, axis=1, keepdims=True)).mean(axis=0)
    return np.asarray(w / np.linalg.norm(w))


def cable_exit_angles(
    points: FloatArray, anchor: ArrayLike, axis: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The cable's exit angles at the sensor, relative to the sensor's ``axis``.

    Parameters
    ----------
    points : array of shape (n_poses, 3)
        Tool points (mm, base frame).
    anchor : 3 floats
        The cable's exit point (mm, base frame).
    axis : 3 floats
        The direction the sensor points in (any length, not vertical).

    Returns
    -------
    sideways, upward : arrays of shape (n_poses,)
        Angles of the cable direction from ``axis`` (rad): ``sideways`` about the vertical (in
        the horizontal plane through ``axis``), ``upward`` in the vertical plane through it.
    """
    w = np.asarray(axis, dtype=np.float64)
    w = w / np.linalg.norm(w)
    side = np.cross([0.0, 0.0, 1.0], w)
    if np.linalg.norm(side) < 1e-6:
        raise InputError("the sensor's axis must not be vertical")
    side /= np.linalg.norm(side)
    up = np.cross(w, side)
    d = np.asarray(points, dtype=np.float64) - np.asarray(anchor, dtype=np.float64)
    along = d @ w
    return np.arctan2(d @ side, along), np.arctan2(d @ up, along)


def cable_direction_error(
    points: FloatArray,
    anchor: ArrayLike,
    rms_mm: float,
    *,
    axis: ArrayLike | None = None,
    period_deg: float = CABLE_RIPPLE_PERIOD_DEG,
    phases: tuple[float, float] = (0.0, 0.0),
) -> FloatArray:
    """A smooth reading error that depends on the direction the cable leaves the sensor in.

    Where the cable leaves a draw-wire sensor it runs through a guide (an eyelet or a small
    pulley); how it bends, rubs and wraps there depends on the exit direction. This stands in for
    such effects with a ripple over the two exit angles of :func:`cable_exit_angles`,
    ``sin(2 pi a / P + phi_a) * sin(2 pi b / P + phi_b)``, scaled so that its RMS over ``points``
    is ``rms_mm``. It is a test case, not a model of a particular sensor. With a period ``P`` of a
    few degrees it has several bumps over the 10-20 degrees of directions a small campaign covers:
    an error nonlinear in the cable direction ``u``, which neither an anchor shift (which changes
    the reading linearly in ``u``) nor a change of link lengths can follow. It does not depend on
    the distance along the cable.

    Parameters
    ----------
    points : array of shape (n_poses, 3)
        Tool points (mm, base frame).
    anchor : 3 floats
        The sensor's anchor (mm, base frame).
    rms_mm : float
        RMS of the error over ``points`` (mm, >= 0).
    axis : 3 floats, optional
        The direction the sensor points in; default the mean cable direction of ``points``
        (:func:`mean_cable_direction`), a sensor aimed at the middle of the campaign.
    period_deg : float
        Period of the ripple in each exit angle (deg).
    phases : (float, float)
        Phases ``phi_a``, ``phi_b`` (rad).

    Returns
    -------
    array of shape (n_poses,)
        Error to add to each reading (mm).
    """
    if rms_mm < 0.0 or period_deg <= 0.0:
        raise InputError(f"the unmodelled error needs rms >= 0 and period > 0, got {rms_mm}")
    p = np.asarray(points, dtype=np.float64)
    w = mean_cable_direction(p, anchor) if axis is None else axis
    sideways, upward = cable_exit_angles(p, anchor, w)
    k = 2.0 * np.pi / np.radians(period_deg)
    ripple = np.sin(k * sideways + phases[0]) * np.sin(k * upward + phases[1])
    rms = float(np.sqrt(np.mean(ripple**2)))
    if rms_mm == 0.0:
        return np.zeros(p.shape[0])
    if rms == 0.0:
        raise InputError("the cable-direction ripple vanishes at every point; change its phases")
    return np.asarray(ripple * (rms_mm / rms))


def trajectory_campaign(
    nominal: Robot,
    errors: dict[str, float],
    rng: np.random.Generator,
    n_poses: int = 1000,
    *,
    home_deg: Sequence[float] | None = None,
    spans_deg: Sequence[float | None] = TRAJECTORY_SPANS_DEG,
    noise: NoiseModel | None = None,
    unmodelled_rms_mm: float = 1.0,
    anchor: tuple[float, float, float] | None = None,
) -> SyntheticStations:
    """An ill-conditioned draw-wire campaign: one station reads a robot along a continuous path.

    The kind of data a lab records when it moves the robot slowly around one pose and samples
    the wire at a fixed rate: :func:`smooth_path` within ``home_deg +- spans_deg``, so
    consecutive tool points lie a few mm apart and the joints sweep a small region. The
    readings carry ``noise`` and a smooth error the geometric model cannot represent
    (:func:`cable_direction_error`, sensor aimed at the campaign's mean cable direction, random
    phases). Calibrating from such data is badly conditioned: a geometric fit explains part of
    the unmodelled error with physically absurd parameter values.

    Parameters
    ----------
    nominal : Robot
    errors : dict of str to float
        Parameter errors of the true robot (rad, mm), e.g. :data:`SEED_ERRORS`.
    rng : numpy.random.Generator
        Draws the path, the ripple's phases and the noise, in that order.
    n_poses : int
        Samples along the path (at least 2).
    home_deg : sequence of float, optional
        Centre of the path (deg); default :data:`ER20_TRAJECTORY_HOME_DEG` for the ER20-C10,
        the middle of the joint limits for other robots.
    spans_deg : sequence of float or None
        Half-span of each joint about ``home_deg`` (deg); None sweeps the joint's whole range,
        5% inside its limits (``home_deg`` is then ignored for that joint).
    noise : NoiseModel, optional
        Default uniform +-0.02 mm.
    unmodelled_rms_mm : float
        RMS of the unmodelled reading error over the campaign (mm); 0 for none.
    anchor : 3 floats, optional
        The station (mm, base frame); default :func:`default_anchor`.

    Returns
    -------
    SyntheticStations
        One station ``"A"``; ``true`` the geometric distances, ``unmodelled`` the smooth error,
        ``measured`` their sum plus noise; ``description`` the path and the error.
    """
    if home_deg is None:
        home_deg = (
            ER20_TRAJECTORY_HOME_DEG
            if nominal.name == "er20_c10"
            else tuple(np.degrees(0.5 * (nominal.q_min + nominal.q_max)))
        )
    if unmodelled_rms_mm < 0.0:
        raise InputError(f"the unmodelled error's RMS must be >= 0 mm, got {unmodelled_rms_mm}")
    lower, upper = _trajectory_box(nominal, home_deg, spans_deg)
    q = smooth_path(rng, n_poses, lower, upper)
    true_robot = nominal.with_errors(errors)
    sensor = PointDistance(anchor if anchor is not None else default_anchor(nominal))
    points = tool_points(true_robot, q)
    true = sensor.predict(points)
    axis = mean_cable_direction(points, sensor.anchor)
    phases = (float(rng.uniform(0.0, 2.0 * np.pi)), float(rng.uniform(0.0, 2.0 * np.pi)))
    unmodelled = cable_direction_error(
        points, sensor.anchor, unmodelled_rms_mm, axis=axis, phases=phases
    )
    noise = noise or NoiseModel("uniform", 0.02)
    measured = true + unmodelled + noise.sample(rng, n_poses)
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    description = _trajectory_description(
        n_poses, home_deg, spans_deg, lower, upper, float(np.median(step)), unmodelled_rms_mm,
        phases, axis,
    )  # fmt: skip
    return SyntheticStations(
        true_robot, (sensor,), ("A",), q, np.zeros(n_poses, dtype=np.intp), measured, true,
        unmodelled, description,
    )  # fmt: skip


def _trajectory_box(
    nominal: Robot, home_deg: Sequence[float], spans_deg: Sequence[float | None]
) -> tuple[FloatArray, FloatArray]:
    """Per-joint bounds (rad) of ``home_deg +- spans_deg`` (a span of None: the joint's range,
    5% inside its limits); the box must lie within the limits."""
    n = nominal.n_joints
    if len(home_deg) != n or len(spans_deg) != n:
        raise InputError(
            f"{nominal.name} has {n} joints: home_deg and spans_deg need {n} values each, "
            f"got {len(home_deg)} and {len(spans_deg)}"
        )
    width = nominal.q_max - nominal.q_min
    lower = np.empty(n)
    upper = np.empty(n)
    for j, (h, s) in enumerate(zip(home_deg, spans_deg, strict=True)):
        if s is None:
            lower[j] = nominal.q_min[j] + 0.05 * width[j]
            upper[j] = nominal.q_max[j] - 0.05 * width[j]
            continue
        if s < 0.0:
            raise InputError(f"joint {j + 1}: span must be >= 0 deg, got {s}")
        lower[j], upper[j] = np.radians(h - s), np.radians(h + s)
        if lower[j] < nominal.q_min[j] or upper[j] > nominal.q_max[j]:
            lo, hi = np.degrees(nominal.q_min[j]), np.degrees(nominal.q_max[j])
            raise InputError(
                f"joint {j + 1}: home {h:g} +- {s:g} deg leaves the limits [{lo:g}, {hi:g}] deg"
            )
    return lower, upper


def _trajectory_description(
    n_poses: int,
    home_deg: Sequence[float],
    spans_deg: Sequence[float | None],
    lower: FloatArray,
    upper: FloatArray,
    median_step: float,
    unmodelled_rms_mm: float,
    phases: tuple[float, float],
    axis: FloatArray,
) -> dict[str, Any]:
    """What ``truth.json`` says about the path and the unmodelled error."""
    return {
        "path": {
            "kind": "trajectory",
            "poses": n_poses,
            "home_deg": [float(h) for h in home_deg],
            "spans_deg": [None if s is None else float(s) for s in spans_deg],
            "ranges_deg": np.degrees(np.stack([lower, upper], axis=1)).round(6).tolist(),
            "median_step_mm": median_step,
            "shape": "per joint a sum of 3 sinusoids of 0.5 to 4 cycles over the path, random "
            "phases, scaled to the joint's range",
        },
        "unmodelled": {
            "kind": "cable_direction",
            "rms_mm": float(unmodelled_rms_mm),
            "period_deg": CABLE_RIPPLE_PERIOD_DEG,
            "phases_deg": [float(np.degrees(v)) for v in phases],
            "sensor_axis": [float(v) for v in axis],
            "shape": "sin(2 pi a / period + phase_a) * sin(2 pi b / period + phase_b) over the "
            "cable's exit angles a (sideways) and b (upward) from the sensor axis, scaled to "
            "rms_mm over the campaign",
        },
    }
