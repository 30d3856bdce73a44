"""Mission files: QGroundControl .plan, WPL 110 and GeoJSON, read back by MAVSDK's own importers."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path

import pytest

from mission.build import build_plan
from mission.export import to_geojson, to_qgc_plan, to_wpl, write_exports
from mission.items import FRAME_GLOBAL, same_mission
from mission.plan import MissionPlan
from mission.vehicle import Vehicle, from_mavsdk
from tests.mission.conftest import start_mock, url_of


def test_qgc_plan_has_its_home_at_the_departure_hangar(paper_plan: MissionPlan) -> None:
    """The .plan is strict JSON (NaN written as null) with plannedHomePosition at the departure hangar."""
    m = build_plan(paper_plan)[1]
    doc = to_qgc_plan(m, paper_plan.uav.cruise_speed_mps)
    text = json.dumps(doc, allow_nan=False)
    h = m.sortie.from_hangar
    assert doc["fileType"] == "Plan" and doc["mission"]["firmwareType"] == 12
    assert doc["mission"]["plannedHomePosition"] == [h.lat_deg, h.lon_deg, h.elevation_m]
    items = doc["mission"]["items"]
    assert len(items) == len(m.items) and "null" in text
    for item, raw in zip(items, m.raw(), strict=True):
        assert item["command"] == raw.command and item["frame"] == raw.frame
        if raw.frame == FRAME_GLOBAL:
            assert item["AltitudeMode"] == 2 and item["params"][6] == raw.z


def test_wpl_has_one_line_per_item(paper_plan: MissionPlan) -> None:
    """WPL 110: the header, then one 12-field line per item, numbered from 0."""
    m = build_plan(paper_plan)[0]
    lines = to_wpl(m).splitlines()
    assert lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert [int(r[0]) for r in rows] == list(range(len(m.items)))
    assert all(len(r) == 12 for r in rows)
    assert math.isnan(float(rows[0][7]))  # take-off yaw: NaN, as PX4 wants it (keep heading)


def test_geojson_draws_sorties_towers_and_hangars(paper_plan: MissionPlan) -> None:
    """GeoJSON: a LineString per sortie from and to its hangars, a Point per tower and hangar."""
    missions = build_plan(paper_plan)
    doc = to_geojson(paper_plan, missions)
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("sortie") == len(paper_plan.sorties)
    assert kinds.count("tower") == len(paper_plan.towers)
    assert kinds.count("hangar") == len(paper_plan.hangars)
    line = doc["features"][0]
    s = paper_plan.sorties[0]
    assert line["geometry"]["coordinates"][0] == [s.from_hangar.lon_deg, s.from_hangar.lat_deg]
    assert line["geometry"]["coordinates"][-1] == [s.to_hangar.lon_deg, s.to_hangar.lat_deg]


def test_write_exports_writes_one_file_per_sortie(paper_plan: MissionPlan, tmp_path: Path) -> None:
    """plan and wpl give one file per sortie, geojson one file; an unknown format is refused."""
    missions = build_plan(paper_plan)
    assert len(write_exports(paper_plan, missions, tmp_path, "plan")) == len(missions)
    assert len(write_exports(paper_plan, missions, tmp_path, "wpl")) == len(missions)
    assert [p.suffix for p in write_exports(paper_plan, missions, tmp_path, "geojson")] == [".geojson"]
    with pytest.raises(ValueError, match="unknown export format 'kml'"):
        write_exports(paper_plan, missions, tmp_path, "kml")  # type: ignore[arg-type]


def test_mavsdk_importers_read_back_the_same_items(paper_plan: MissionPlan, tmp_path: Path) -> None:
    """Every sortie's .plan and WPL file, read by MAVSDK's importers, gives exactly the uploaded items."""
    missions = build_plan(paper_plan)
    plans = write_exports(paper_plan, missions, tmp_path, "plan")
    wpls = write_exports(paper_plan, missions, tmp_path, "wpl")
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, speedup=1.0)

    async def main() -> None:
        async with await Vehicle.connect(url_of(mock)) as v:  # the importers live on a system's plugin
            for m, plan_file, wpl_file in zip(missions, plans, wpls, strict=True):
                qgc = await v.mission.import_qgroundcontrol_mission(str(plan_file))
                assert same_mission(from_mavsdk(qgc.mission_items), m.raw()), plan_file.name
                wpl = await v.mission.import_mission_planner_mission(str(wpl_file))
                assert same_mission(from_mavsdk(wpl.mission_items), m.raw()), wpl_file.name

    try:
        asyncio.run(main())
    finally:
        mock.stop()
