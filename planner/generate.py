"""Instances for benchmarks and demos: a line's towers with hangars placed along it, and a synthetic
corridor generator for lines of any length. Risk values here are synthetic and labelled so."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.geo import centroid, to_local

PAPER_UAV: dict[str, Any] = {"cruise_speed_mps": 20.0, "endurance_s": 2280.0, "reserve_fraction": 0.2}


def corridor(num_towers: int, rng: np.random.Generator, spacing_m: float = 400.0) -> np.ndarray:
    """Tower positions (metres) of a synthetic line: a smooth random walk with jittered spans."""
    heading = np.cumsum(rng.normal(0.0, 0.08, num_towers))
    spans = spacing_m * rng.uniform(0.75, 1.25, num_towers)
    steps = np.column_stack([np.cos(heading), np.sin(heading)]) * spans[:, None]
    return np.cumsum(steps, axis=0) - steps[0]


def hangars_along(xy: np.ndarray, every: int, offset_m: float = 150.0) -> np.ndarray:
    """One hangar beside every `every`-th tower (and beside the last), `offset_m` off the line."""
    idx = sorted({*range(every // 2, len(xy), every), len(xy) - 1})
    out = []
    for i in idx:
        j = min(i + 1, len(xy) - 1)
        k = max(i - 1, 0)
        direction = xy[j] - xy[k]
        normal = np.array([-direction[1], direction[0]]) / max(float(np.hypot(*direction)), 1e-9)
        out.append(xy[i] + offset_m * normal)
    return np.array(out)


def synthetic_risk(num_towers: int, rng: np.random.Generator) -> np.ndarray:
    """Synthetic P_H in (0, 1): a few risky stretches on a low background (labelled synthetic)."""
    base = rng.beta(2.0, 5.0, num_towers)
    hot = np.convolve(rng.random(num_towers) < 0.03, np.ones(9))[4 : 4 + num_towers] > 0  # 9-tower stretches
    return np.clip(np.where(hot, 0.5 + 0.5 * base, base), 0.01, 0.99)


def line_instance(
    name: str,
    xy: np.ndarray,
    hangars_xy: np.ndarray,
    risk: np.ndarray,
    uav: dict[str, Any] | None = None,
    inspect_s: float = 360.0,
) -> dict[str, Any]:
    """An instance in the JSON contract (local metres), starting at the first hangar."""
    return {
        "name": name,
        "crs": "local",
        "towers": [
            {"id": str(i), "x": float(x), "y": float(y), "risk": float(r), "inspect_s": inspect_s}
            for i, ((x, y), r) in enumerate(zip(xy, risk, strict=True))
        ],
        "hangars": [{"id": f"H{j}", "x": float(x), "y": float(y)} for j, (x, y) in enumerate(hangars_xy)],
        "uav": dict(uav or PAPER_UAV),
        "start_hangar": "H0",
    }


def lat_lon_to_xy(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """Project a real line's coordinates to local metres around its centroid."""
    return to_local(lat, lon, centroid(lat, lon))
