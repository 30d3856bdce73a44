"""Fleet plans: one plan for several vehicles of a line, each from the hangar it stands in.

A fleet plan is a `Plan` whose request names its vehicles (`request["fleet"]`): its job plans them
together (`planner.fleet.solve_fleet`, and for a campaign day by day, `planner.fleet.campaign`) and
stores each vehicle's part of the (first) day as a plan of its own (`Plan.fleet_plan_id`), with its own
instance, result and flyable plan, so that a dispatch flies it like any plan. `dispatch_fleet` starts
all of them at once. The fleet plan itself has no route (its result's `fleet` part has the schedule).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import Conflict, InvalidInput
from app.jobs.queue import JobQueue
from app.models import Dispatch, Hangar, Plan, Vehicle
from app.models.status import PlanStatus, VehicleState
from app.schemas.dispatch import DispatchCreate
from app.schemas.fleet_plan import FleetPlanCreate
from app.services import dispatches, plans
from planner import Instance
from planner.fleet import Fleet

NO_RECHARGE_S = float("inf")
"""A hangar without a charger: a pack landed there is not charged again within the plan."""


def fleet_vehicles(session: Session, vehicle_ids: Sequence[int], uav_profile_id: int) -> list[Vehicle]:
    """The vehicles of a fleet plan, each flying the profile and standing ready in a hangar."""
    vehicles = []
    for vid in vehicle_ids:
        vehicle = plans.vehicle_for(session, vid, uav_profile_id)
        if vehicle.state in (VehicleState.FLYING, VehicleState.UNAVAILABLE) or vehicle.hangar_id is None:
            where = "in no hangar" if vehicle.hangar_id is None else f"in hangar {vehicle.hangar_id}"
            raise InvalidInput(
                f"vehicle_ids: vehicle {vid} ('{vehicle.name}') is {vehicle.state} and stands {where}: a "
                "fleet plans only vehicles docked in a hangar (land it, or PATCH /vehicles/"
                f"{vid} with its hangar_id and state docked)",
                "vehicle_ids",
            )
        vehicles.append(vehicle)
    return vehicles


def fleet_request(vehicles: Sequence[Vehicle], hangars: Sequence[Hangar], swap_s: float) -> dict[str, Any]:
    """What the job builds the `Fleet` of: each vehicle and the hangar it starts in (by name, as the
    instance names hangars), each hangar's packs, recharge time and pads; 422 if a vehicle stands in a
    hangar the plan does not use, or more vehicles stand in one than it has pads."""
    by_id = {h.id: h for h in hangars}
    outside = [v for v in vehicles if v.hangar_id not in by_id]
    if outside:
        v = outside[0]
        raise InvalidInput(
            f"vehicle_ids: vehicle {v.id} stands in hangar {v.hangar_id}, which is not one of the plan's "
            f"hangars ({', '.join(str(h) for h in by_id)})",
            "vehicle_ids",
        )
    crowd = Counter(v.hangar_id for v in vehicles)
    over = [(by_id[h], c) for h, c in crowd.items() if h is not None and c > by_id[h].pads]
    if over:
        h, c = over[0]
        raise InvalidInput(
            f"vehicle_ids: {c} vehicles stand in hangar {h.id} ('{h.name}'), which has {h.pads} pad(s)",
            "vehicle_ids",
        )
    return {
        "vehicles": [
            {"id": v.id, "name": v.name, "start": by_id[v.hangar_id].name}  # type: ignore[index]
            for v in vehicles
        ],
        "hangars": {
            h.name: {"battery_sets": h.battery_sets, "recharge_s": h.recharge_s, "pads": h.pads}
            for h in hangars
        },
        "swap_s": swap_s,
    }


def create_fleet_plan(
    session: Session,
    data: FleetPlanCreate,
    queue: JobQueue,
    replica: str,
    swap_s: float,
    campaign: dict[str, Any] | None = None,
    towers: Sequence[str] | None = None,
) -> Plan:
    """Check the request, store the fleet plan and queue its job once committed. `campaign` (window,
    days, dates, sorties a day) makes it a campaign's plan cut into days; `towers` plans only those."""
    vehicles = fleet_vehicles(session, data.vehicle_ids, data.uav_profile_id)
    # the instance starts where a line's inspection begins (the hangar nearest its first tower): the
    # fleet planner's giant tour runs from there along the line, and each vehicle starts where it stands
    start_id = vehicles[0].hangar_id if len(vehicles) == 1 else None
    _, _, hangars, start = plans.plan_start(
        session, data.line_id, data.uav_profile_id, data.hangar_ids, start_id
    )
    fleet = fleet_request(vehicles, hangars, swap_s)
    request = {
        "hangar_ids": [h.id for h in hangars],
        "towers": None if towers is None else list(towers),
        "wind": None if data.wind is None else data.wind.model_dump(),
        "vehicle_id": None,
        "fleet": fleet,
        "campaign": campaign,
    }
    return plans.queue_plan(session, data, start.id, request, queue, replica)


def fleet_instance(instance: dict[str, Any], fleet: dict[str, Any]) -> dict[str, Any]:
    """The instance a fleet is planned on: a hangar that charges packs may be left any number of times
    (its packs limit it instead, `planner.fleet.model`); one that does not keeps its battery sets as
    its limit of departures."""
    charging = {name for name, h in fleet["hangars"].items() if h["recharge_s"] is not None}
    hangars = [{k: v for k, v in h.items() if k != "max_departures" or h["id"] not in charging}
               for h in instance["hangars"]]  # fmt: skip
    return {**instance, "hangars": hangars}


def fleet_of(instance: Instance, fleet: dict[str, Any]) -> Fleet:
    """The `Fleet` of a fleet plan's request on its instance (hangars by name)."""
    index = {name: j for j, name in enumerate(instance.hangar_ids)}
    spec = [fleet["hangars"][name] for name in instance.hangar_ids]
    recharge = [NO_RECHARGE_S if h["recharge_s"] is None else float(h["recharge_s"]) for h in spec]
    return Fleet(
        vehicle_ids=tuple(str(v["name"]) for v in fleet["vehicles"]),
        starts=tuple(index[v["start"]] for v in fleet["vehicles"]),
        battery_sets=np.array([h["battery_sets"] for h in spec], np.int64),
        recharge_s=np.array(recharge),
        pads=np.array([h["pads"] for h in spec], np.int64),
        swap_s=float(fleet["swap_s"]),
    )


def is_fleet(plan: Plan) -> bool:
    return bool((plan.request or {}).get("fleet"))


def vehicle_plans(session: Session, plan_id: int) -> list[Plan]:
    """The plans of a fleet plan's vehicles (of its first day), in the fleet's vehicle order."""
    return list(session.scalars(select(Plan).where(Plan.fleet_plan_id == plan_id).order_by(Plan.id)))


def dispatch_fleet(
    session: Session, plan_id: int, runner: dispatches.DispatchRunner, replica: str
) -> list[Dispatch]:
    """Dispatch every vehicle's plan of a done fleet plan at once: all of them or, if one vehicle cannot
    fly its plan (busy, elsewhere, unavailable), none (409 or 422 naming it)."""
    plan = plans.get_plan(session, plan_id)
    if not is_fleet(plan):
        raise InvalidInput(f"plan_id: plan {plan_id} is not a fleet plan: dispatch it with POST /dispatches",
                           "plan_id")  # fmt: skip
    if plan.status != PlanStatus.DONE:
        raise Conflict(f"fleet plan {plan_id} is {plan.status}, not done")
    parts = vehicle_plans(session, plan_id)
    if not parts:
        raise Conflict(f"fleet plan {plan_id} has no sorties to fly")
    out = []
    for part in parts:
        vehicle_id = int((part.request or {})["vehicle_id"])
        out.append(dispatches.create_dispatch(session, DispatchCreate(plan_id=part.id, vehicle_id=vehicle_id),
                                              runner, replica))  # fmt: skip
    return out
