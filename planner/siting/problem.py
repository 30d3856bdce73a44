"""The siting problem: towers (local metres, kept in WGS84 too when given so), UAV, hangar rules; and
the planner instance for a chosen set of hangars, restricted to the towers those hangars can reach."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.geo import centroid, to_local, to_wgs84
from planner.model import UAV, Instance
from planner.schema import parse_instance, uav_to_dict


class SitingError(ValueError):
    """A siting request that cannot be met (k too large, no candidate reaches a tower, ...)."""


@dataclass(frozen=True)
class SitingProblem:
    """Towers to serve: ids, positions (x east, y north, metres), risk, inspection time; the UAV; the
    departures allowed per hangar (None = unlimited); `lat_lon` and `origin_lat_lon` for WGS84 input."""

    name: str
    tower_ids: tuple[str, ...]
    xy: np.ndarray
    risk: np.ndarray
    inspect_s: np.ndarray
    uav: UAV
    max_departures: int | None = None
    lat_lon: np.ndarray | None = None
    origin_lat_lon: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        n = len(self.tower_ids)
        if n == 0:
            raise SitingError("no towers to site hangars for")
        if self.xy.shape != (n, 2) or self.risk.shape != (n,) or self.inspect_s.shape != (n,):
            raise ValueError("xy, risk and inspect_s need one row per tower")
        if (self.lat_lon is None) != (self.origin_lat_lon is None):
            raise ValueError("lat_lon and origin_lat_lon go together")

    @property
    def num_towers(self) -> int:
        return len(self.tower_ids)

    def reachable(self, sites_xy: np.ndarray) -> np.ndarray:
        """(n, s) bool: site j can serve tower i within one battery (the planner's own criterion)."""
        return reachable(self.xy, self.inspect_s, sites_xy, self.uav)

    def instance_dict(self, hangars_xy: np.ndarray, towers: np.ndarray | None = None) -> dict[str, Any]:
        """Instance JSON (DESIGN.md contract) with hangars H1..Hk at `hangars_xy` and the given towers
        (all by default); WGS84 when the towers came in WGS84. The start is the hangar nearest the first
        tower kept."""
        hxy = np.asarray(hangars_xy, dtype=float).reshape(-1, 2)
        keep = np.arange(self.num_towers) if towers is None else np.asarray(towers, dtype=np.int64)
        if len(keep) == 0:
            raise SitingError("no tower left to plan")
        start = int(np.argmin(np.linalg.norm(hxy - self.xy[keep[0]], axis=1)))
        hangar_ids = [f"H{j + 1}" for j in range(len(hxy))]
        uav = uav_to_dict(self.uav)
        towers_out = []
        hangars_out: list[dict[str, Any]] = []
        if self.lat_lon is None:
            for i in keep:
                towers_out.append(
                    {"id": self.tower_ids[i], "x": float(self.xy[i, 0]), "y": float(self.xy[i, 1])}
                )
            hangars_out = [
                {"id": h, "x": float(p[0]), "y": float(p[1])} for h, p in zip(hangar_ids, hxy, strict=True)
            ]
        else:
            assert self.origin_lat_lon is not None
            for i in keep:
                towers_out.append(
                    {
                        "id": self.tower_ids[i],
                        "lat": float(self.lat_lon[i, 0]),
                        "lon": float(self.lat_lon[i, 1]),
                    }
                )
            geo = to_wgs84(hxy, self.origin_lat_lon)
            hangars_out = [
                {"id": h, "lat": float(p[0]), "lon": float(p[1])}
                for h, p in zip(hangar_ids, geo, strict=True)
            ]
        for t, i in zip(towers_out, keep, strict=True):
            t["risk"] = float(self.risk[i])
            t["inspect_s"] = float(self.inspect_s[i])
        if self.max_departures is not None:
            for h in hangars_out:
                h["max_departures"] = self.max_departures
        return {
            "name": self.name,
            "crs": "local" if self.lat_lon is None else "wgs84",
            "towers": towers_out,
            "hangars": hangars_out,
            "uav": uav,
            "start_hangar": hangar_ids[start],
        }

    def served_instance(self, hangars_xy: np.ndarray) -> tuple[Instance | None, np.ndarray]:
        """The planner instance of the towers these hangars can reach (None if none), and the indices of
        the towers out of reach.

        For WGS84 input the planner projects about the centroid of the towers and hangars it is given, so
        reach is judged in that very frame (dropping towers moves it; repeat until stable)."""
        hxy = np.asarray(hangars_xy, dtype=float).reshape(-1, 2)
        keep = np.arange(self.num_towers)
        while len(keep):
            if self.lat_lon is None:
                towers_xy, sites_xy = self.xy[keep], hxy
            else:
                assert self.origin_lat_lon is not None
                geo = np.vstack([self.lat_lon[keep], to_wgs84(hxy, self.origin_lat_lon)])
                pts = to_local(geo[:, 0], geo[:, 1], centroid(geo[:, 0], geo[:, 1]))
                towers_xy, sites_xy = pts[: len(keep)], pts[len(keep) :]
            ok = reachable(towers_xy, self.inspect_s[keep], sites_xy, self.uav).any(axis=1)
            if ok.all():
                break
            keep = keep[ok]
        out = np.setdiff1d(np.arange(self.num_towers), keep)
        if not len(keep):
            return None, out
        return parse_instance(self.instance_dict(hxy, keep)), out


def reachable(towers_xy: np.ndarray, inspect_s: np.ndarray, sites_xy: np.ndarray, uav: UAV) -> np.ndarray:
    """(n, s) bool: a sortie from site j to tower i and back fits one battery (the planner's criterion)."""
    d = np.linalg.norm(np.asarray(towers_xy)[:, None, :] - np.asarray(sites_xy, float)[None, :, :], axis=2)
    need = 2 * d / uav.cruise_speed_mps + np.asarray(inspect_s)[:, None] + uav.fixed_s
    return np.asarray(need <= uav.usable_s + 1e-9)
