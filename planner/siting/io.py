"""The file edge of hangar siting: towers from a planner instance JSON (its hangars, if any, are replaced)
or from a line CSV, and candidate sites from a CSV. `parse_*` take decoded data or text, `read_*` a path.

Line CSV: a header with an id column (`id`, `tower_id` or `seq`), `lat,lon` (WGS84 degrees) or `x,y`
(local metres), and optionally `risk` and `inspect_s`. A line CSV carries no UAV, so the paper's is used
(section II: 20 m/s, 38 min endurance, 20 % reserve, 6 min per tower) unless another is given.
Candidate CSV: `id` and `lat,lon` or `x,y`.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from planner.geo import centroid, to_local
from planner.model import UAV
from planner.schema import HangarIn, InstanceError, TowerIn, UAVIn, _describe, relation_problems
from planner.siting.problem import SitingProblem

PAPER_UAV: dict[str, float] = {"cruise_speed_mps": 20.0, "endurance_s": 38 * 60.0, "reserve_fraction": 0.2}
PAPER_INSPECT_S = 360.0
PAPER_MAX_DEPARTURES = 4


class _SitingIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = "instance"
    crs: Literal["local", "wgs84"] = "local"
    towers: list[TowerIn] = Field(min_length=1)
    hangars: list[HangarIn] = Field(default_factory=list)
    uav: UAVIn
    start_hangar: str | None = None


def parse_siting(data: Any) -> SitingProblem:
    """Towers and UAV of an instance-shaped JSON (hangars optional). Departures per hangar are kept when
    all given hangars agree on them. Raises `InstanceError` naming each bad item."""
    related = relation_problems(data, towers_only=True)
    try:
        spec = _SitingIn.model_validate(data)
    except ValidationError as exc:
        raise InstanceError([*(_describe(e, data) for e in exc.errors()), *related]) from None
    if related:
        raise InstanceError(related)
    ids = [t.id for t in spec.towers]
    departures = {h.max_departures for h in spec.hangars}
    u = spec.uav
    uav = UAV(
        u.cruise_speed_mps,
        u.endurance_s,
        u.reserve_fraction,
        u.takeoff_s,
        u.landing_s,
        u.max_towers_per_sortie,
    )
    lat_lon = origin = None
    if spec.crs == "local":
        xy = np.array([[t.x, t.y] for t in spec.towers], dtype=float)
    else:
        lat_lon = np.array([[t.lat, t.lon] for t in spec.towers], dtype=float)
        origin = centroid(lat_lon[:, 0], lat_lon[:, 1])
        xy = to_local(lat_lon[:, 0], lat_lon[:, 1], origin)
    return SitingProblem(
        name=spec.name,
        tower_ids=tuple(ids),
        xy=xy,
        risk=np.array([t.risk for t in spec.towers], dtype=float),
        inspect_s=np.array([t.inspect_s for t in spec.towers], dtype=float),
        uav=uav,
        max_departures=departures.pop() if len(departures) == 1 else None,
        lat_lon=lat_lon,
        origin_lat_lon=origin,
    )


def _rows(text: str, name: str) -> tuple[list[str], list[dict[str, str]]]:
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in reader.fieldnames or []]
    if not header:
        raise InstanceError([f"{name}: empty file"])
    reader.fieldnames = header
    return header, list(reader)


def _coords(header: list[str], name: str) -> tuple[str, str]:
    if {"lat", "lon"} <= set(header):
        return "lat", "lon"
    if {"x", "y"} <= set(header):
        return "x", "y"
    raise InstanceError([f"{name}: needs columns lat,lon or x,y; has {','.join(header)}"])


def parse_line_csv(
    text: str,
    *,
    name: str = "line",
    default_risk: float | None = None,
    uav: Mapping[str, float] | None = None,
    inspect_s: float = PAPER_INSPECT_S,
) -> SitingProblem:
    """Towers of a line CSV; towers without a `risk` cell take `default_risk` (an error if None)."""
    header, rows = _rows(text, name)
    a, b = _coords(header, name)
    id_col = next((c for c in ("id", "tower_id", "seq") if c in header), None)
    if id_col is None:
        raise InstanceError([f"{name}: needs an id column (id, tower_id or seq)"])
    towers = []
    problems = []
    for r, row in enumerate(rows, 2):
        risk: Any = row.get("risk") or default_risk
        if risk is None:
            problems.append(f"{name}: row {r}: no risk value, and no default risk was given")
        tower = {
            "id": row[id_col],
            a: row[a],
            b: row[b],
            "risk": risk,
            "inspect_s": row.get("inspect_s") or inspect_s,
        }
        towers.append(tower)
    if problems:
        raise InstanceError(
            problems[:20] + ([f"... and {len(problems) - 20} more"] if len(problems) > 20 else [])
        )
    crs = "wgs84" if a == "lat" else "local"
    return parse_siting({"name": name, "crs": crs, "towers": towers, "uav": dict(uav or PAPER_UAV)})


def read_siting(path: str | Path, *, default_risk: float | None = None) -> SitingProblem:
    """A siting problem from an instance JSON file or a line CSV file (by extension)."""
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    if p.suffix.lower() == ".csv":
        return parse_line_csv(text, name=p.stem, default_risk=default_risk)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError([f"{path}: not valid JSON: {exc}"]) from None
    return parse_siting(data)


def parse_candidates(
    text: str, problem: SitingProblem, name: str = "candidates"
) -> tuple[list[str], np.ndarray]:
    """Candidate site ids and positions in the problem's local frame."""
    header, rows = _rows(text, name)
    a, b = _coords(header, name)
    if "id" not in header:
        raise InstanceError([f"{name}: needs an id column"])
    if not rows:
        raise InstanceError([f"{name}: no candidate sites"])
    try:
        vals = np.array([[float(r[a]), float(r[b])] for r in rows])
    except (TypeError, ValueError) as exc:
        raise InstanceError([f"{name}: coordinates must be numbers ({exc})"]) from None
    if not np.isfinite(vals).all():
        raise InstanceError([f"{name}: coordinates must be finite"])
    ids = [r["id"] for r in rows]
    if len(set(ids)) != len(ids):
        raise InstanceError([f"{name}: duplicate candidate ids"])
    if a == "x":
        if problem.lat_lon is not None:
            raise InstanceError([f"{name}: candidates in x,y but the towers are in lat,lon"])
        return ids, vals
    if problem.origin_lat_lon is None:
        raise InstanceError([f"{name}: candidates in lat,lon but the towers are in local x,y"])
    return ids, to_local(vals[:, 0], vals[:, 1], problem.origin_lat_lon)


def read_candidates(path: str | Path, problem: SitingProblem) -> tuple[list[str], np.ndarray]:
    return parse_candidates(Path(path).read_text(encoding="utf-8"), problem, str(path))
