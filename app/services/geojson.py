"""GeoJSON (RFC 7946, `[lon, lat]`) views of lines, towers and plans, for maps on the dashboard."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.models import Hangar, Line, Plan, RiskAssessment, Tower
from app.services import lines as line_service
from app.services.dispatches import built
from app.services.plan_views import result_of


def _point(lon: float, lat: float, props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]}, "properties": props}


def _tower_rows(session: Session, line_id: int) -> Sequence[Any]:
    """A line's towers in order with their latest P_H, as plain rows (one query, no ORM objects)."""
    newest = (
        select(RiskAssessment.tower_id, func.max(RiskAssessment.id).label("assessment_id"))
        .join(Tower, Tower.id == RiskAssessment.tower_id)
        .where(Tower.line_id == line_id)
        .group_by(RiskAssessment.tower_id)
        .subquery()
    )
    stmt = (
        select(
            Tower.id,
            Tower.number,
            Tower.name,
            Tower.lat,
            Tower.lon,
            Tower.ground_elevation_m,
            Tower.height_m,
            RiskAssessment.p_high,
        )
        .outerjoin(newest, newest.c.tower_id == Tower.id)
        .outerjoin(RiskAssessment, RiskAssessment.id == newest.c.assessment_id)
        .where(Tower.line_id == line_id)
        .order_by(Tower.number)
    )
    return session.execute(stmt).all()


def hangar_features(hangars: Sequence[Hangar]) -> list[dict[str, Any]]:
    return [
        _point(
            h.lon,
            h.lat,
            {
                "kind": "hangar",
                "id": h.id,
                "name": h.name,
                "battery_sets": h.battery_sets,
                "status": h.status,
            },
        )
        for h in hangars
    ]


def collection(features: list[dict[str, Any]], **members: Any) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": features, **members}


def line_geojson(session: Session, line_id: int) -> dict[str, Any]:
    """The line as a LineString through its towers in order, each tower and each of its hangars."""
    line = line_service.get_line(session, line_id)
    towers = _tower_rows(session, line_id)
    hangars = session.scalars(select(Hangar).where(Hangar.line_id == line_id).order_by(Hangar.id)).all()
    features = []
    if len(towers) >= 2:
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [[t.lon, t.lat] for t in towers]},
                "properties": {"kind": "line", "id": line.id, "name": line.name},
            }
        )
    features += [
        _point(
            t.lon,
            t.lat,
            {
                "kind": "tower",
                "id": t.id,
                "line_id": line_id,
                "number": t.number,
                "name": t.name,
                "ground_elevation_m": t.ground_elevation_m,
                "height_m": t.height_m,
                "p_high": t.p_high,
            },
        )
        for t in towers
    ]
    features += hangar_features(hangars)
    return collection(features, name=line.name, attribution=line.attribution, source=line.source)


def plan_geojson(session: Session, plan: Plan, line: Line) -> dict[str, Any]:
    """A plan's sorties as LineStrings (hangar, towers in order, hangar) over the nodes it was built from."""
    instance = built(plan)
    nodes = {n["id"]: n for n in instance["towers"] + instance["hangars"]}
    features: list[dict[str, Any]] = []
    result = result_of(plan)
    for k, sortie in enumerate([] if result is None else result.sorties, start=1):
        ids = [sortie.from_hangar, *sortie.towers, sortie.to_hangar]
        features.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "LineString",
                    "coordinates": [[nodes[i]["lon"], nodes[i]["lat"]] for i in ids],
                },
                "properties": {
                    "kind": "sortie",
                    "seq": k,
                    "from": sortie.from_hangar,
                    "to": sortie.to_hangar,
                    "towers": sortie.towers,
                    "distance_m": sortie.distance_m,
                },
            }
        )
    order = {t: k for k, t in enumerate([] if result is None else result.route)}
    for node_id, node in nodes.items():
        kind = "hangar" if node in instance["hangars"] else "tower"
        props = {"kind": kind, "id": node_id, "route_index": order.get(node_id)}
        if kind == "tower":
            props["risk"] = node["risk"]
        features.append(_point(node["lon"], node["lat"], props))
    return collection(features, plan_id=plan.id, status=plan.status, attribution=line.attribution)
