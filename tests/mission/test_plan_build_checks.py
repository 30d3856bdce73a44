"""Plans on the map, missions built from sorties, and the checks run before anything is sent."""

from __future__ import annotations

import itertools
import json
import re
from dataclasses import replace

import numpy as np
import pytest

from mission.build import MissionOptions, build_plan, build_sortie
from mission.checks import Limits, MissionCheckError, check_mission, check_missions, mission_time_s
from mission.geodesy import bearing_deg, distance_m, offset
from mission.items import (
    GimbalNeutral,
    Land,
    PointGimbalAt,
    StartPhotos,
    StopPhotos,
    Takeoff,
    Waypoint,
)
from mission.plan import (
    GeoHangar,
    GeoSortie,
    GeoTower,
    MissionPlan,
    UavProfile,
    from_evaluation,
    place_instance,
)
from planner import Instance, evaluate
from planner.flight import Flight
from tests.mission.conftest import LINARES_B1, PAPER_ROUTE

UAV = UavProfile(20.0, 2280.0, 0.2)


def test_placing_an_instance_keeps_its_distances(paper20_local: Instance) -> None:
    """paper20 laid out near Linares keeps every distance to within 0.1 %, hangar I at the origin."""
    placed = place_instance(paper20_local, LINARES_B1, anchor="I")
    assert placed.crs == "wgs84"
    n = paper20_local.num_towers
    latlon = placed.origin_lat_lon
    assert latlon is not None
    d_local = paper20_local.dist
    assert np.allclose(placed.dist, d_local, rtol=1e-3, atol=0.5)
    plan = from_evaluation(placed, evaluate(placed, PAPER_ROUTE))
    hangar_i = next(h for h in plan.hangars if h.id == "I")
    assert distance_m(hangar_i.lat_deg, hangar_i.lon_deg, *LINARES_B1) < 0.5
    assert len(plan.towers) == n


def test_a_plan_needs_a_wgs84_instance_and_a_feasible_route(paper20_local: Instance) -> None:
    """A local instance, or a route that breaks a rule, is refused with a message that says why."""
    with pytest.raises(ValueError, match="crs local"):
        from_evaluation(paper20_local, evaluate(paper20_local, PAPER_ROUTE))
    placed = place_instance(paper20_local, LINARES_B1)
    with pytest.raises(ValueError, match="not feasible"):
        from_evaluation(placed, evaluate(placed, ["I", "1", "I"]))
    with pytest.raises(ValueError, match="anchor 'X'"):
        place_instance(paper20_local, LINARES_B1, anchor="X")


def test_records_validate_their_fields() -> None:
    """A bad tower, hangar or UAV value is an error naming the item and the field."""
    with pytest.raises(ValueError, match="tower 'T9': height_m"):
        GeoTower("T9", 38.0, -3.0, 0.0, -1.0, 60)
    with pytest.raises(ValueError, match="hangar 'H': latitude"):
        GeoHangar("H", 91.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"uav\.reserve_fraction"):
        UavProfile(20, 2000, 1.5)


def test_every_sortie_takes_off_inspects_and_lands_where_planned(paper_plan: MissionPlan) -> None:
    """Each mission: take-off at the departure hangar, per tower gimbal, approach, photos, hold, then a
    precision landing at the arrival hangar."""
    flight = paper_plan.flight
    for m in build_plan(paper_plan):
        s = m.sortie
        first, last = m.items[0], m.items[-1]
        assert isinstance(first, Takeoff) and (first.latitude_deg, first.longitude_deg) == (
            s.from_hangar.lat_deg,
            s.from_hangar.lon_deg,
        )
        assert isinstance(last, Land) and last.altitude_amsl_m == s.to_hangar.elevation_m
        assert not last.precision  # no hangar of the paper plan has a landing target
        assert [i.tower for i in m.inspections] == list(s.towers)
        for ins in m.inspections:
            t, k = ins.tower, ins.item_index
            hold = m.items[k]
            assert isinstance(hold, Waypoint) and hold.hold_s == t.inspect_s
            assert hold.altitude_amsl_m == pytest.approx(
                t.ground_elevation_m + t.height_m + flight.clearance_m
            )
            assert distance_m(hold.latitude_deg, hold.longitude_deg, t.lat_deg, t.lon_deg) == pytest.approx(
                flight.standoff_m, abs=0.01
            )
            assert bearing_deg(t.lat_deg, t.lon_deg, hold.latitude_deg, hold.longitude_deg) % 360 == (
                pytest.approx(flight.standoff_bearing_deg, abs=0.01)
            )
            roi = m.items[k - 3]
            assert isinstance(roi, PointGimbalAt) and (roi.latitude_deg, roi.longitude_deg) == (
                t.lat_deg,
                t.lon_deg,
            )
            assert isinstance(m.items[k - 1], StartPhotos) and isinstance(m.items[k + 1], StopPhotos)
        assert any(isinstance(i, GimbalNeutral) for i in m.items)
        assert m.takeoff_altitude_amsl_m == s.from_hangar.elevation_m + flight.transit_height_m
        over = m.items[-2]
        assert isinstance(over, Waypoint) and over.altitude_amsl_m == s.to_hangar.elevation_m + 60.0


def _hilly_sortie() -> GeoSortie:
    low = GeoHangar("low", 38.0, -3.0, 100.0)
    high = GeoHangar("high", *offset(38.0, -3.0, 90, 2000), 400.0)
    hill = GeoTower("hill", *offset(38.0, -3.0, 90, 1000), 350.0, 40.0, 60)
    return GeoSortie(low, high, (hill,))


def test_altitudes_follow_each_tower_and_hangar_elevation() -> None:
    """With the hangars at 100 m and 400 m and a tower on a 350 m hill, every altitude is right AMSL: the
    take-off climbs to 60 m over its pad, the inspection holds 10 m over the tower top, the landing
    descends from 60 m over the arrival pad, and each is within 120 m of the ground below it."""
    flight = Flight(transit_height_m=60, clearance_m=10)
    m = build_sortie(_hilly_sortie(), UAV, flight, MissionOptions())
    assert m.takeoff_altitude_amsl_m == 160.0
    hold = m.items[m.inspections[0].item_index]
    assert isinstance(hold, Waypoint) and hold.altitude_amsl_m == 400.0
    over, land = m.items[-2], m.items[-1]
    assert isinstance(over, Waypoint) and over.altitude_amsl_m == 460.0
    assert isinstance(land, Land) and land.altitude_amsl_m == 400.0
    s = _hilly_sortie()
    plan = MissionPlan("hilly", (s,), (s.from_hangar, s.to_hangar), UAV, flight)
    assert check_mission(m, plan, Limits(max_height_m=120)) == []


def test_precision_landing_is_asked_only_where_the_hangar_has_a_target() -> None:
    """Without a landing target PX4 searches for one before touching down: ask only where there is one."""
    s = _hilly_sortie()
    plain = build_sortie(s, UAV, Flight(), MissionOptions()).items[-1]
    assert isinstance(plain, Land) and not plain.precision
    marked = replace(s, to_hangar=replace(s.to_hangar, landing_target=True))
    land = build_sortie(marked, UAV, Flight(), MissionOptions()).items[-1]
    assert isinstance(land, Land) and land.precision
    off = build_sortie(marked, UAV, Flight(), MissionOptions(precision_landing=False)).items[-1]
    assert isinstance(off, Land) and not off.precision


def test_the_paper_plan_passes_every_check(paper_plan: MissionPlan) -> None:
    """The paper's alpha = 1 route flies within the battery with the 20 % reserve, under 120 m."""
    check_missions(build_plan(paper_plan), paper_plan)


def test_energy_is_recomputed_from_the_mission_itself(paper_plan: MissionPlan) -> None:
    """A mission that climbs far higher than planned fails the energy check though the plan is feasible."""
    high = replace(paper_plan, flight=Flight(transit_height_m=900))
    with pytest.raises(MissionCheckError) as info:
        check_missions(build_plan(high), high, Limits(max_height_m=2000))
    assert any("usable before the 20% reserve" in p for p in info.value.problems)
    assert all(p.startswith("sortie ") for p in info.value.problems)


def test_a_weaker_battery_fails_naming_the_item(paper_plan: MissionPlan) -> None:
    """With a 25-minute battery the first leg beyond the usable energy is named, per sortie."""
    weak = replace(paper_plan, uav=replace(paper_plan.uav, endurance_s=1500.0))
    problems = [p for m in build_plan(paper_plan) for p in check_mission(m, weak)]
    assert [p.split()[1] for p in problems] == [str(k) for k in range(1, len(paper_plan.sorties) + 1)]
    assert all(re.match(r"sortie \d item \d+ \(\w+", p) and "usable before" in p for p in problems)


def test_energy_legs_add_up_and_grow(paper_plan: MissionPlan) -> None:
    """Cumulative energy grows leg by leg, and exceeds the planner's flat sortie energy (climbs count)."""
    m = build_plan(paper_plan)[0]
    legs = mission_time_s(m, paper_plan)
    assert all(b.cumulative_s >= a.cumulative_s for a, b in itertools.pairwise(legs))
    assert legs[-1].cumulative_s == pytest.approx(sum(leg.time_s for leg in legs))
    holds = sum(t.inspect_s for t in m.sortie.towers)
    assert legs[-1].cumulative_s > holds


def test_ceiling_and_clearance_limits(paper_plan: MissionPlan) -> None:
    """A transit above the ceiling and an approach too close to the tower top are both reported."""
    high = replace(paper_plan, flight=Flight(transit_height_m=150, clearance_m=2))
    m = build_plan(high)[0]
    problems = check_mission(m, high, Limits(max_height_m=120, min_clearance_m=5))
    assert any("above the ceiling" in p for p in problems)
    assert sum("below tower top + clearance" in p for p in problems) == len(m.sortie.towers)


def test_geofence(paper_plan: MissionPlan) -> None:
    """A fence around the whole line passes; one that leaves out a tower names that tower's item."""
    pts = [(t.lat_deg, t.lon_deg) for t in paper_plan.towers] + [
        (h.lat_deg, h.lon_deg) for h in paper_plan.hangars
    ]
    lats, lons = [p[0] for p in pts], [p[1] for p in pts]
    pad = 0.002
    box = ((min(lats) - pad, min(lons) - pad), (min(lats) - pad, max(lons) + pad),
           (max(lats) + pad, max(lons) + pad), (max(lats) + pad, min(lons) - pad))  # fmt: skip
    missions = build_plan(paper_plan)
    check_missions(missions, paper_plan, Limits(geofence=box))
    m = missions[0]
    h = m.sortie.from_hangar
    around_hangar = tuple(offset(h.lat_deg, h.lon_deg, b, 50.0) for b in (45, 135, 225, 315))
    problems = check_mission(m, paper_plan, Limits(geofence=around_hangar))
    first = m.inspections[0]
    assert f"sortie 1 item {first.item_index} (inspection of tower '{first.tower.id}'): outside" in "\n".join(
        problems
    )
    assert not any("item 0 " in p for p in problems)  # the take-off, over the hangar, is inside
    with pytest.raises(ValueError, match="at least 3 vertices"):
        Limits(geofence=((0.0, 0.0), (1.0, 1.0)))


class Ridge:
    """The hilly sortie's ground (100 m at the low hangar, 350 m under the hill tower 1 km east, 400 m at
    the high hangar 2 km east, linear between) with a `height` m ridge (100 m wide) crossing `east_m`
    east of (38.0, -3.0): a stand-in DEM for the terrain check."""

    def __init__(self, height: float, east_m: float):
        self.height, self.east_m = height, east_m

    def profile(
        self, lat1: float, lon1: float, lat2: float, lon2: float, spacing_m: float = 30.0
    ) -> np.ndarray:
        n = max(2, int(distance_m(lat1, lon1, lat2, lon2) / spacing_m) + 1)
        lon = np.linspace(lon1, lon2, n)
        east = (lon - -3.0) * 111_320 * np.cos(np.radians(38.0))
        base = np.interp(east, [0.0, 1000.0, 2000.0], [100.0, 350.0, 400.0])
        return base + self.height * np.exp(-(((east - self.east_m) / 50.0) ** 2))


def test_a_leg_through_a_ridge_is_refused_naming_it() -> None:
    """Over its own ground the hilly sortie clears the terrain; a 500 m ridge 500 m east of the low hangar
    (on the leg to the hill tower) is refused naming that leg and how far below the clearance it passes."""
    s = _hilly_sortie()
    plan = MissionPlan("hilly", (s,), (s.from_hangar, s.to_hangar), UAV, Flight())
    m = build_sortie(s, UAV, Flight(), MissionOptions())
    assert check_mission(m, plan, Limits(terrain=Ridge(0.0, 500.0))) == []
    problems = check_mission(m, plan, Limits(terrain=Ridge(500.0, 500.0)))
    approach = m.inspections[0].item_index - 2
    assert len(problems) == 1 and problems[0].startswith(f"sortie 1 leg to item {approach} (Waypoint):")
    assert "less than the 20 m terrain clearance" in problems[0]


def test_a_plan_reads_back_from_its_json_as_it_was(paper_plan: MissionPlan) -> None:
    """`to_dict` / `from_dict` keep every sortie, tower, hangar, the UAV, flight model, wind and the
    terrain legs: the service stores the flyable plan once and flies what it reads back."""
    first = paper_plan.sorties[0]
    a, b = sorted((first.from_hangar.id, first.towers[0].id))
    plan = replace(
        paper_plan,
        wind=(3.5, -1.25),
        flight=Flight(climb_mps=5.0),
        terrain={(a, b): ((-35.9, -71.6, 612.0), (-35.91, -71.61, 640.5))},
    )
    again = MissionPlan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert again == plan
    assert build_plan(again, MissionOptions())[0].raw() == build_plan(plan, MissionOptions())[0].raw()
