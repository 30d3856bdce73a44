"""Planned against flown time and battery of each sortie, on a real autopilot (PX4 SITL) or the mock.

    pid=$(../shared/px4-sitl/run "$(mktemp -d)/px4" --home 38.1393,-3.1729,420 --speed 10)
    .venv/bin/python bench/px4_timing.py udpin://0.0.0.0:14540 [--cruise 8]
    kill -INT $pid

Flies the test suite's short line (two sorties of two towers, laid where the vehicle stands) with the
dispatcher and prints, per sortie, the time the dispatcher planned from the vehicle's parameters, the
time flown by the vehicle's own clock, and their difference.
"""

from __future__ import annotations

import argparse
import asyncio
import copy

from mission.dispatch import Dispatcher, SimulatedHangar
from mission.plan import from_evaluation, place_instance
from mission.store import InMemoryStore
from mission.vehicle import Vehicle
from planner import evaluate, parse_instance
from tests.mission.test_flights import LINE, ROUTE


async def standing(url: str) -> tuple[float, float, float]:
    async with await Vehicle.connect(url) as v:
        s = await v.snapshot()
        return s.latitude_deg, s.longitude_deg, (await v.home())[2]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("--cruise", type=float, default=8.0, help="the plan's cruise speed, m/s")
    args = ap.parse_args()
    lat, lon, alt = asyncio.run(standing(args.url))
    line = copy.deepcopy(LINE)
    line["uav"]["cruise_speed_mps"] = args.cruise  # type: ignore[index]
    inst = place_instance(parse_instance(line), (lat, lon), anchor="A")
    plan = from_evaluation(inst, evaluate(inst, ROUTE), ground_elevation_m=alt)
    store = InMemoryStore()
    state = asyncio.run(Dispatcher(plan, args.url, store, SimulatedHangar(0.5)).run())
    print(f"dispatch {state.status}{': ' + state.error if state.error else ''}")
    print(f"{'sortie':>6} {'planned s':>10} {'flown s':>8} {'diff':>7} {'battery planned':>16} {'used':>6}")
    for e in store.events:
        if e.kind == "landed":
            d = e.detail
            diff = (d["flown_s"] - d["planned_s"]) / d["planned_s"] if d["flown_s"] else float("nan")
            used = d["flown_battery"] if d["flown_battery"] is not None else float("nan")
            print(
                f"{e.sortie:>6} {d['planned_s']:>10.1f} {d['flown_s'] or float('nan'):>8.1f} {diff:>+7.1%} "
                f"{d['planned_battery']:>16.1%} {used:>6.1%}"
            )


if __name__ == "__main__":
    main()
