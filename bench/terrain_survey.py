"""A line over real ridges: the SRTM tile of the southern Sierra Nevada, surveyed, planned and checked.

A straight line of `--towers` towers 350 m apart runs east across `../shared/data/dem/N36W119.hgt`
(from 36.55 N, 118.95 W: foothills to the high range; 240 towers reach the tile's east edge), with a
hangar every `--hangar-every` towers 200 m north of the line. Every tower and hangar takes its ground
from the tile; the legs are surveyed (`mission.terrain.survey`), the plan searched for `--time-limit`
seconds, and every sortie's mission built and checked against the DEM (`mission.checks`, 20 m over
the ground along every leg). Prints the survey's size and time, how many legs were raised over the
ground or left out, the plan, and the checks' outcome.

    .venv/bin/python bench/terrain_survey.py --towers 240 --time-limit 20
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from app.dem import Dem
from mission.build import build_plan
from mission.checks import Limits, check_mission
from mission.items import Waypoint
from mission.plan import from_evaluation
from mission.terrain import candidate_legs, survey
from planner import Weights, evaluate, parse_instance
from planner.flight import Flight
from planner.solve import Stop, solve

TILE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "dem" / "N36W119.hgt"
START = (36.55, -118.95)


def line(dem: Dem, towers: int, hangar_every: int) -> dict[str, Any]:
    per_deg = 111_320 * math.cos(math.radians(START[0]))
    lon = START[1] + np.arange(towers) * 350 / per_deg
    lat = np.full(towers, START[0])
    ground = dem.elevations(lat, lon)
    spots = list(range(0, towers, hangar_every))
    h_lat, h_lon = np.full(len(spots), START[0] + 200 / 111_320), lon[spots]
    pads = dem.elevations(h_lat, h_lon)
    return {
        "name": "sierra",
        "crs": "wgs84",
        "towers": [
            {"id": str(k), "lat": float(lat[k]), "lon": float(lon[k]), "risk": 0.5, "inspect_s": 60.0}
            | {"ground_elevation_m": float(ground[k]), "height_m": 40.0}
            for k in range(towers)
        ],
        "hangars": [
            {"id": f"H{j}", "lat": float(h_lat[j]), "lon": float(h_lon[j]), "elevation_m": float(pads[j])}
            for j in range(len(spots))
        ],
        "uav": {"cruise_speed_mps": 10.0, "endurance_s": 1800.0, "reserve_fraction": 0.2},
        "start_hangar": "H0",
        "flight": asdict(Flight(climb_mps=5.0, descent_mps=3.0)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--towers", type=int, default=240)
    parser.add_argument("--hangar-every", type=int, default=15)
    parser.add_argument("--time-limit", type=float, default=20.0)
    args = parser.parse_args()
    dem = Dem.from_files([TILE])
    data = line(dem, args.towers, args.hangar_every)
    instance = parse_instance(data)
    lat_lon = np.array([[p["lat"], p["lon"]] for p in (*data["towers"], *data["hangars"])])
    limits = Limits(terrain=dem)
    began = time.perf_counter()
    legs = survey(
        instance, lat_lon, dem, clearance_m=limits.terrain_clearance_m, max_height_m=limits.max_height_m
    )
    survey_s = time.perf_counter() - began
    raised = [via for _, _, via in legs if via]
    candidates = len(candidate_legs(instance))
    ground = [t["ground_elevation_m"] for t in data["towers"]]
    print(
        f"{args.towers} towers ({min(ground):.0f}-{max(ground):.0f} m), {len(data['hangars'])} hangars; "
        f"survey {survey_s:.1f} s (samples every {dem.spacing_m:.1f} m): {candidates} legs, "
        f"{len(raised)} raised ({sum(map(len, raised))} via points), {candidates - len(legs)} left out"
    )
    surveyed = parse_instance({**data, "terrain": {"legs": legs}})
    plan = solve(surveyed, Weights(0.5, 0.5), Stop(time_limit_s=args.time_limit), seed=0)
    if plan.evaluation is None or not plan.feasible:
        print("no feasible plan:", plan.evaluation.violations[:3] if plan.evaluation else "no route")
        return
    evaluation = evaluate(surveyed, plan.evaluation.route, Weights(0.5, 0.5))
    flyable = from_evaluation(surveyed, evaluation)
    missions = build_plan(flyable)
    base = [2 * len(s.towers) + 1 for s in flyable.sorties]
    over = sum(sum(isinstance(i, Waypoint) for i in m.items) > b for m, b in zip(missions, base, strict=True))
    began = time.perf_counter()
    failed = [m.number for m in missions if check_mission(m, flyable, limits)]
    check_s = time.perf_counter() - began
    print(
        f"plan: {len(missions)} sorties, {evaluation.distance_m / 1000:.1f} km, {over} flying via points; "
        f"checks with the DEM {check_s:.1f} s: {len(missions) - len(failed)} pass, "
        f"{len(failed)} fail {failed[:5]}"
    )


if __name__ == "__main__":
    main()
