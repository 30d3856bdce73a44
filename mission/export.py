"""Mission files: QGroundControl `.plan` (JSON), WPL 110 text (Mission Planner), GeoJSON for maps.

`.plan` and WPL are written from the MISSION_ITEM_INT form (`mission.items.to_raw`), so that MAVSDK's
importers (`import_qgroundcontrol_mission`, `import_mission_planner_mission`) read back the very items
that would be uploaded. The WPL file holds the mission items only, numbered from 0 as PX4 numbers them
(MAVSDK reads every line as an item for PX4); Mission Planner, which takes line 0 for an ArduPilot home
position, is not the target: the missions are PX4-flavoured.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from mission.build import SortieMission
from mission.checks import flight_path
from mission.items import FRAME_GLOBAL, RawItem
from mission.plan import MissionPlan

Format = Literal["plan", "wpl", "geojson"]
FORMATS: tuple[Format, ...] = ("plan", "wpl", "geojson")
_MAV_AUTOPILOT_PX4 = 12
_MAV_TYPE_QUADROTOR = 2
_ALTITUDE_MODE_AMSL = 2


def _json_number(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _qgc_item(raw: RawItem) -> dict[str, Any]:
    positional = raw.frame == FRAME_GLOBAL
    lat, lon, alt = (raw.latitude_deg, raw.longitude_deg, float(raw.z)) if positional else (0.0, 0.0, 0.0)
    item: dict[str, Any] = {
        "type": "SimpleItem",
        "autoContinue": bool(raw.autocontinue),
        "command": raw.command,
        "doJumpId": raw.seq + 1,
        "frame": raw.frame,
        "params": [_json_number(p) for p in (raw.param1, raw.param2, raw.param3, raw.param4)]
        + [lat, lon, alt],
    }
    if positional:
        item.update({"Altitude": alt, "AltitudeMode": _ALTITUDE_MODE_AMSL, "AMSLAltAboveTerrain": None})
    return item


def to_qgc_plan(mission: SortieMission, cruise_speed_mps: float) -> dict[str, Any]:
    """The QGroundControl `.plan` document of one mission, its planned home at the departure hangar."""
    h = mission.sortie.from_hangar
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "towerpatrol",
        "mission": {
            "version": 2,
            "firmwareType": _MAV_AUTOPILOT_PX4,
            "vehicleType": _MAV_TYPE_QUADROTOR,
            "cruiseSpeed": cruise_speed_mps,
            "hoverSpeed": cruise_speed_mps,
            "globalPlanAltitudeMode": _ALTITUDE_MODE_AMSL,
            "plannedHomePosition": [h.lat_deg, h.lon_deg, h.elevation_m],
            "items": [_qgc_item(r) for r in mission.raw()],
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _wpl_number(value: float) -> str:
    return "nan" if math.isnan(value) else repr(float(value))


def to_wpl(mission: SortieMission) -> str:
    """The WPL 110 text of one mission: a header line, then one tab-separated line per item."""
    lines = ["QGC WPL 110"]
    for r in mission.raw():
        row: list[int | float] = [
            r.seq,
            r.current,
            r.frame,
            r.command,
            r.param1,
            r.param2,
            r.param3,
            r.param4,
        ]
        row += [r.x / 1e7, r.y / 1e7, float(r.z), r.autocontinue]
        lines.append("\t".join(_wpl_number(v) if isinstance(v, float) else str(v) for v in row))
    return "\n".join(lines) + "\n"


def to_geojson(plan: MissionPlan, missions: Sequence[SortieMission]) -> dict[str, Any]:
    """A FeatureCollection: one LineString per sortie (its flight path), a Point per tower and hangar."""
    features: list[dict[str, Any]] = []
    for m in missions:
        s = m.sortie
        path = flight_path(m.items, (s.from_hangar.lat_deg, s.from_hangar.lon_deg))
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [[lon, lat] for lat, lon in path]},
                "properties": {
                    "kind": "sortie",
                    "sortie": m.number,
                    "from": s.from_hangar.id,
                    "to": s.to_hangar.id,
                    "towers": [t.id for t in s.towers],
                    "takeoff_altitude_amsl_m": m.takeoff_altitude_amsl_m,
                },
            }
        )
    for m in missions:
        for ins in m.inspections:
            t = ins.tower
            features.append(
                {
                    "type": "Feature",
                    "geometry": {
                        "type": "Point",
                        "coordinates": [t.lon_deg, t.lat_deg, t.ground_elevation_m],
                    },
                    "properties": {"kind": "tower", "id": t.id, "sortie": m.number, "height_m": t.height_m},
                }
            )
    for h in plan.hangars:
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [h.lon_deg, h.lat_deg, h.elevation_m]},
                "properties": {"kind": "hangar", "id": h.id},
            }
        )
    return {"type": "FeatureCollection", "features": features}


def write_exports(
    plan: MissionPlan, missions: Sequence[SortieMission], out_dir: Path, fmt: Format
) -> list[Path]:
    """Write `fmt` files into `out_dir`: one `.plan` / `.waypoints` per sortie, or one `.geojson`."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; expected one of {', '.join(FORMATS)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = plan.name or "plan"
    if fmt == "geojson":
        path = out_dir / f"{stem}.geojson"
        path.write_text(json.dumps(to_geojson(plan, missions), indent=1), encoding="utf-8")
        return [path]
    paths = []
    for m in missions:
        if fmt == "plan":
            path = out_dir / f"{stem}-sortie-{m.number}.plan"
            path.write_text(json.dumps(to_qgc_plan(m, plan.uav.cruise_speed_mps), indent=1), encoding="utf-8")
        else:
            path = out_dir / f"{stem}-sortie-{m.number}.waypoints"
            path.write_text(to_wpl(m), encoding="utf-8")
        paths.append(path)
    return paths
