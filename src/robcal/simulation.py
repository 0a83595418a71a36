"""Simulated calibration scenarios: a true robot, sampled poses, noisy distance readings.

The seed's scenario (its Section 4): the true ER20-C10 is the nominal model plus the Table 2
errors; 100 configurations are drawn uniformly in the seed's joint ranges; the first 50 identify,
the last 50 validate; each distance carries bounded uniform noise of +-0.02 mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robcal.errors import InputError
from robcal.kinematics import tool_points
from robcal.measurements.point_distance import PointDistance
from robcal.robot import Robot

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
    """

    true_robot: Robot
    sensors: tuple[PointDistance, ...]
    labels: tuple[str, ...]
    q: FloatArray
    station: NDArray[np.intp]
    measured: FloatArray
    true: FloatArray


def simulate_stations(
    nominal: Robot,
    errors: dict[str, float],
    n_poses: int,
    rng: np.random.Generator,
    n_stations: int = 1,
    noise: NoiseModel | None = None,
    offsets: tuple[float, ...] | None = None,
    joint_ranges: FloatArray | None = None,
) -> SyntheticStations:
    """Poses uniform in ``joint_ranges`` (default: the limits, 5% inside), read by stations placed
    around :func:`default_anchor` and turned by 120 deg about z from one to the next."""
    true_robot = nominal.with_errors(errors)
    if joint_ranges is None:
        span = nominal.q_max - nominal.q_min
        joint_ranges = np.stack([nominal.q_min + 0.05 * span, nominal.q_max - 0.05 * span], axis=1)
    q = sample_configurations(rng, joint_ranges, n_poses)
    base = np.array(default_anchor(nominal))
    labels = tuple(chr(ord("A") + k) for k in range(n_stations))
    sensors = []
    for k in range(n_stations):
        c, s = np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3)
        a = (c * base[0] - s * base[1], s * base[0] + c * base[1], base[2])
        off = offsets[k] if offsets is not None else 0.0
        sensors.append(PointDistance((float(a[0]), float(a[1]), float(a[2])), offset=off))
    station = np.arange(n_poses, dtype=np.intp) % n_stations
    points = tool_points(true_robot, q)
    true = np.empty(n_poses)
    for k, sensor in enumerate(sensors):
        rows = station == k
        true[rows] = sensor.predict(points[rows])
    measured = true + (noise or NoiseModel("uniform", 0.02)).sample(rng, n_poses)
    return SyntheticStations(true_robot, tuple(sensors), labels, q, station, measured, true)
