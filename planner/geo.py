"""Projection of WGS84 coordinates onto a local plane in metres (azimuthal equidistant at the centroid)."""

from __future__ import annotations

import numpy as np
from pyproj import CRS, Transformer


def _transformer(origin_lat: float, origin_lon: float) -> Transformer:
    local = CRS.from_proj4(f"+proj=aeqd +lat_0={origin_lat} +lon_0={origin_lon} +datum=WGS84 +units=m")
    return Transformer.from_crs(CRS.from_epsg(4326), local, always_xy=True)


def centroid(lat: np.ndarray, lon: np.ndarray) -> tuple[float, float]:
    """A projection origin in the middle of the points."""
    return float(np.mean(lat)), float(np.mean(lon))


def to_local(lat: np.ndarray, lon: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """(lat, lon) in degrees to an (N, 2) array of x east, y north in metres from `origin`."""
    x, y = _transformer(*origin).transform(np.asarray(lon, float), np.asarray(lat, float))
    return np.column_stack([x, y])


def to_wgs84(xy: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """Inverse of `to_local`: an (N, 2) array of (lat, lon) in degrees."""
    lon, lat = _transformer(*origin).transform(xy[:, 0], xy[:, 1], direction="INVERSE")
    return np.column_stack([lat, lon])
