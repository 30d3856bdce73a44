"""Benchmark instances: paper20, the real Santivañez–Palca line (© OpenStreetMap contributors, ODbL),
and synthetic corridors; hangars generated along the line, risk synthetic. Shared by the benchmarks."""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from planner.flight import Flight
from planner.generate import corridor, hangars_along, lat_lon_to_xy, line_instance, synthetic_risk

ROOT = Path(__file__).resolve().parents[1]
LINE_CSV = ROOT.parent / "shared" / "data" / "lines" / "santivanez_palca_230kv.csv"
HANGAR_EVERY = 8  # towers between generated hangars: about 3.5 km on the real line


def real_line_xy() -> np.ndarray:
    with LINE_CSV.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    lat = np.array([float(r["lat"]) for r in rows])
    lon = np.array([float(r["lon"]) for r in rows])
    return lat_lon_to_xy(lat, lon)


def with_flight(data: dict[str, Any], wind: tuple[float, float] | None = None) -> dict[str, Any]:
    """The instance flown in 3-D (`planner.flight.Flight`'s defaults): towers 40 m tall on ground that
    climbs and falls like a mountain line (3000 m, +-600 m over about 380 spans, 15 m of noise), hangars
    at their nearest tower's ground, and optionally a wind (speed, from)."""
    rng = np.random.default_rng(7)
    towers, hangars = data["towers"], data["hangars"]
    k = np.arange(len(towers))
    ground = 3000 + 600 * np.sin(k / 60) + rng.normal(0, 15, len(towers))
    txy = np.array([[t["x"], t["y"]] for t in towers])
    for t, g in zip(towers, ground, strict=True):
        t["ground_elevation_m"], t["height_m"] = float(g), 40.0
    for h in hangars:
        nearest = int(np.argmin(np.hypot(txy[:, 0] - h["x"], txy[:, 1] - h["y"])))
        h["elevation_m"] = float(ground[nearest])
    data["flight"] = asdict(Flight())
    if wind is not None:
        data["wind"] = {"speed_mps": wind[0], "from_deg": wind[1]}
    return data


def build(name: str, extra_uav: dict[str, Any] | None = None) -> dict[str, Any]:
    """Instance JSON by name: paper20, line200, line499, corridor1000, corridor2000."""
    rng = np.random.default_rng(2026)
    if name == "paper20":
        data: dict[str, Any] = json.loads((ROOT / "planner" / "instances" / "paper20.json").read_text())
    elif name.startswith("line"):
        xy = real_line_xy()[: int(name.removeprefix("line"))]
        data = line_instance(name, xy, hangars_along(xy, HANGAR_EVERY), synthetic_risk(len(xy), rng))
    elif name.startswith("corridor"):
        xy = corridor(int(name.removeprefix("corridor")), rng)
        data = line_instance(name, xy, hangars_along(xy, HANGAR_EVERY), synthetic_risk(len(xy), rng))
    else:
        raise ValueError(f"unknown benchmark instance '{name}'")
    if extra_uav:
        data["uav"].update(extra_uav)
    return data
