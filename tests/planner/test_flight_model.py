"""The one flight model: what the planner calls feasible passes the mission's pre-upload checks, and the
planner's energy of every sortie is the mission's, priced independently from its items on the ellipsoid.

Lines are generated in WGS84 with mountain elevations, tower heights, landing targets, a wind and the
flight model's options, and over generated hills and ridges whose legs are surveyed (`mission.terrain`);
the mission side (`mission.build`, `mission.checks`) never sees the planner's sortie figures."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mission.build import build_plan
from mission.checks import Limits, check_missions, mission_time_s
from mission.plan import from_evaluation
from mission.terrain import survey
from planner import Weights, evaluate, parse_instance
from planner.flight import Flight, leg_s, level_s, wind_vector
from planner.solve import Stop, solve

ORIGIN = (-17.55, -66.05)  # the Bolivian Andes, 2,500-4,500 m


class Hills:
    """Ground as a function of position: rolling hills 3,000 m up (±`relief_m`) and one straight ridge
    `ridge_m` high and 60 m wide across the line; sampled every 5 m along a leg (`GroundProfile`)."""

    def __init__(self, seed: int, relief_m: float, ridge_m: float):
        rng = np.random.default_rng(seed)
        self.relief, self.ridge = relief_m, ridge_m
        self.phase = rng.uniform(0, 2 * math.pi, 2)
        self.heading = rng.uniform(0, math.pi)
        self.offset = rng.uniform(300, 2000)

    def z(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        y = (np.asarray(lat) - ORIGIN[0]) * 111_320
        x = (np.asarray(lon) - ORIGIN[1]) * 111_320 * math.cos(math.radians(ORIGIN[0]))
        hills = self.relief * np.sin(x / 400 + self.phase[0]) * np.cos(y / 500 + self.phase[1])
        across = x * math.cos(self.heading) + y * math.sin(self.heading) - self.offset
        return 3000 + hills + self.ridge * np.exp(-((across / 30) ** 2))

    def profile(self, lat1: float, lon1: float, lat2: float, lon2: float) -> np.ndarray:
        length = math.hypot((lat2 - lat1) * 111_320, (lon2 - lon1) * 111_320 * math.cos(math.radians(lat1)))
        t = np.linspace(0, 1, max(2, math.ceil(length / 5) + 1))
        return np.asarray(self.z(lat1 + t * (lat2 - lat1), lon1 + t * (lon2 - lon1)), dtype=float)


def mountain_line(
    seed: int,
    flight: Flight,
    wind: tuple[float, float],
    cruise: float,
    endurance: float,
    hills: Hills | None = None,
) -> dict[str, Any]:
    """A wiggly line of 3-9 towers 250-600 m apart climbing and falling over hundreds of metres (or
    standing on `hills`), two or three hangars beside it, and the UAV, flight and wind (speed, from)
    given: instance JSON."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(3, 10)), int(rng.integers(2, 4))
    spans = rng.uniform(250, 600, n)
    heading = np.cumsum(rng.normal(0, 0.4, n))
    x, y = np.cumsum(spans * np.sin(heading)), np.cumsum(spans * np.cos(heading))
    ground = 3000 + np.cumsum(rng.normal(0, 80, n))
    per_m = 1 / 111_320
    cos = math.cos(math.radians(ORIGIN[0]))
    towers = [
        {
            "id": str(i),
            "lat": ORIGIN[0] + y[i] * per_m,
            "lon": ORIGIN[1] + x[i] * per_m / cos,
            "risk": float(rng.uniform(0.05, 1)),
            "inspect_s": float(rng.choice([30.0, 60.0, 120.0])),
            "ground_elevation_m": float(ground[i]),
            "height_m": float(rng.uniform(25, 60)),
        }
        for i in range(n)
    ]
    hangars = [
        {
            "id": f"H{j}",
            "lat": towers[t]["lat"] + 150 * per_m,
            "lon": towers[t]["lon"],
            "elevation_m": float(ground[t] + rng.uniform(-40, 40)),
            "landing_target": bool(rng.random() < 0.5),
        }
        for j, t in enumerate(sorted(rng.choice(n, m, replace=False)))
    ]
    if hills is not None:
        for item in (*towers, *hangars):
            key = "ground_elevation_m" if "height_m" in item else "elevation_m"
            item[key] = float(hills.z(item["lat"], item["lon"]))
    return {
        "name": "mountain",
        "crs": "wgs84",
        "towers": towers,
        "hangars": hangars,
        "uav": {"cruise_speed_mps": cruise, "endurance_s": endurance, "reserve_fraction": 0.2},
        "start_hangar": "H0",
        "flight": asdict(flight),
        "wind": {"speed_mps": wind[0], "from_deg": wind[1]},
    }


flights = st.builds(
    Flight,
    climb_mps=st.sampled_from([1.5, 3.0, 4.0]),
    descent_mps=st.sampled_from([1.0, 1.5, 2.5]),
    transit_height_m=st.sampled_from([30.0, 60.0, 90.0]),
    standoff_m=st.sampled_from([0.0, 15.0, 30.0]),
    standoff_bearing_deg=st.sampled_from([0.0, 90.0, 180.0, 300.0]),
)
winds = st.tuples(st.sampled_from([0.0, 3.0, 7.0]), st.sampled_from([0.0, 135.0, 270.0]))
mountain_lines = st.builds(
    mountain_line,
    st.integers(0, 2**31),
    flights,
    winds,
    st.sampled_from([8.0, 12.0]),
    st.sampled_from([900.0, 1500.0]),
)


def plan_flies_as_priced(data: dict[str, Any], seed: int, limits: Limits) -> None:
    """A feasible plan of `data` (30 HGS iterations from `seed`) builds missions that pass every check
    within `limits`, each sortie's energy as the planner prices it the mission's within 1e-4 (on the
    ellipsoid, from its items); an infeasible one proves nothing."""
    instance = parse_instance(data)
    plan = solve(instance, Weights(0.5, 0.5), Stop(time_limit_s=None, max_iterations=30), seed=seed)
    if plan.evaluation is None or not plan.feasible:
        return
    evaluation = evaluate(instance, plan.evaluation.route, Weights(0.5, 0.5))
    assert evaluation.feasible, evaluation.violations
    flyable = from_evaluation(instance, evaluation)
    missions = build_plan(flyable)
    check_missions(missions, flyable, limits)
    for sortie, mission in zip(evaluation.sorties, missions, strict=True):
        flown = mission_time_s(mission, flyable)[-1].cumulative_s
        assert flown == pytest.approx(sortie.energy_s, rel=1e-4), (sortie, flown)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mountain_lines, st.integers(0, 3))
def test_what_the_planner_calls_feasible_passes_the_mission_checks(data: dict[str, Any], seed: int) -> None:
    """Every feasible plan builds missions that pass every pre-upload check, and each sortie's energy as
    the planner prices it equals the mission's, item by item on the ellipsoid, within 1e-4."""
    plan_flies_as_priced(data, seed, Limits())


def surveyed(data: dict[str, Any], hills: Hills) -> dict[str, Any]:
    """`data` with its legs surveyed over `hills` at the mission check's clearance and height limit."""
    instance = parse_instance(data)
    lat_lon = np.array([[p["lat"], p["lon"]] for p in (*data["towers"], *data["hangars"])])
    limits = Limits()
    legs = survey(
        instance, lat_lon, hills, clearance_m=limits.terrain_clearance_m, max_height_m=limits.max_height_m
    )
    return {**data, "terrain": {"legs": legs}}


def hilly_line(
    seed: int, flight: Flight, wind: tuple[float, float], relief_m: float, ridge_m: float
) -> tuple[dict[str, Any], Hills]:
    hills = Hills(seed, relief_m, ridge_m)
    return surveyed(mountain_line(seed, flight, wind, 10.0, 1500.0, hills), hills), hills


hilly_lines = st.builds(
    hilly_line,
    st.integers(0, 2**31),
    flights,
    winds,
    st.sampled_from([20.0, 60.0, 120.0]),
    st.sampled_from([0.0, 50.0, 100.0, 200.0]),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hilly_lines, st.integers(0, 3))
def test_over_terrain_what_the_planner_calls_feasible_clears_it(
    line: tuple[dict[str, Any], Hills], seed: int
) -> None:
    """Over hills and a ridge up to 200 m high, a feasible plan's missions pass every check with the
    terrain (20 m over the ground along every leg, within 120 m of the ground at every waypoint), and
    each sortie's energy as the planner prices it, via points and all, is the mission's within 1e-4."""
    data, hills = line
    plan_flies_as_priced(data, seed, Limits(terrain=hills))


def test_a_headwind_plan_costs_more_and_stays_feasible() -> None:
    """The same line in calm air and in a 7 m/s wind: the wind costs energy, and both plans fly."""
    data = mountain_line(7, Flight(), (0.0, 0.0), 10.0, 3000.0)
    calm = parse_instance({**data, "wind": {"speed_mps": 0.0, "from_deg": 0.0}})
    windy = parse_instance({**data, "wind": {"speed_mps": 7.0, "from_deg": 0.0}})
    energy = []
    for instance in (calm, windy):
        plan = solve(instance, Weights(1, 0), Stop(time_limit_s=None, max_iterations=50), seed=0)
        assert plan.evaluation is not None and plan.feasible
        evaluation = evaluate(instance, plan.evaluation.route)
        flyable = from_evaluation(instance, evaluation)
        check_missions(build_plan(flyable), flyable)
        energy.append(sum(s.energy_s for s in evaluation.sorties))
    assert energy[1] > energy[0]


def test_the_wind_triangle_prices_headwind_tailwind_and_crosswind() -> None:
    """A 1000 m leg at 10 m/s air speed: 125 s into a 2 m/s headwind, 83.3 s with it as a tailwind, and
    1000 / sqrt(96) s across it, plus the stop; a wind stronger than the UAV makes no way."""
    flight = Flight(acceleration_mps2=0.0)  # no stop cost: the wind triangle alone
    north = flight.vector(10.0, wind_vector(2.0, 0.0))  # from the north: blows south
    assert leg_s(north, 0.0, 1000.0, 0.0) == pytest.approx(125.0)
    assert leg_s(north, 0.0, -1000.0, 0.0) == pytest.approx(1000 / 12)
    assert leg_s(north, 1000.0, 0.0, 0.0) == pytest.approx(1000 / math.sqrt(96))
    assert math.isinf(leg_s(flight.vector(10.0, wind_vector(12.0, 0.0)), 0.0, 1000.0, 0.0))
    stopping = Flight().vector(10.0)
    assert level_s(stopping, 1000.0, 10.0) == pytest.approx(100.0 + 10.0 / 1.5)


def test_an_instance_without_a_flight_is_priced_as_the_paper_prices_it() -> None:
    """Without a flight model a leg is its length over the cruise speed, climbs and stops are free."""
    data = mountain_line(3, Flight(), (0.0, 0.0), 10.0, 3000.0)
    data.pop("flight")
    data.pop("wind")
    instance = parse_instance(data)
    for p, q in ((0, 1), (1, instance.num_towers), (instance.num_towers + 1, 0)):
        assert instance.leg_s(p, q) == pytest.approx(instance.leg_m(p, q) / instance.uav.cruise_speed_mps)
    assert instance.up_s.tolist() == [0.0] * instance.num_hangars
