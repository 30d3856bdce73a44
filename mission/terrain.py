"""Terrain under the legs: the survey that tells the planner how each leg clears the ground, and the
straight-leg test the mission check applies to every leg it sends.

A leg between two working points is a straight line in 3-D (as PX4 flies it). `survey` samples the DEM
under each leg a plan may fly (each tower's nearest towers, and its nearest hangars within the battery's
reach): a leg that keeps the terrain clearance flies straight; one that does not gets a via point over
the ground where it is lowest under the floor (clearance over the ground there), and each of its two
parts is surveyed again the same way, until every part clears: the path follows the terrain as a pilot
would fly over a ridge, every via point the clearance over the ground beneath it. Where the DEM does
not cover a leg, or a working point itself is below the floor or above the height limit over the
ground, the leg is left out and the planner does not fly it. The survey keeps `MARGIN_M` beyond the
clearance and under the height limit, so that the check, sampling the same parts (from either end),
passes too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from scipy.spatial import cKDTree

from mission.geodesy import bearing_deg, distance_m, offset
from planner.flight import Flight
from planner.model import Instance
from planner.terrain import leg_key

MARGIN_M = 1.0
MAX_DEPTH = 6
"""At most 2**6 - 1 via points on one leg."""
TOWER_NEIGHBOURS = 16
HANGAR_CANDIDATES = 12
"""The planner's own hangar candidates per tower (`planner.kernel.KernelData.of`)."""


class GroundProfile(Protocol):
    """Ground elevations (AMSL) sampled along a straight leg, both ends included, finely enough to see
    every crest (`app.dem.Dem`); `ValueError` where it has no data."""

    def profile(self, lat1: float, lon1: float, lat2: float, lon2: float) -> np.ndarray: ...


def straight_gap(ground: np.ndarray, z1: float, z2: float) -> tuple[float, int]:
    """The least height over `ground` of a straight leg from altitude z1 to z2 over those samples, and
    the sample where it is least."""
    flown = np.linspace(z1, z2, len(ground))
    gap = flown - ground
    worst = int(np.argmin(gap))
    return float(gap[worst]), worst


def approach(lat: float, lon: float, flight: Flight) -> tuple[float, float]:
    """Where the UAV holds to inspect a tower at (lat, lon): `standoff_m` from it on
    `standoff_bearing_deg`."""
    return (
        offset(lat, lon, flight.standoff_bearing_deg, flight.standoff_m)
        if flight.standoff_m > 0
        else (lat, lon)
    )


def candidate_legs(instance: Instance) -> list[tuple[int, int]]:
    """The legs a plan may fly, by `leg_key`: each tower to its nearest towers, and to its nearest
    hangars no farther than the battery flies with the wind behind it."""
    n, m = instance.num_towers, instance.num_hangars
    xy = np.asarray(instance.xy)
    legs: set[tuple[int, int]] = set()
    if n > 1:
        k = min(TOWER_NEIGHBOURS, n - 1) + 1
        _, idx = cKDTree(xy[:n]).query(xy[:n], k=k)
        for p, row in enumerate(np.asarray(idx).reshape(n, k).tolist()):
            legs.update(leg_key(p, q) for q in row if q != p)
    reach = instance.fastest_mps * instance.uav.usable_s
    k = min(HANGAR_CANDIDATES, m)
    dist, idx = cKDTree(xy[n:]).query(xy[:n], k=k)
    dist, idx = np.reshape(dist, (n, k)), np.reshape(idx, (n, k))
    for t, h in zip(*np.nonzero(dist <= reach), strict=True):
        legs.add(leg_key(int(t), n + int(idx[t, h])))
    return sorted(legs)


Point = tuple[float, float, float]
"""(lat, lon, altitude AMSL)"""


def _path(ground: GroundProfile, a: Point, b: Point, floor_m: float, depth: int) -> list[Point] | None:
    """Via points from a to b that keep `floor_m` over the ground (within half the margin), or None."""
    profile = ground.profile(a[0], a[1], b[0], b[1])
    gap, k = straight_gap(profile, a[2], b[2])
    if floor_m - gap <= MARGIN_M / 2:
        return []
    if depth == 0 or k in (0, len(profile) - 1):
        return None
    length = distance_m(a[0], a[1], b[0], b[1]) * k / (len(profile) - 1)
    lat, lon = offset(a[0], a[1], bearing_deg(a[0], a[1], b[0], b[1]), length)
    via = (round(lat, 7), round(lon, 7), math.ceil((float(profile[k]) + floor_m) * 10) / 10)
    left = _path(ground, a, via, floor_m, depth - 1)
    right = _path(ground, via, b, floor_m, depth - 1)
    return None if left is None or right is None else [*left, via, *right]


def path_over(ground: GroundProfile, a: Point, b: Point, clearance_m: float) -> list[Point] | None:
    """Via points from a to b that keep `clearance_m` over the ground, as the survey raises its legs;
    None where no such path was found (or off the DEM)."""
    try:
        return _path(ground, a, b, clearance_m + MARGIN_M, MAX_DEPTH)
    except ValueError:
        return None


def survey(
    instance: Instance,
    lat_lon: np.ndarray,
    ground: GroundProfile,
    *,
    clearance_m: float,
    max_height_m: float,
) -> list[list[Any]]:
    """The candidate legs of `instance` (nodes at `lat_lon`, degrees, one row a node) over `ground`, as
    the instance contract's `terrain.legs`: `[from, to, via]`, via null where the straight leg keeps
    `clearance_m` over the ground, else the via points `[lat, lon, altitude]` from `from` to `to`; legs
    that cannot be flown are left out, and so is every leg of a working point more than `max_height_m`
    over the ground beneath it (a tall tower's inspection point over a steep slope)."""
    if instance.flight is None:
        raise ValueError("a terrain survey needs the instance's flight model")
    n, flight, z, ident = instance.num_towers, instance.flight, instance.z, instance.node_id
    points: list[Point] = []
    for k, (lat, lon) in enumerate(lat_lon.tolist()):
        here = approach(lat, lon, flight) if k < n else (lat, lon)
        points.append((here[0], here[1], float(z[k])))
    too_high = set()
    for k, (lat, lon, alt) in enumerate(points):
        try:
            if alt - float(ground.profile(lat, lon, lat, lon)[0]) > max_height_m - MARGIN_M:
                too_high.add(k)
        except ValueError:
            too_high.add(k)  # off the DEM
    legs: list[list[Any]] = []
    for p, q in candidate_legs(instance):
        if p in too_high or q in too_high:
            continue
        via = path_over(ground, points[p], points[q], clearance_m)
        if via is not None:
            legs.append([ident(p), ident(q), [list(v) for v in via] or None])
    return legs


def leg_via(legs: Mapping[tuple[str, str], Sequence[Point]], a: str, b: str) -> Sequence[Point]:
    """The via points flown from node a to node b in a plan's surveyed `legs` (keyed by the two ids in
    sorted order, flown from the first): none where the leg flies straight or was not surveyed."""
    if a <= b:
        return legs.get((a, b), ())
    return tuple(reversed(legs.get((b, a), ())))
