"""Measurement models: what an instrument reads for a given tool point and its own parameters."""

from robcal.measurements.point_distance import (
    DistanceStations,
    PointDistance,
    fit_anchor,
    fit_anchor_and_offset,
)

__all__ = ["DistanceStations", "PointDistance", "fit_anchor", "fit_anchor_and_offset"]
