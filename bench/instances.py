"""Benchmark instances: paper20, the real Santivañez–Palca line (© OpenStreetMap contributors, ODbL),
and synthetic corridors; hangars generated along the line, risk synthetic. Shared by the benchmarks."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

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
