"""Measurement models: what an instrument reads for a given tool point and its own parameters."""

from robcal.measurements.fixed_point import FixedPoints
from robcal.measurements.plane import Planes, fit_planes
from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
    fit_anchor,
    fit_anchor_and_offset,
)
from robcal.measurements.position import Position, fit_instrument

__all__ = [
    "DistanceStations",
    "FixedPoints",
    "Planes",
    "PointDistance",
    "Position",
    "fit_anchor",
    "fit_anchor_and_offset",
    "fit_instrument",
    "fit_planes",
]
