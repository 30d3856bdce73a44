"""Terrain over the legs: which legs were surveyed against a DEM, and the path each flies.

The planner knows no raster: whoever has one (`mission.terrain.survey`) samples the ground under the
legs a plan may fly and hands the planner the outcome as plain data. A surveyed leg either clears the
ground flown straight between its two working points (no via points), or flies through via points that
keep it over the ground, each part a straight 3-D leg. The flight model prices each part
(`planner.flight.leg_s`) and the mission builder flies the via points as waypoints, so both sides agree.
A leg the survey left out (too long to fly, off the DEM, or ending too low over the ground) is not
flown at all: the kernels price it `BLOCKED_S`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from planner.flight import leg_s

Via = tuple[tuple[float, float, float], ...]
"""Via points of a leg, (x, y) on the instance's plane and the altitude AMSL, in flying order."""


def leg_key(p: int, q: int) -> tuple[int, int]:
    """Legs are surveyed both ways at once: the key of the leg between nodes p and q."""
    return (p, q) if p < q else (q, p)


def path_s(fm: np.ndarray, points: Sequence[Sequence[float]]) -> float:
    """Flying through `points` (x, y, altitude), stopping at each: the sum of its parts' legs."""
    return sum(float(leg_s(fm, b[0] - a[0], b[1] - a[1], b[2] - a[2])) for a, b in itertools.pairwise(points))


@dataclass(frozen=True)
class TerrainLegs:
    """The surveyed legs by node numbers (`leg_key`): an empty `Via` where the straight leg clears the
    ground, else the via points flown from the lower-numbered node to the other (reversed back)."""

    paths: Mapping[tuple[int, int], Via]

    def via(self, p: int, q: int) -> Via:
        """The via points flown from p to q; `KeyError` when the leg was not surveyed."""
        points = self.paths[leg_key(p, q)]
        return points if p < q else points[::-1]

    def table(self, fm: np.ndarray, wxy: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The kernels' form: row p lists (q, time of the leg from p to q) for each leg surveyed from
        node p, padded with q = -1."""
        rows: list[list[tuple[int, float]]] = [[] for _ in range(len(z))]
        for (p, q), via in self.paths.items():
            points = [(wxy[p, 0], wxy[p, 1], z[p]), *via, (wxy[q, 0], wxy[q, 1], z[q])]
            rows[p].append((q, path_s(fm, points)))
            rows[q].append((p, path_s(fm, points[::-1])))
        width = max((len(r) for r in rows), default=0)
        out = np.full((len(z), width, 2), -1.0)
        for p, row in enumerate(rows):
            if row:
                out[p, : len(row)] = sorted(row)
        return out
