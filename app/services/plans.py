"""Plans: build the planner instance from the database, queue a job, list, show and cancel plans.

The instance is the JSON contract of DESIGN.md with `crs` wgs84: tower ids are their numbers on the
line, hangar ids their names; risk is each tower's latest assessment (a tower never assessed counts
as certain risk, 1.0, so it is inspected early rather than late); a hangar may be left as many times
as it has battery sets; inspection time is the tower's override or the UAV profile's."""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import asdict
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session, defer

from app.db import after_commit
from app.errors import Conflict, InvalidInput
from app.jobs.queue import JobQueue
from app.models import Dispatch, Hangar, Line, Plan, Tower, UavProfile, Vehicle
from app.models.base import utcnow
from app.models.status import PLAN_FINISHED, PlanStatus
from app.schemas.fleet_plan import FleetPlanCreate
from app.schemas.plan import PlanCreate, RouteEvaluate
from app.services import crud
from app.services import lines as line_service
from app.services.dispatches import left_by
from mission.flight import VehicleParams
from planner import InstanceError, RouteError, Weights, evaluate, parse_instance, parse_route
from planner.flight import Flight

UNASSESSED_RISK = 1.0
MIN_RISK = 1e-6


def plan_hangars(session: Session, line_id: int, hangar_ids: Sequence[int] | None) -> list[Hangar]:
    if hangar_ids is None:
        stmt = select(Hangar).where(Hangar.line_id == line_id, Hangar.status == "active").order_by(Hangar.id)
        hangars = list(session.scalars(stmt))
        if not hangars:
            raise InvalidInput(
                f"line {line_id} has no active hangars: add some or name hangar_ids", "hangar_ids"
            )
        return hangars
    found = {h.id: h for h in session.scalars(select(Hangar).where(Hangar.id.in_(hangar_ids)))}
    missing = [i for i in hangar_ids if i not in found]
    if missing:
        raise InvalidInput(f"hangar_ids: no hangar {', '.join(map(str, missing))}", "hangar_ids")
    if len(set(hangar_ids)) != len(hangar_ids):
        raise InvalidInput("hangar_ids: a hangar is named twice", "hangar_ids")
    return [found[i] for i in hangar_ids]


def tower_nodes(
    session: Session, line: Line, profile: UavProfile, only: Collection[str] | None = None
) -> tuple[list[dict[str, Any]], int]:
    """The line's towers (those numbered in `only`, if given) as planner instance items (WGS84, risk,
    inspection time), and how many of them have no risk assessment yet."""
    towers = line_service.line_towers(session, line.id)
    if only is not None:
        towers = [t for t in towers if str(t.number) in only]
    if not towers:
        raise InvalidInput(f"line {line.id} has no towers to plan", "line_id")
    risk = line_service.latest_risk(session, [t.id for t in towers])
    nodes = [
        {
            "id": str(t.number),
            "lat": t.lat,
            "lon": t.lon,
            "risk": max(MIN_RISK, risk[t.id].p_high) if t.id in risk else UNASSESSED_RISK,
            "inspect_s": t.inspect_s if t.inspect_s is not None else profile.inspect_s,
            "ground_elevation_m": t.ground_elevation_m,
            "height_m": t.height_m,
        }
        for t in towers
    ]
    return nodes, len(towers) - len(risk)


def uav_of(profile: UavProfile) -> dict[str, Any]:
    uav: dict[str, Any] = {
        "cruise_speed_mps": profile.cruise_speed_mps,
        "endurance_s": profile.endurance_s,
        "reserve_fraction": profile.reserve_fraction,
        "takeoff_s": profile.takeoff_s,
        "landing_s": profile.landing_s,
    }
    if profile.max_towers_per_sortie is not None:
        uav["max_towers_per_sortie"] = profile.max_towers_per_sortie
    return uav


def hangar_node(h: Hangar) -> dict[str, Any]:
    """A hangar as a planner instance item (its id is its name)."""
    return {
        "id": h.name,
        "lat": h.lat,
        "lon": h.lon,
        "max_departures": h.battery_sets,
        "elevation_m": h.elevation_m,
        "landing_target": h.landing_target,
    }


def flight_of(profile: UavProfile) -> dict[str, Any]:
    """The missions fly in 3-D: priced as they fly (planner.flight), at the profile's vertical rates."""
    return asdict(Flight(climb_mps=profile.climb_rate_mps, descent_mps=profile.descent_rate_mps))


def build_instance(
    session: Session,
    line: Line,
    profile: UavProfile,
    hangars: Sequence[Hangar],
    start: Hangar,
    only: Collection[str] | None = None,
) -> tuple[dict[str, Any], int]:
    """The planner instance for a line (its towers in `only`, if given), and how many of its towers have
    no risk assessment yet."""
    towers, unassessed = tower_nodes(session, line, profile, only)
    tower_ids = {t["id"] for t in towers}
    clash = sorted(h.name for h in hangars if h.name in tower_ids)
    if clash:
        raise InvalidInput(f"hangar name(s) {', '.join(clash)} equal tower numbers on the line", "hangar_ids")
    instance = {
        "name": line.name,
        "crs": "wgs84",
        "towers": towers,
        "hangars": [hangar_node(h) for h in hangars],
        "uav": uav_of(profile),
        "start_hangar": start.name,
        "flight": flight_of(profile),
    }
    try:
        parse_instance(instance)
    except InstanceError as exc:
        raise InvalidInput(
            f"the line's data cannot be planned: {'; '.join(exc.problems[:5])}", "line_id", exc.problems
        ) from None
    return instance, unassessed


def nearest_to_first_tower(session: Session, line_id: int, hangars: Sequence[Hangar]) -> Hangar:
    """The default start: the hangar nearest the line's first tower, where an inspection along the line
    begins (by the equirectangular approximation, plenty to pick the nearest)."""
    first = session.scalar(select(Tower).where(Tower.line_id == line_id).order_by(Tower.number).limit(1))
    if first is None:
        return hangars[0]
    scale = math.cos(math.radians(first.lat))
    return min(hangars, key=lambda h: (h.lat - first.lat) ** 2 + ((h.lon - first.lon) * scale) ** 2)


def plan_start(
    session: Session,
    line_id: int,
    uav_profile_id: int,
    hangar_ids: Sequence[int] | None,
    start: int | str | None,
) -> tuple[Line, UavProfile, Sequence[Hangar], Hangar]:
    """The line, the UAV profile, the hangars of a plan and its start (`start` a hangar id or name;
    default: the hangar nearest the line's first tower), each checked to exist."""
    line = session.get(Line, line_id)
    if line is None:
        raise InvalidInput(f"line_id: line {line_id} does not exist", "line_id")
    profile = session.get(UavProfile, uav_profile_id)
    if profile is None:
        raise InvalidInput(f"uav_profile_id: UAV profile {uav_profile_id} does not exist", "uav_profile_id")
    hangars = plan_hangars(session, line.id, hangar_ids)
    chosen = nearest_to_first_tower(session, line.id, hangars)
    if start is not None:
        matches = [h for h in hangars if start in (h.id, h.name)]
        if not matches:
            field = "start_hangar_id" if isinstance(start, int) else "route"
            raise InvalidInput(f"{field}: hangar {start} is not one of the plan's hangars", field)
        chosen = matches[0]
    return line, profile, hangars, chosen


def line_instance(
    session: Session,
    line_id: int,
    uav_profile_id: int,
    hangar_ids: Sequence[int] | None,
    start: int | str | None,
    only: Collection[str] | None = None,
) -> tuple[dict[str, Any], Hangar, int]:
    """The planner instance of a line with one UAV profile (of its towers numbered in `only`, if
    given), from `plan_start`. Returns the instance, the start hangar and the number of unassessed
    towers."""
    line, profile, hangars, chosen = plan_start(session, line_id, uav_profile_id, hangar_ids, start)
    instance, unassessed = build_instance(session, line, profile, hangars, chosen, only)
    return instance, chosen, unassessed


def vehicle_for(session: Session, vehicle_id: int, uav_profile_id: int) -> Vehicle:
    """The vehicle a plan is made for; it must fly the plan's UAV profile."""
    vehicle = session.get(Vehicle, vehicle_id)
    if vehicle is None:
        raise InvalidInput(f"vehicle_id: vehicle {vehicle_id} does not exist", "vehicle_id")
    if vehicle.uav_profile_id != uav_profile_id:
        raise InvalidInput(
            f"vehicle_id: vehicle {vehicle_id} flies UAV profile {vehicle.uav_profile_id}, not "
            f"{uav_profile_id}",
            "vehicle_id",
        )
    return vehicle


def price_for_vehicle(instance: dict[str, Any], flight_params: dict[str, Any]) -> None:
    """Price `instance` as the vehicle flies: its rates and landing profile (`VehicleParams.flight`) and
    the cruise speed capped at its `MPC_XY_VEL_MAX` (the missions command the profile's speed)."""
    names = VehicleParams.names()
    params = VehicleParams(**{k: float(v) for k, v in flight_params.items() if k in names})
    base = Flight(**instance["flight"]) if "flight" in instance else Flight()
    instance["flight"] = asdict(params.flight(base))
    uav = instance["uav"]
    uav["cruise_speed_mps"] = params.speed_mps(uav["cruise_speed_mps"])


def vehicle_start(
    data: PlanCreate, vehicle: Vehicle, hangars: Sequence[Hangar], start: Hangar, named: bool
) -> tuple[Hangar, Hangar | None, list[str]]:
    """Where a plan for `vehicle` starts and the hangar it ferries from (None: no ferry), and warnings:
    by default where the vehicle stands (422 when that is no hangar of the plan); a start the request
    `named` elsewhere is planned as asked, said in a warning, unless `ferry` flies the vehicle there
    first (its hangar then must be one of the plan's)."""
    stands = next((h for h in hangars if h.id == vehicle.hangar_id), None)
    where = "in no hangar" if vehicle.hangar_id is None else f"in hangar {vehicle.hangar_id}"
    if not named:
        if stands is None:
            raise InvalidInput(
                f"vehicle_id: vehicle {vehicle.id} stands {where}, none of the plan's hangars "
                f"({', '.join(str(h.id) for h in hangars)}): name start_hangar_id, or place the vehicle "
                f"(PATCH /vehicles/{vehicle.id} with hangar_id)",
                "vehicle_id",
            )
        return stands, None, []
    if stands is not None and stands.id == start.id:
        if data.ferry:
            raise InvalidInput(
                f"ferry: vehicle {vehicle.id} already stands in the start hangar {start.id}", "ferry"
            )
        return start, None, []
    if data.ferry:
        if stands is None:
            raise InvalidInput(
                f"ferry: vehicle {vehicle.id} stands {where}, none of the plan's hangars: it can be ferried "
                "only from one of them (add it to hangar_ids)",
                "ferry",
            )
        return start, stands, []
    return (
        start,
        None,
        [
            f"vehicle {vehicle.id} stands {where}, not in the start hangar {start.id} ('{start.name}'): a "
            "dispatch of this plan will be refused until it stands there; plan again without "
            "start_hangar_id, or with ferry true to fly it there first"
        ],
    )


def check_ferry(
    profile: UavProfile, vehicle: Vehicle, wind: dict[str, Any] | None, a: Hangar, b: Hangar
) -> None:
    """Refuse a ferry from hangar `a` to `b` that one battery cannot fly: priced by the flight model the
    plan is priced with (take-off, the leg, landing: `Instance.up_s`, `leg_s`, `down_s`), over the pads
    alone (the plan's job prices it again with the line, over its terrain if it has a DEM)."""
    probe = {
        "id": "ferry",
        "lat": a.lat,
        "lon": a.lon,
        "risk": 1.0,
        "inspect_s": 0,
    }  # an instance has a tower
    instance: dict[str, Any] = {
        "name": "ferry",
        "crs": "wgs84",
        "towers": [probe],
        "hangars": [hangar_node(a), hangar_node(b)],
        "uav": uav_of(profile),
        "start_hangar": a.name,
        "flight": flight_of(profile),
    }
    if wind is not None and wind["speed_mps"] > 0:
        instance["wind"] = wind
    if vehicle.flight_params:
        price_for_vehicle(instance, vehicle.flight_params)
    inst = parse_instance(instance)
    p, q = inst.num_towers, inst.num_towers + 1
    energy = float(inst.up_s[0]) + inst.leg_s(p, q) + float(inst.down_s[1])
    if energy > inst.uav.usable_s:
        raise InvalidInput(
            f"ferry: the ferry from hangar {a.id} to hangar {b.id} is {inst.leg_m(p, q):.0f} m and needs "
            f"{energy:.0f} s of flight; one battery gives {inst.uav.usable_s:.0f} s above the reserve",
            "ferry",
        )


def create_plan(session: Session, data: PlanCreate, queue: JobQueue, replica: str) -> Plan:
    """Check the request against the database, store the plan, queue its job once it is committed. The
    job builds the planner instance (`plan_instance`): hundreds of towers are no work for a request.
    A plan for a vehicle starts where it stands (`vehicle_start`), or ferries it to the start first."""
    vehicle = None if data.vehicle_id is None else vehicle_for(session, data.vehicle_id, data.uav_profile_id)
    if data.ferry and (vehicle is None or data.start_hangar_id is None):
        raise InvalidInput("ferry: needs vehicle_id and start_hangar_id (where to fly the vehicle)", "ferry")
    start_id: int | str | None = data.start_hangar_id
    left = None
    if data.after_dispatch_id is not None:
        need = data.start_hangar_id is None and vehicle is None
        left = left_by(session, data.after_dispatch_id, data.line_id, need)
        start_id = left.hangar if data.start_hangar_id is None and vehicle is None else start_id
    _, profile, hangars, start = plan_start(
        session, data.line_id, data.uav_profile_id, data.hangar_ids, start_id
    )
    ferry_from, warnings = None, list[str]()
    if vehicle is not None:
        start, ferry_from, warnings = vehicle_start(data, vehicle, hangars, start, start_id is not None)
    wind = None if data.wind is None else data.wind.model_dump()
    if ferry_from is not None:
        assert vehicle is not None
        check_ferry(profile, vehicle, wind, ferry_from, start)
    request = {
        "hangar_ids": [h.id for h in hangars],
        "towers": None if left is None else list(left.towers),
        "wind": wind,
        "vehicle_id": data.vehicle_id,
        "after_dispatch_id": data.after_dispatch_id,
        "ferry_from": None if ferry_from is None else ferry_from.id,
        "warnings": warnings,
    }
    return queue_plan(session, data, start.id, request, queue, replica)


def queue_plan(
    session: Session,
    data: PlanCreate | FleetPlanCreate,
    start_hangar_id: int,
    request: dict[str, Any],
    queue: JobQueue,
    replica: str,
) -> Plan:
    """Store a queued plan of the request's line, profile, weights and solver settings, starting at
    `start_hangar_id`, with what its job builds the instance of (`request`), and queue its job once
    committed."""
    plan = Plan(
        **data.model_dump(include=set(PLAN_SETTINGS)),
        start_hangar_id=start_hangar_id,
        request=request,
        status=PlanStatus.QUEUED,
        replica=replica,
    )
    session.add(plan)
    session.flush()
    plan_id = plan.id
    after_commit(session, lambda: queue.submit(plan_id))
    return plan


PLAN_SETTINGS = (
    "line_id",
    "uav_profile_id",
    "alpha",
    "beta",
    "risk_term",
    "solver",
    "time_limit_s",
    "max_iterations",
    "seed",
)
"""The columns a plan takes from its request as given (and a fleet plan's vehicles' plans from it)."""


def plan_instance(session: Session, plan: Plan) -> tuple[dict[str, Any], int]:
    """The planner instance of a stored plan, from the line as it is now (the plan's job builds it when
    it starts), and the number of its towers without a risk assessment; `InvalidInput` says why the
    line cannot be planned so (a hangar deleted since, no towers, a tower no hangar can serve)."""
    request = plan.request or {}
    # a ferried plan's route starts where the vehicle stands (the job plans the rest from the start)
    start_id = request.get("ferry_from") or plan.start_hangar_id
    line, profile, hangars, start = plan_start(
        session, plan.line_id, plan.uav_profile_id, request.get("hangar_ids"), start_id
    )
    if start_id != plan.start_hangar_id and not any(h.id == plan.start_hangar_id for h in hangars):
        raise InvalidInput(
            f"hangar {plan.start_hangar_id}, where the ferry flies, is no more", "start_hangar_id"
        )
    instance, unassessed = build_instance(session, line, profile, hangars, start, request.get("towers"))
    wind = request.get("wind")
    if wind is not None and wind["speed_mps"] > 0:
        instance["wind"] = wind
    vehicle = None if request.get("vehicle_id") is None else session.get(Vehicle, request["vehicle_id"])
    if vehicle is not None and vehicle.flight_params:
        price_for_vehicle(instance, vehicle.flight_params)
    return instance, unassessed


def list_plans(
    session: Session, offset: int, limit: int, line_id: int | None, status: str | None
) -> tuple[Sequence[Plan], int]:
    # a list reads no instance, result or flyable plan (each can be hundreds of kB), only the figures
    big = (Plan.instance, Plan.result, Plan.mission)
    stmt = select(Plan).options(*(defer(c) for c in big)).order_by(Plan.id.desc())
    if line_id is not None:
        stmt = stmt.where(Plan.line_id == line_id)
    if status is not None:
        stmt = stmt.where(Plan.status == status)
    return crud.page(session, stmt, offset, limit)


def get_plan(session: Session, plan_id: int) -> Plan:
    return crud.get_or_404(session, Plan, plan_id, "plan")


def cancel_plan(session: Session, plan_id: int, queue: JobQueue) -> Plan:
    """A queued plan is cancelled at once; a running one is asked to stop at its next progress report
    (its job is told once this is committed)."""
    plan = get_plan(session, plan_id)
    if plan.status in PLAN_FINISHED:
        raise Conflict(f"plan {plan_id} is already {plan.status}")
    stopped = session.execute(
        update(Plan)
        .where(Plan.id == plan_id, Plan.status == PlanStatus.QUEUED)
        .values(
            status=PlanStatus.CANCELLED, status_reason="cancelled before it started", finished_at=utcnow()
        )
    )
    if stopped.rowcount == 0:  # type: ignore[attr-defined]
        session.execute(update(Plan).where(Plan.id == plan_id).values(cancel_requested=True))
    after_commit(session, lambda: queue.cancel(plan_id))
    return plan


def delete_plan(session: Session, plan_id: int) -> None:
    plan = get_plan(session, plan_id)
    if plan.status not in PLAN_FINISHED:
        raise Conflict(f"plan {plan_id} is {plan.status}: cancel it first")
    flown = session.scalars(
        select(Dispatch.id).where(Dispatch.plan_id == plan_id).order_by(Dispatch.id)
    ).all()
    if flown:
        raise Conflict(
            f"plan {plan_id} was dispatched ({', '.join(f'dispatch {d}' for d in flown)}): it stays, as the "
            "record of what was flown"
        )
    crud.delete(session, plan, f"plan {plan_id}")


def evaluate_route(session: Session, line_id: int, data: RouteEvaluate) -> dict[str, Any]:
    """Score any route (node ids: tower numbers and hangar names) against the line's current data."""
    route = parse_route(data.route)
    if len(route) < 2:
        raise InvalidInput("route: needs at least a start and an end hangar", "route")
    instance, _, _ = line_instance(session, line_id, data.uav_profile_id, data.hangar_ids, route[0])
    try:
        weights = Weights(data.alpha, data.beta, data.risk_term)
        return dict(evaluate(parse_instance(instance), route, weights).to_dict())
    except RouteError as exc:
        raise InvalidInput(f"route: {exc}", "route") from None
