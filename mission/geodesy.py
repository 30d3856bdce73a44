"""Distances, bearings and offsets on the WGS84 ellipsoid (pyproj's geodesic), in metres and degrees."""

from __future__ import annotations

from pyproj import Geod

_GEOD = Geod(ellps="WGS84")


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Ground distance between two points."""
    return float(_GEOD.inv(lon1, lat1, lon2, lat2)[2])


def bearing_deg(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Initial bearing from the first point to the second, clockwise from north."""
    return float(_GEOD.inv(lon1, lat1, lon2, lat2)[0])


def offset(lat: float, lon: float, bearing: float, distance: float) -> tuple[float, float]:
    """The point `distance` metres from (lat, lon) along `bearing` degrees."""
    lon2, lat2, _ = _GEOD.fwd(lon, lat, bearing, distance)
    return float(lat2), float(lon2)
